"""RC teleop mapping (iajr_control.teleop), ROS-free: dead-man, axis mapping within limits,
RC loss and spin-down, re-arm, refused messages, configuration checks."""
import math

import pytest

from iajr_control.teleop import RcTeleop, TeleopConfig, TeleopConfigError, axis_to_range

CFG = TeleopConfig(required=True, enable_button=0, speed_axis=0, gain_axis=1,
                   omega_d_min=5.0, omega_d_max=25.0, lambda_min=1.0, lambda_max=4.0,
                   timeout=0.25, spin_down_time=0.5, rearm_after_loss=True)
H = 0.01


def run(tel, t0, t1, joy=None, w=10.0, lam=2.0, joy_every=0.02):
    """Frames every 10 ms from t0 to t1 (exclusive); ``joy`` = (axes, buttons) published every
    ``joy_every`` seconds (None: no RC). Returns [(t, output)]."""
    out = []
    n = int(round((t1 - t0) / H))
    next_joy = t0
    for k in range(n):
        t = t0 + k * H
        if joy is not None and t >= next_joy - 1e-9:
            assert tel.on_joy(t, *joy)
            next_joy += joy_every
        out.append((t, tel.update(t, w, lam)))
    return out


def test_axis_mapping_is_linear_and_clipped():
    assert axis_to_range(-1.0, 5.0, 25.0) == 5.0
    assert axis_to_range(1.0, 5.0, 25.0) == 25.0
    assert axis_to_range(0.0, 5.0, 25.0) == 15.0
    assert axis_to_range(0.5, 0.0, 20.0) == 15.0
    assert axis_to_range(3.0, 5.0, 25.0) == 25.0      # clipped
    assert axis_to_range(-7.0, 5.0, 25.0) == 5.0


def test_nothing_until_the_dead_man_is_held():
    tel = RcTeleop(CFG)
    o = tel.update(0.0, 10.0, 2.0)
    assert not o.enabled and o.state == 'waiting' and 'buttons[0]' in o.message
    tel.on_joy(0.0, [0.0, 0.0], [0])                  # fresh but released
    o = tel.update(0.01, 10.0, 2.0)
    assert not o.enabled and o.state == 'released'


def test_held_dead_man_maps_axes_to_speed_and_gain():
    tel = RcTeleop(CFG)
    out = run(tel, 0.0, 0.2, joy=([0.5, -0.5], [1]))
    o = out[-1][1]
    assert o.enabled and o.state == 'active'
    assert o.omega_d == pytest.approx(20.0)            # 5 + 0.75 * 20
    assert o.lam == pytest.approx(1.75)                # 1 + 0.25 * 3
    assert all(CFG.omega_d_min <= oo.omega_d <= CFG.omega_d_max for _, oo in out)


def test_unmapped_axes_leave_the_parameters():
    tel = RcTeleop(TeleopConfig(speed_axis=-1, gain_axis=-1))
    tel.on_joy(0.0, [], [1])
    o = tel.update(0.0, 12.5, 3.0)
    assert o.enabled and o.omega_d == 12.5 and o.lam == 3.0
    # identification: only the dead-man applies even when axes are mapped
    tel = RcTeleop(CFG)
    tel.on_joy(0.0, [1.0, 1.0], [1])
    o = tel.update(0.0, 5.0, 2.0, use_axes=False)
    assert o.enabled and o.omega_d == 5.0 and o.lam == 2.0


def test_rc_loss_spins_down_within_timeout_plus_ramp_then_disables():
    tel = RcTeleop(CFG)
    run(tel, 0.0, 1.0, joy=([1.0, 0.0], [1]))          # active at 25 rad/s; last Joy at 0.98
    t_last = 0.98
    out = run(tel, 1.0, 2.0, joy=None)
    # still driving at full speed until the timeout has passed
    for t, o in out:
        if t - t_last <= CFG.timeout:
            assert o.enabled and o.omega_d == 25.0 and o.state == 'active'
    down = [(t, o) for t, o in out if o.state == 'spinning_down']
    assert down, 'no spin-down'
    t_loss = down[0][0]
    assert t_loss - t_last == pytest.approx(CFG.timeout, abs=H + 1e-9)
    w = [o.omega_d for _, o in down]
    assert all(b < a for a, b in zip(w, w[1:]))        # strictly decreasing ramp
    assert w[0] <= 25.0 and w[-1] < 25.0 * 2 * H / CFG.spin_down_time + 1e-9
    off = [(t, o) for t, o in out if not o.enabled]
    assert off and off[0][0] <= t_last + CFG.timeout + CFG.spin_down_time + 2 * H
    assert off[-1][1].state == 'lost'
    assert tel.n_losses == 1


