"""The sampled controller the node wraps: API (exactly the ControllerState fields), signs, safe
states (idle, disabled, bad sensors, NaN), saturation, gain changes, the identify mode."""
import math
import re

import numpy as np
import pytest

from iajr_control.controller import (MODE_CODES, Controller, ControllerSettings,
                                     ControllerStatus, GainError, SensorSample)
from iajr_control.plant import spinner_plant

from conftest import REPO

H = 0.01


def _msg_fields(name):
    text = (REPO / 'src' / 'iajr_msgs' / 'msg' / name).read_text()
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        m = re.match(r'^([A-Za-z0-9_/]+)\s+([a-z_0-9]+)$', line)
        if m and '=' not in line and m.group(1) != 'std_msgs/Header':
            out.append(m.group(2))
    return out


def test_status_has_exactly_the_message_fields():
    fields = _msg_fields('ControllerState.msg')
    assert list(ControllerStatus.MSG_FIELDS) == fields
    text = (REPO / 'src' / 'iajr_msgs' / 'msg' / 'ControllerState.msg').read_text()
    for mode, code in MODE_CODES.items():
        assert f'MODE_{mode.upper()} = {code}' in text


def _ctl(cfg, **kw):
    p = spinner_plant(cfg)
    kw.setdefault('phi0', (p.a2, p.a3, p.a4))
    return Controller(cfg, ControllerSettings(**kw))


def _feed(ctl, omega, n=3, t0=0.0, theta0=0.0, **smp):
    out = None
    for k in range(n):
        t = t0 + k * H
        out = ctl.update(SensorSample(t, theta0 + omega * t, **smp))
    return out


def test_first_sample_and_idle_give_zero(fixed_cfg):
    ctl = _ctl(fixed_cfg, mode='control', omega_d=5.0, lam=5.0)
    duty, st = ctl.update(SensorSample(0.0, 0.0))
    assert duty == 0.0 and not st.sensors_ok               # no speed estimate yet
    duty, st = ctl.update(SensorSample(H, 0.0))
    assert st.sensors_ok and duty > 0.0                    # at rest, too slow: drive forward
    idle = _ctl(fixed_cfg, mode='idle')
    duty, st = _feed(idle, 3.0)
    assert duty == 0.0 and st.mode == 0 and st.mode_name == 'idle'
    duty, st = ctl.update(SensorSample(2 * H, 0.0), enabled=False)
    assert duty == 0.0 and not st.enabled


def test_feedback_sign_tracks_omega_d(fixed_cfg):
    """eq 3.16 with the stabilising sign: too slow -> more duty, too fast -> less."""
    lam = 5.0
    slow = _feed(_ctl(fixed_cfg, mode='control', omega_d=5.0, lam=lam), 4.0)[1]
    fast = _feed(_ctl(fixed_cfg, mode='control', omega_d=5.0, lam=lam), 6.0)[1]
    assert slow.u_feedback == pytest.approx(lam * (5.0 - 4.0), rel=1e-9)
    assert fast.u_feedback == pytest.approx(lam * (5.0 - 6.0), rel=1e-9)
    assert slow.tracking_error == pytest.approx(-1.0) and fast.tracking_error == pytest.approx(1.0)
    p = spinner_plant(fixed_cfg)
    assert slow.u_feedforward == pytest.approx(
        p.a2 * 4.0 + p.a3 * math.sin(4.0 * 0.02 + 4.0 * 0.015)
        + p.a4 * math.cos(4.0 * 0.02 + 4.0 * 0.015), rel=1e-9)   # mid-interval angle


def test_saturation_is_reported(fixed_cfg):
    ctl = _ctl(fixed_cfg, mode='control', omega_d=60.0, lam=10.0)
    duty, st = _feed(ctl, 0.0)
    assert duty == 100.0 and st.saturated and st.u_unsaturated > 100.0
    assert ctl.n_saturated >= 1


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_sensors_give_zero_and_recover(fixed_cfg, bad):
    ctl = _ctl(fixed_cfg, mode='control', omega_d=5.0, lam=5.0)
    _feed(ctl, 5.0)
    duty, st = ctl.update(SensorSample(3 * H, bad))
    assert duty == 0.0 and not st.sensors_ok and math.isfinite(st.u_unsaturated)
    duty, st = ctl.update(SensorSample(4 * H, 0.2))
    # a single bad sample is skipped: the speed is taken from the last good one
    assert st.sensors_ok and math.isfinite(duty)
    assert st.spinner_velocity == pytest.approx((0.2 - 5.0 * 2 * H) / (2 * H))


def test_gap_and_old_timestamps_restart_the_speed(fixed_cfg):
    ctl = _ctl(fixed_cfg, mode='control', omega_d=5.0, lam=5.0)
    _feed(ctl, 5.0)
    assert not ctl.update(SensorSample(1.0, 5.0))[1].sensors_ok            # 1 s gap
    ctl.update(SensorSample(1.01, 5.05))
    assert not ctl.update(SensorSample(1.005, 5.1))[1].sensors_ok          # going back in time


