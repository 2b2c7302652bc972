"""Motor model (thesis eq 2.1 with the R_g fix) and input sanitising."""
import math

import numpy as np
import pytest

from iajr_sim.motor import Motor, motor_torque, sanitize_duty, sanitize_duty_array
from iajr_sim.params import default_config
from iajr_sim.simulator import Simulator


def test_torque_formula_eq_2_1():
    m = default_config('basketball').motor
    mot = Motor(m)
    u, w = 42.0, 7.5
    tau, duty, fault = mot.torque(u, w)
    assert not fault and duty == u
    assert tau == pytest.approx(m.eta * m.R_g * (u / 100.0 * m.V_b * m.K_v - m.R_g * w) / m.T_s)
    # stall and no-load
    assert mot.torque(100.0, 0.0)[0] == pytest.approx(m.stall_torque)
    assert mot.torque(100.0, m.no_load_speed)[0] == pytest.approx(0.0, abs=1e-12)


def test_clamp_and_refuse():
    assert sanitize_duty(150.0) == (100.0, False)
    assert sanitize_duty(-1e9) == (-100.0, False)
    for bad in (math.nan, math.inf, -math.inf, 'x', None):
        assert sanitize_duty(bad) == (0.0, True)
    v, bad = sanitize_duty_array([1.0, np.nan, 300.0, -np.inf], 4)
    assert v.tolist() == [1.0, 0.0, 100.0, 0.0] and bad.tolist() == [False, True, False, True]
    assert motor_torque(1.0, 2.0, 3.0, 4.0, 5.0) == pytest.approx(1.0 * (2.0 * 4.0 - 3.0 * 5.0))


def test_nan_input_never_reaches_the_state():
    sim = Simulator(default_config('fixed_pivot'))
    sim.step(0.1, 50.0)
    w = sim.x[1]
    sim.step(0.1, math.nan)
    assert sim.input_faults == 1
    assert np.all(np.isfinite(sim.x))
    # treated as 0 %: the spinner decelerates (back-EMF), it does not keep accelerating
    assert sim.x[1] < w and sim.duty == 0.0
    sim.step(0.1, lambda t, x, mode: math.nan)
    assert sim.input_faults > 1 and np.all(np.isfinite(sim.x))


def test_saturated_duty_gives_no_load_speed():
    cfg = default_config('fixed_pivot')
    sim = Simulator(cfg)
    sim.step(30.0, 1000.0)            # clamped to 100 %
    # averaged over turns gravity cancels; the mean speed tends to the no-load speed
    ws = []
    for _ in range(200):
        sim.step(0.01, 1000.0)
        ws.append(sim.x[1])
    assert np.mean(ws) == pytest.approx(cfg.motor.no_load_speed, rel=2e-3)