def test_release_spins_down_and_zero_ramp_stops_at_once():
    tel = RcTeleop(CFG)
    run(tel, 0.0, 0.5, joy=([0.0, 0.0], [1]))
    out = run(tel, 0.5, 1.2, joy=([0.0, 0.0], [0]))
    assert out[0][1].state == 'spinning_down' and out[0][1].enabled
    assert not out[-1][1].enabled and out[-1][1].state == 'released'
    tel = RcTeleop(TeleopConfig(speed_axis=0, gain_axis=1, spin_down_time=0.0))
    run(tel, 0.0, 0.5, joy=([0.0, 0.0], [1]))
    out = run(tel, 0.5, 0.6, joy=([0.0, 0.0], [0]))
    assert not out[0][1].enabled


def test_after_a_loss_the_dead_man_must_be_released_once():
    tel = RcTeleop(CFG)
    run(tel, 0.0, 0.5, joy=([0.0, 0.0], [1]))
    run(tel, 0.5, 2.0)                                 # lost, spun down
    out = run(tel, 2.0, 2.5, joy=([0.0, 0.0], [1]))   # link back, switch still on
    assert not any(o.enabled for _, o in out)
    assert out[-1][1].state == 'disarmed' and 'release' in out[-1][1].message
    run(tel, 2.5, 2.6, joy=([0.0, 0.0], [0]))          # released: re-armed
    out = run(tel, 2.6, 2.7, joy=([0.0, 0.0], [1]))
    assert out[-1][1].enabled and out[-1][1].state == 'active'
    # without re-arming the link coming back is enough
    tel = RcTeleop(TeleopConfig(speed_axis=0, gain_axis=1, rearm_after_loss=False))
    run(tel, 0.0, 0.5, joy=([0.0, 0.0], [1]))
    run(tel, 0.5, 2.0)
    out = run(tel, 2.0, 2.1, joy=([0.0, 0.0], [1]))
    assert out[-1][1].enabled


@pytest.mark.parametrize('axes,buttons,why', [
    ([0.0], [1], 'axes[1]'),
    ([0.0, 0.0], [], 'buttons[0]'),
    ([math.nan, 0.0], [1], 'not finite'),
    ([0.0, math.inf], [1], 'not finite'),
])
def test_malformed_messages_are_refused_and_do_not_keep_rc_alive(axes, buttons, why):
    tel = RcTeleop(CFG)
    run(tel, 0.0, 0.5, joy=([0.0, 0.0], [1]))
    assert not tel.on_joy(0.5, axes, buttons)
    assert why in tel.last_error and tel.n_refused == 1
    # a stream of refused messages ends in an RC loss
    for k in range(60):
        tel.on_joy(0.5 + k * 0.02, axes, buttons)
    o = tel.update(1.7, 10.0, 2.0)
    assert not o.enabled and o.state == 'lost'


def test_rc_not_required_ignores_joy():
    tel = RcTeleop(TeleopConfig(required=False))
    assert tel.on_joy(0.0, [1.0, 1.0], [0])
    o = tel.update(100.0, 7.0, 1.5)
    assert o.enabled and o.omega_d == 7.0 and o.lam == 1.5 and o.state == 'off'


@pytest.mark.parametrize('changes,field', [
    (dict(timeout=0.0), 'rc.timeout'),
    (dict(spin_down_time=-1.0), 'rc.spin_down_time'),
    (dict(omega_d_max=1.0), 'rc.omega_d_max'),           # below omega_d_min = 5
    (dict(lambda_min=-1.0), 'rc.lambda_min'),
    (dict(gain_axis=0), 'rc.gain_axis'),                 # same as the speed axis
    (dict(enable_button=-1), 'rc.enable_button'),
    (dict(speed_axis=1.5), 'rc.speed_axis'),
    (dict(required='yes'), 'rc.required'),
    (dict(omega_d_max=math.nan), 'rc.omega_d_max'),
])
def test_bad_configuration_names_the_field(changes, field):
    kw = dict(CFG.__dict__)
    kw.update(changes)
    with pytest.raises(TeleopConfigError) as ei:
        TeleopConfig(**kw).validate()
    assert ei.value.field == field and f"'{field}'" in str(ei.value)


def test_stick_ranges_are_checked_against_the_spinner_limits():
    with pytest.raises(TeleopConfigError, match='stability bound 3.5') as ei:
        CFG.validate(lambda_bound=3.5)
    assert ei.value.field == 'rc.lambda_max'
    with pytest.raises(TeleopConfigError, match='no-load speed') as ei:
        CFG.validate(omega_limit=20.0)
    assert ei.value.field == 'rc.omega_d_max'
    CFG.validate(lambda_bound=4.5, omega_limit=30.0)      # inside both: fine
    # an unmapped gain axis does not need a valid lambda range below the bound
    kw = dict(CFG.__dict__, gain_axis=-1)
    TeleopConfig(**kw).validate(lambda_bound=3.5)