def test_encoder_rereference_keeps_the_speed(fixed_cfg):
    """When the index is first seen the counter jumps; the speed must not spike."""
    ctl = _ctl(fixed_cfg, mode='control', omega_d=5.0, lam=5.0)
    _feed(ctl, 5.0, index_seen=False)
    _, st = ctl.update(SensorSample(3 * H, 3.7, index_seen=True))
    assert st.spinner_velocity == pytest.approx(5.0)
    _, st = ctl.update(SensorSample(4 * H, 3.75, index_seen=True))
    assert st.spinner_velocity == pytest.approx(5.0)


def test_compensator_only_in_flight_and_needs_the_ir(bb_cfg):
    ctl = _ctl(bb_cfg, mode='control', omega_d=20.0, lam=1.0, compensator='consistent')
    _, st = _feed(ctl, 20.0, theta0=1.0, ir_range=0.2, contact=True)
    assert st.u_spring_compensator == 0.0 and st.in_contact
    _, st = _feed(ctl, 20.0, theta0=1.0, t0=0.1, ir_range=0.2, contact=False)
    assert st.u_spring_compensator != 0.0
    _, st = _feed(ctl, 20.0, theta0=1.0, t0=0.2, ir_range=math.nan, contact=False)
    assert st.u_spring_compensator == 0.0 and 'IR' in st.message and not st.ir_ok


def test_out_of_range_ir_saturates_like_the_sensor(bb_cfg):
    """REP 117's +inf (what the node gets above 0.30 m) and a decoded distance just past the
    range (what the ROS-free loop gets) give the same compensator term as the range limit."""
    hi = bb_cfg.sensors.ir.max_range
    terms = []
    for r in (hi, math.inf, hi + 0.004):
        ctl = _ctl(bb_cfg, mode='control', omega_d=20.0, lam=1.0, compensator='consistent')
        _, st = _feed(ctl, 20.0, theta0=1.0, ir_range=r, contact=False)
        terms.append(st.u_spring_compensator)
    assert terms[0] != 0.0
    assert terms[1] == terms[0] and terms[2] == terms[0]


def test_configure_refuses_bad_gain_and_keeps_state(bb_cfg):
    ctl = _ctl(bb_cfg, mode='control', omega_d=20.0, lam=1.0)
    with pytest.raises(GainError):
        ctl.set_gain(10.0)
    assert ctl.settings.lam == 1.0
    ctl.configure(rate_hz=1000.0, latency=0.001)
    ctl.set_gain(10.0)                          # allowed at 1 kHz
    assert ctl.settings.lam == 10.0
    with pytest.raises(ValueError, match='mode'):
        ctl.set_mode('fly')
    with pytest.raises(ValueError, match='latency'):
        ctl.configure(latency=0.5)


def test_identify_freezes_gravity_terms_until_the_index(fixed_cfg):
    ctl = Controller(fixed_cfg, ControllerSettings(mode='identify', omega_d=5.0, lam=10.0))
    _feed(ctl, 3.0, n=20, index_seen=False)
    a2, a3, a4 = ctl.phi
    assert a2 != 0.0 and a3 == 0.0 and a4 == 0.0
    _feed(ctl, 3.0, n=20, t0=0.2, theta0=0.6, index_seen=True)
    assert ctl.phi[1] != 0.0 or ctl.phi[2] != 0.0


def test_identify_anti_windup(fixed_cfg):
    """While the command saturates the gradient law does not adapt (the plant did not get u)."""
    ctl = Controller(fixed_cfg, ControllerSettings(mode='identify', omega_d=80.0, lam=10.0))
    _feed(ctl, 0.0, n=3)
    before = ctl.phi.copy()
    _, st = _feed(ctl, 0.0, n=10, t0=0.03)
    assert st.saturated
    assert np.array_equal(ctl.phi, before)


def test_accepts_the_physics_sensor_reading(bb_cfg):
    """``update`` takes iajr_sim's decoded SensorReading (what the sampled loop feeds)."""
    from iajr_sim.hardware import SimulatedHardware
    from iajr_sim.sensor_frame import SensorDecoder
    hw = SimulatedHardware(bb_cfg)
    dec = SensorDecoder.from_config(bb_cfg)
    ctl = _ctl(bb_cfg, mode='control', omega_d=10.0, lam=1.0)
    for _ in range(3):
        duty, st = ctl.update(dec.decode(hw.step()))
        hw.command(duty)
    assert st.sensors_ok and st.ir_ok and st.in_contact
    assert st.mechanical_energy == pytest.approx(hw.sim.energy(), abs=0.05)
    d = st.msg_fields()
    assert set(d) == set(ControllerStatus.MSG_FIELDS)
    assert all(isinstance(v, (bool, int, float)) for v in d.values())
