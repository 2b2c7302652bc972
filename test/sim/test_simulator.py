"""Simulator API: inputs, validation, ground truth, controller state."""
import math
import pathlib
import re

import numpy as np
import pytest

from iajr_sim.params import default_config
from iajr_sim.simulator import Simulator, SimulationError

MSG = pathlib.Path(__file__).resolve().parents[2] / 'src' / 'iajr_msgs' / 'msg' / 'GroundTruth.msg'


@pytest.mark.parametrize('robot', ['fixed_pivot', 'basketball', 'tapping'])
def test_ground_truth_has_every_message_field(robot):
    fields = []
    for line in MSG.read_text().splitlines():
        line = line.split('#')[0].strip()
        if not line:
            continue
        typ, name = line.split()[:2]
        if typ != 'std_msgs/Header':
            fields.append(name)
    sim = Simulator(default_config(robot))
    sim.step(0.05, 40.0)
    gt = sim.ground_truth()
    for f in fields:
        assert f in gt, f
    assert gt['robot'] == robot and gt['mode'] == sim.mode
    assert gt['coordinate_names'] == list(sim.model.coordinate_names)
    assert gt['duty_applied'] == 40.0
    assert gt['motor_torque'] == pytest.approx(sim.model.motor_torque(sim.x, 40.0))


def test_step_validation():
    sim = Simulator(default_config('basketball'))
    for bad in (-0.1, math.nan, math.inf, 'x'):
        with pytest.raises(ValueError):
            sim.step(bad, 0.0)
    sim.step(0.0, 50.0)
    assert sim.t == 0.0
    with pytest.raises(ValueError):
        Simulator(default_config('basketball'), x0=[0.1, 0.0, math.nan, 0.0])
    with pytest.raises(ValueError):
        Simulator(default_config('basketball'), x0=[0.1, 0.0])


def test_time_and_steps_compose():
    cfg = default_config('basketball')
    a, b = Simulator(cfg), Simulator(cfg)
    a.step(0.5, 70.0)
    for _ in range(50):
        b.step(0.01, 70.0)
    assert a.t == pytest.approx(0.5) and b.t == pytest.approx(0.5)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-6)


def test_callable_continuous_controller_and_stiff_loop():
    """Thesis eq 3.16 with lambda = 280 (lambda* ~ 1.3e4 1/s): the step limit adapts and the
    spinner settles at omega_d without blowing up."""
    cfg = default_config('basketball')
    a2 = cfg.motor.a2
    a3 = cfg.spinner.m_p * cfg.spinner.l_p * cfg.g / (cfg.motor.C1 * cfg.motor.C2)
    lam, wd = 280.0, 10.0

    def u(t, x, mode):
        return a2 * x[3] + a3 * math.sin(x[1]) + lam * (wd - x[3])
    sim = Simulator(cfg)
    sim.step(1.5, u)
    assert sim.x[3] == pytest.approx(wd, abs=0.05)
    assert sim.duty == pytest.approx(u(0, sim.x, ''), rel=1e-6)


class _Integrator:
    """A controller with state: z' = (omega_d - theta'), u = k_i z (integral control)."""
    n_states = 1

    def initial_state(self):
        return [0.0]

    def output(self, t, x, mode, z):
        return 5.0 * z[0]

    def rate(self, t, x, mode, z, duty):
        return [12.0 - x[1]]


def test_controller_with_state():
    sim = Simulator(default_config('fixed_pivot'), x0=[0.0, 0.0])
    ctl = _Integrator()
    for _ in range(300):
        sim.step(0.01, ctl)
    assert sim.controller_state.shape == (1,)
    assert np.mean(sim.run(0.5, ctl, dt=0.01).x[:, 1]) == pytest.approx(12.0, rel=0.03)


def test_non_finite_state_is_an_error_not_garbage():
    # absurd parameters: a vanishing spinner inertia makes the motor loop explode
    cfg = default_config('fixed_pivot').replace(**{'spinner.m_p': 1e-12, 'spinner.I_p': 0.0})
    sim = Simulator(cfg, max_step=0.01)
    sim._h_stab = math.inf       # defeat the stability guard on purpose
    x0 = sim.x.copy()
    with pytest.raises(SimulationError, match='non-finite'):
        sim.step(0.1, 100.0)
    np.testing.assert_array_equal(sim.x, x0)


def test_tapping_reports_back_pivot_lift():
    """Fast spinning unloads the back pivot: the model keeps it on the ground but reports it."""
    sim = Simulator(default_config('tapping'))
    for _ in range(200):
        sim.step(0.01, 100.0)
    lifts = [e for e in sim.events if e.kind == 'pivot_lift']
    assert lifts and sim.pivot_lift_count == len(lifts)
    assert sim.pivot_lift_time > 0.0
    # ground truth flags it while it lasts
    seen = False
    for _ in range(100):
        sim.step(0.002, 100.0)
        gt = sim.ground_truth()
        assert gt['pivot_lifted'] == (gt['normal_force'] < 0.0)
        seen |= gt['pivot_lifted']
    assert seen


def test_tapping_hops_forward_in_sliding():
    sim = Simulator(default_config('tapping'))
    sim.step(3.0, 55.0)
    kinds = {e.kind for e in sim.events}
    assert {'slip', 'touch_down', 'lift_off'} <= kinds
    gt = sim.ground_truth()
    assert gt['body_x'] != 0.0 and math.isfinite(gt['body_x'])
    assert re.match(r'(stuck|sliding)_(contact|free)$', gt['mode'])
