"""sim_node + control_node in one process on one executor, on simulated time (lock-step):
identification, the closed loop against the control core's ROS-free sampled loop, RC teleop,
RC loss, and refused parameters.  Every run is deterministic (lock-step, fixed noise seed)."""
import math
import os

import numpy as np
import pytest

from graph_harness import Graph, stamp_s

from iajr_control import metrics as M
from iajr_control.controller import Controller, ControllerSettings
from iajr_control.identification import Identification, load_identification, save_identification
from iajr_control.loops import run_sampled
from iajr_control.plant import spinner_plant
from iajr_sim.params import load_config

pytestmark = pytest.mark.ros

CFG_BB = load_config(os.path.join(os.path.dirname(__file__), '..', '..', 'config',
                                  'basketball.yaml'))
PLANT_BB = spinner_plant(CFG_BB)
TRUE = np.array([PLANT_BB.a2, PLANT_BB.a3, PLANT_BB.a4])


@pytest.fixture
def graph():
    made = []

    def _make(*args, **kw):
        g = Graph(*args, **kw)
        made.append(g)
        return g

    yield _make
    for g in made:
        g.close()


def _true_identification(tmp_path, cfg=CFG_BB):
    p = spinner_plant(cfg)
    path = tmp_path / 'true_spinner.yaml'
    save_identification(path, Identification(a2=p.a2, a3=p.a3, a4=p.a4, robot=cfg.robot,
                                             estimator='true'))
    return str(path)


def _estimates(state_msgs):
    return np.array([[m.a2, m.a3, m.a4] for m in state_msgs])


# ------------------------------------------------------------------------- identification
@pytest.mark.parametrize('estimator,extra,duration,tol', [
    ('rls', {}, 12.0, 0.01),
    # the thesis's gradient law, with gains raised so that it converges in seconds
    ('gradient', {'control_node.gamma1': 0.1, 'control_node.gamma2': 3.0,
                  'control_node.identify.omega_d': 10.0}, 25.0, 0.03),
])
def test_identification_converges_and_is_saved(graph, tmp_path, estimator, extra, duration,
                                               tol):
    """Frame clamped (the basketball robot's spinner on a fixed pivot), identify mode from
    zero estimates: the estimates published on iajr/controller_state reach the spinner's true
    coefficients (a4 relative to the gravity amplitude), and ~/save_identification writes them
    to the file the control mode loads."""
    out = tmp_path / 'ident' / 'spinner.yaml'
    ctl = {'control_node.mode': 'identify', 'control_node.estimator': estimator,
           'control_node.identification_file': str(out)}
    ctl.update(extra)
    g = graph('basketball', sim={'sim_node.clamp_frame': True}, control=ctl)
    g.run_until(duration)
    assert g.sim.cfg.robot == 'fixed_pivot' and g.gt[-1][6] == 'fixed'
    est = _estimates(g.state)
    scale = np.array([abs(TRUE[0]), PLANT_BB.gravity_amplitude, PLANT_BB.gravity_amplitude])
    err = np.abs(est[-1] - TRUE) / scale
    assert np.all(est[0] == 0.0)                         # started from zero estimates
    assert np.all(err < tol), f'{estimator}: estimates {est[-1]} vs true {TRUE}'
    wd = 10.0 if 'control_node.identify.omega_d' in extra else 5.0
    w = g.gt_arrays()['w']
    assert abs(np.mean(w[-100:]) - wd) < 0.02 * wd     # tracks the identification speed
    # no frame was lost on the way (lock-step)
    t = g.gt_arrays()['t']
    assert np.allclose(np.diff(t), 0.01, atol=1e-6) and g.sim.n_lockstep_timeouts == 0

    # stop (the estimates stay), then save them
    from iajr_msgs.srv import SaveIdentification, SetMode
    r = g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='idle'))
    assert r.success, r.message
    g.run_until(duration + 0.2)
    assert g.pwm[-1][1] == 0.0
    frozen = _estimates(g.state[-10:])
    assert np.all(frozen == frozen[-1])
    r = g.call(SaveIdentification, '/control_node/save_identification',
               SaveIdentification.Request(path=''))
    assert r.success, r.message
    assert r.path == str(out) and out.exists()
    saved = load_identification(out)
    assert np.allclose([saved.a2, saved.a3, saved.a4], frozen[-1], rtol=1e-12)
    assert saved.estimator == estimator and saved.conditions['omega_d'] == wd
    assert not list(out.parent.glob('.ident-*'))        # no temporary file left


def test_mode_and_save_services_refuse_clearly(graph, tmp_path):
    from iajr_msgs.srv import SaveIdentification, SetMode
    g = graph('basketball', sim={'sim_node.clamp_frame': True},
              control={'control_node.identification_file': str(tmp_path / 'missing.yaml')})
    g.run_until(0.2)
    r = g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='fly'))
    assert not r.success and "'control_node.mode'" in r.message and 'identify' in r.message
    r = g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='control'))
    assert not r.success and 'missing.yaml' in r.message and 'cannot read' in r.message
    r = g.call(SaveIdentification, '/control_node/save_identification',
               SaveIdentification.Request(path=str(tmp_path / 'x.yaml')))
    assert not r.success and 'identify' in r.message and not (tmp_path / 'x.yaml').exists()
    g.run_until(0.5)
    assert g.ctl.controller.settings.mode == 'idle'
    assert all(d == 0.0 for _, d in g.pwm)              # idle: only 0 % commands
    r = g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='identify'))
    assert r.success and 'idle -> identify' in r.message
    g.run_until(1.0)
    assert max(abs(d) for _, d in g.pwm) > 1.0          # identification drives the spinner


# ------------------------------------------------------------------------- closed loop
def _clearances(t, y, contact, S_f, t_from):
    ap = M.apex_sequence(t, y, contact)
    keep = ap['t_apex'] >= t_from
    return ap['y_apex'][keep] - S_f


def test_jump_height_matches_the_core_sampled_loop(graph, tmp_path):
    """Basketball robot, control mode with the default config (omega_d 25.7, lambda 5,
    consistent compensator) and the true spinner coefficients loaded from a file: the steady
    jump height (apex clearance, last 5 of 20 s) through ROS equals the control core's ROS-free
    sampled loop (SimulatedHardware -> SensorDecoder -> Controller) at the same rate, with the
    same sensors, seed and settings, within 2 %."""
    T, window = 20.0, 5.0
    g = graph('basketball', control={'control_node.mode': 'control',
                                     'control_node.identification_file':
                                         _true_identification(tmp_path)})
    g.run_until(T)
    a = g.gt_arrays()
    S_f = CFG_BB.body.S_f
    node_c = _clearances(a['t'], a['y'], a['contact'], S_f, T - window)
    # the reference: the same controller settings as the node's parameters
    s = g.ctl.controller.settings
    ref_ctl = Controller(CFG_BB, ControllerSettings(
        mode='control', omega_d=25.7, lam=5.0, rate_hz=100.0, latency=0.002,
        compensator='consistent', phi0=tuple(TRUE)))
    assert (s.omega_d, s.lam, s.latency, s.compensator) == (25.7, 5.0, 0.002, 'consistent')
    r = run_sampled(CFG_BB, ref_ctl, T, latency=0.0)
    ref_c = _clearances(r.t, r.x[:, 0], r.contact, S_f, T - window)
    assert len(node_c) >= 4 and len(ref_c) >= 4
    assert np.mean(ref_c) > 0.01                         # it really jumps (> 1 cm)
    rel = abs(np.mean(node_c) / np.mean(ref_c) - 1.0)
    print(f'steady clearance: node {np.mean(node_c) * 1e3:.2f} mm, core '
          f'{np.mean(ref_c) * 1e3:.2f} mm ({rel * 100:.3f} %)')
    assert rel < 0.02
    # the commands never left +/-100 % and were finite
    d = np.array([x for _, x in g.pwm])
    assert np.all(np.isfinite(d)) and np.max(np.abs(d)) <= 100.0


# ------------------------------------------------------------------------- RC teleop
@pytest.fixture(scope='module')
def rc_run(tmp_path_factory):
    """One teleop session (spinner on the clamped frame, so no spring compensator; control
    mode, RC required as in the config: axes[0] -> omega_d in [0, 30], axes[1] -> lambda in
    [0.5, 5], buttons[0] dead-man, RC timeout 0.25 s, spin-down 0.5 s):

    0-0.5 s no RC; 0.5-1.0 s Joy with the dead-man released; 1.0-2.0 s held, axes [0, 1]
    (omega_d 15); 2.0-3.0 s axes [0.6, 1] (omega_d 24); from 3.0 s no Joy (RC loss)."""
    ident = _true_identification(tmp_path_factory.mktemp('rc'))
    g = Graph('basketball', sim={'sim_node.clamp_frame': True},
              control={'control_node.mode': 'control', 'control_node.rc.required': True,
                       'control_node.compensator': 'none',
                       'control_node.identification_file': ident})
    try:
        g.run_until(0.5)
        g.joy([0.0, 1.0], [0])
        g.run_until(1.0)
        g.joy([0.0, 1.0], [1])
        g.run_until(2.0)
        g.joy([0.6, 1.0], [1])
        g.run_until(3.0)
        g.joy(None)
        g.run_until(4.5)
        t_last = max(g.joy_sent)
        yield g, t_last
    finally:
        g.close()


def _state_at(g, t):
    return min(g.state, key=lambda m: abs(stamp_s(m.header.stamp) - t))


def test_no_drive_without_the_dead_man(rc_run):
    g, _ = rc_run
    early = [m for m in g.state if stamp_s(m.header.stamp) < 1.0]
    assert early and all(m.duty == 0.0 and not m.enabled for m in early)
    a = g.gt_arrays()
    assert np.max(np.abs(a['w'][a['t'] < 1.0])) < 0.01


def test_joy_sets_the_desired_speed_within_limits(rc_run):
    g, _ = rc_run
    a = g.gt_arrays()
    for t_end, wd in ((2.0, 15.0), (3.0, 24.0)):
        m = _state_at(g, t_end - 0.05)
        assert m.enabled and m.omega_d == pytest.approx(wd) and m.gain == pytest.approx(5.0)
        sel = (a['t'] > t_end - 0.3) & (a['t'] < t_end)
        assert np.mean(a['w'][sel]) == pytest.approx(wd, rel=0.02)   # the spinner follows


def test_rc_loss_spins_down_within_the_configured_time(rc_run):
    g, t_last = rc_run
    timeout, spin_down = 0.25, 0.5
    a = g.gt_arrays()
    # still driven at speed until the timeout ...
    sel = (a['t'] > t_last) & (a['t'] < t_last + timeout - 0.02)
    assert np.all(np.abs(a['w'][sel] - 24.0) < 1.0)
    # ... stopped (0 %, disabled, spinner at rest) by timeout + spin-down time (+ 2 frames)
    t_stop = t_last + timeout + spin_down + 0.02
    after = [m for m in g.state if stamp_s(m.header.stamp) >= t_stop]
    assert after and all(m.duty == 0.0 and not m.enabled for m in after)
    assert np.all(np.abs(a['w'][a['t'] >= t_stop]) < 1.0)
    # the speed came down along the ramp, not by a sudden stop
    ramp = [m.omega_d for m in g.state
            if t_last + timeout + 0.02 < stamp_s(m.header.stamp) < t_stop - 0.04]
    assert len(ramp) > 20 and all(b < a_ for a_, b in zip(ramp, ramp[1:]))
    assert g.ctl.teleop.n_losses == 1


# ------------------------------------------------------------------------- parameters
def _start_error(node_cls, robot, overrides):
    import rclpy
    from graph_harness import new_context, ros_args
    from iajr_sim.params import ParameterError
    ctx = new_context()
    try:
        with pytest.raises(ParameterError) as ei:
            node = node_cls(context=ctx, cli_args=ros_args(robot, overrides))
            node.destroy_node()
        return ei.value
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('overrides,name,words', [
    ({'control_node.lambda': 20.0}, 'control_node.lambda',
     ['stability bound 9.627', '100 Hz']),
    ({'control_node.omega_d': 40.0}, 'control_node.omega_d', ['no-load speed', '33.55 rad/s']),
    ({'control_node.mode': 'fly'}, 'control_node.mode', ['idle, identify, control']),
    ({'control_node.rc.lambda_max': 12.0}, 'control_node.rc.lambda_max', ['stability bound']),
    ({'control_node.lambda': 5}, 'control_node.lambda', ['expected double',
                                                         'decimal point']),
    ({'control_node.initial_estimates': [1.0, 2.0]}, 'control_node.initial_estimates',
     ['three finite numbers']),
    ({'body.k': 1182}, 'body.k', ['decimal point']),
    ({'control_node.rate_hz': 0.0}, 'control_node.rate_hz', ['(0, 2000]']),
    ({'control_node.latency': 0.05}, 'control_node.latency', ['1/rate_hz = 0.01']),
    ({'control_node.rc.timeout': 0.0}, 'control_node.rc.timeout', ['> 0 s']),
])
def test_bad_control_parameter_refused_at_start(overrides, name, words):
    from iajr_control.control_node import ControlNode
    err = _start_error(ControlNode, 'basketball', overrides)
    assert err.field == name and f"'{name}'" in str(err)
    for w in words:
        assert w in str(err), str(err)


@pytest.mark.parametrize('overrides,name', [
    ({'sim_node.rate_hz': 0.0}, 'sim_node.rate_hz'),
    ({'sim_node.lockstep_timeout': -1.0}, 'sim_node.lockstep_timeout'),
    ({'spinner.m_p': -0.4}, 'spinner.m_p'),
])
def test_bad_sim_parameter_refused_at_start(overrides, name):
    from iajr_sim.sim_node import SimNode
    err = _start_error(SimNode, 'basketball', overrides)
    assert err.field == name and f"'{name}'" in str(err)


def test_run_time_parameters_are_validated_through_the_parameter_service(graph):
    from rclpy.parameter import Parameter
    g = graph('basketball', control={'control_node.mode': 'control'})
    g.run_until(0.1)
    res = g.set_parameters('control_node', [Parameter('control_node.lambda', value=12.0)])
    assert not res[0].successful
    assert "'control_node.lambda'" in res[0].reason and 'bound 9.627' in res[0].reason
    assert g.ctl.controller.settings.lam == 5.0                     # unchanged
    res = g.set_parameters('control_node', [Parameter('control_node.compensator',
                                                      value='sideways')])
    assert not res[0].successful and 'printed_sign' in res[0].reason
    res = g.set_parameters('control_node', [Parameter('control_node.lambda', value=2.5),
                                            Parameter('control_node.omega_d', value=20.0)])
    assert all(r.successful for r in res)
    g.run_until(0.3)
    m = g.state[-1]
    assert m.gain == 2.5 and m.omega_d == 20.0
    res = g.set_parameters('sim_node', [Parameter('sim_node.real_time_factor', value=-2.0)])
    assert not res[0].successful and "'sim_node.real_time_factor'" in res[0].reason


# ------------------------------------------------------------------------- sim node alone
def test_sim_node_holds_refuses_clamps_and_times_out_commands(graph):
    """Without a controller (lock-step frames advance on a short timeout): a held command,
    NaN/inf refused and the motor at 0 % at once (as the firmware), out of range clamped, 0 % 100 ms after the
    last command (the firmware's watchdog)."""
    from iajr_msgs.msg import PwmCommand
    g = graph('basketball', sim={'sim_node.clamp_frame': True,
                                 'sim_node.lockstep_timeout': 0.002}, with_control=False)
    pub = g.mon.create_publisher(PwmCommand, 'iajr/pwm_cmd', 10)
    g.until(lambda: g.sim._pwm_sub.get_publisher_count() > 0)

    def send(duty):
        n = g.sim.n_commands
        pub.publish(PwmCommand(duty=duty))
        g.until(lambda: g.sim.n_commands > n)
        return g.sim.hw.applied_duty()

    assert send(30.0) == 30.0
    assert send(math.nan) == 0.0
    assert send(30.0) == 30.0 and send(math.inf) == 0.0
    assert g.sim.n_refused == 2 and g.sim.hw.frame().command_fault
    assert send(250.0) == 100.0 and send(-1e9) == -100.0 and g.sim.n_clamped == 2
    t_cmd = g.sim.hw.t
    g.run_until(t_cmd + 0.09)
    assert g.sim.hw.applied_duty() == -100.0
    g.run_until(t_cmd + 0.12)
    assert g.sim.hw.applied_duty() == 0.0 and g.sim.n_watchdog_trips == 1
    a = g.gt_arrays()
    assert np.all(a['duty'][a['t'] > t_cmd + 0.1 + 1e-9] == 0.0)


def test_reset_service_returns_the_robot_to_rest_and_time_goes_on(graph, tmp_path):
    from std_srvs.srv import Trigger
    g = graph('basketball', control={'control_node.mode': 'control',
                                     'control_node.identification_file':
                                         _true_identification(tmp_path)})
    g.run_until(2.0)
    assert abs(g.gt[-1][3]) > 10.0                        # spinning, jumping
    r = g.call(Trigger, '/sim_node/reset', Trigger.Request())
    assert r.success and 'reset' in r.message
    import re
    t_reset = float(re.search(r't = ([0-9.]+) s', r.message).group(1))
    g.run_until(t_reset + 0.05)
    a = g.gt_arrays()
    after = a['t'] > t_reset + 1e-9
    assert a['w'][after][0] == 0.0                         # at rest right after the reset
    assert a['y'][after][0] == pytest.approx(CFG_BB.body.S_f - CFG_BB.g * (
        CFG_BB.body.m_m + CFG_BB.spinner.m_p) / CFG_BB.body.k, abs=1e-9)
    assert np.all(np.diff(a['t']) > 0)                     # simulated time never goes back
    g.run_until(t_reset + 1.0)
    assert abs(g.gt[-1][3]) > 10.0                         # the controller spins it up again


def test_stale_sensors_give_zero_and_safe_stop_publishes_zero(graph):
    """Control node on wall time fed by hand: when encoder messages stop for longer than
    sensor_timeout it commands 0 %; safe_stop() commands 0 %."""
    import time as _time
    from graph_harness import ros_args
    from iajr_control.control_node import ControlNode
    from iajr_msgs.msg import EncoderReading, PwmCommand
    from iajr_sim.ros_interface import sensor_qos
    g = graph('basketball', with_control=False, monitor_sim_time=False)
    ctl = ControlNode(context=g.ctx, cli_args=ros_args('basketball', {
        'control_node.mode': 'control', 'control_node.rc.required': False,
        'control_node.initial_estimates': list(TRUE),
        'control_node.sensor_timeout': 0.05}))
    g.nodes.append(ctl)
    g.ex.add_node(ctl)
    g.sim._timer.cancel()                                  # the simulator stays silent
    enc = g.mon.create_publisher(EncoderReading, 'iajr/encoder', sensor_qos())
    got = []
    g.mon.create_subscription(PwmCommand, 'iajr/pwm_cmd', lambda m: got.append(m.duty), 10)
    g.until(lambda: ctl._enc_sub.get_publisher_count() > 0)
    t0 = _time.time()
    for k in range(20):                                    # 20 frames spinning at 10 rad/s
        m = EncoderReading(angle=0.1 * k, index_seen=True)
        t = t0 + 0.01 * k
        m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
        enc.publish(m)
        g.spin(0.01)
    g.until(lambda: len(got) >= 15)
    assert max(got) > 5.0                                  # driving
    n = len(got)
    g.spin(0.3)                                            # no sensor data now
    assert ctl._stale and ctl.n_stale_events == 1
    assert len(got) > n and all(d == 0.0 for d in got[n + 1:])
    assert got[-1] == 0.0
    n = len(got)
    ctl.safe_stop()
    g.until(lambda: len(got) > n)
    assert got[-1] == 0.0


def test_real_time_factor_paces_simulated_time(graph, tmp_path):
    """sim_node.real_time_factor = 5: one simulated second takes at least 0.2 s of wall time
    (lock-step still: every frame answered, none skipped)."""
    import time
    g = graph('basketball', sim={'sim_node.real_time_factor': 5.0},
              control={'control_node.mode': 'control'})
    g.run_until(0.2)
    w0, t0 = time.monotonic(), g.sim.hw.t
    g.run_until(t0 + 1.0)
    assert time.monotonic() - w0 >= 0.95 * 1.0 / 5.0
    # at run time: another pace is taken (the timer is rebuilt); unpaced <-> paced is refused
    from rclpy.parameter import Parameter
    res = g.set_parameters('sim_node', [Parameter('sim_node.real_time_factor', value=2.0)])
    assert res[0].successful
    w0, t0 = time.monotonic(), g.sim.hw.t
    g.run_until(t0 + 0.5)
    assert time.monotonic() - w0 >= 0.95 * 0.5 / 2.0
    res = g.set_parameters('sim_node', [Parameter('sim_node.real_time_factor', value=0.0)])
    assert not res[0].successful and 'restart' in res[0].reason
    t = g.gt_arrays()['t']
    assert np.allclose(np.diff(t), 0.01, atol=1e-6) and g.sim.n_lockstep_timeouts == 0


def test_raw_sensors_accompany_every_frame(graph, tmp_path):
    """iajr/raw_sensors (the undecoded frame, as the bridge publishes it) carries the stamp and
    the counts of the encoder message of the same frame, and the duty at the driver."""
    from iajr_msgs.msg import EncoderReading, RawSensors
    from iajr_sim.ros_interface import sensor_qos
    g = graph('basketball', control={'control_node.mode': 'control',
                                     'control_node.identification_file':
                                         _true_identification(tmp_path)})
    raw, enc = {}, {}
    g.mon.create_subscription(RawSensors, 'iajr/raw_sensors',
                              lambda m: raw.__setitem__(stamp_s(m.header.stamp), m),
                              sensor_qos())
    g.mon.create_subscription(EncoderReading, 'iajr/encoder',
                              lambda m: enc.__setitem__(stamp_s(m.header.stamp), m),
                              sensor_qos())
    g.run_until(1.0)
    common = sorted(set(raw) & set(enc))
    assert len(common) > 50
    cpr = CFG_BB.sensors.encoder.counts_per_rev
    for t in common:
        r, e = raw[t], enc[t]
        assert (r.encoder_count, r.revolutions, r.index_seen) == (e.count, e.revolutions,
                                                                  e.index_seen)
        assert e.angle == pytest.approx(2 * math.pi * (r.revolutions + r.encoder_count / cpr))
        assert r.device_time_us == round(t * 1e6)
    duty = {row[0]: row[4] for row in g.gt}
    assert any(abs(raw[t].duty_applied) > 1.0 for t in common)
    assert all(raw[t].duty_applied == pytest.approx(duty[t]) for t in common if t in duty)


def test_missing_robot_parameter_refused_at_start(tmp_path):
    """A params file without body.k: both nodes refuse to start, naming it."""
    import rclpy
    from graph_harness import CONFIG, new_context
    from iajr_control.control_node import ControlNode
    from iajr_sim.params import ParameterError
    from iajr_sim.sim_node import SimNode
    text = open(os.path.join(CONFIG, 'basketball.yaml')).read()
    bad = tmp_path / 'no_k.yaml'
    bad.write_text('\n'.join(ln for ln in text.split('\n') if not ln.strip().startswith('k:')))
    for cls in (SimNode, ControlNode):
        ctx = new_context()
        try:
            with pytest.raises(ParameterError) as ei:
                cls(context=ctx, cli_args=['--ros-args', '--params-file', str(bad)])
            assert ei.value.field == 'body.k' and 'missing' in str(ei.value)
        finally:
            rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('robot', ['fixed_pivot', 'basketball', 'tapping'])
def test_every_config_runs_identify_then_control(graph, tmp_path, robot):
    """Each config/*.yaml starts both nodes as written (its control_node section passes the
    checks), identifies for 3 s and controls for 2 s with what it identified: finite duties
    within +/-100 %, the spinner spun up in both modes."""
    from iajr_msgs.srv import SaveIdentification, SetMode
    g = graph(robot, sim={'sim_node.clamp_frame': True},
              control={'control_node.mode': 'identify',
                       'control_node.identification_file': str(tmp_path / 'id.yaml')})
    g.run_until(3.0)
    assert g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='idle')).success
    assert g.call(SaveIdentification, '/control_node/save_identification',
                  SaveIdentification.Request(path='')).success
    from rclpy.parameter import Parameter
    assert g.set_parameters('sim_node', [Parameter('sim_node.clamp_frame', value=False)])[
        0].successful
    r = g.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='control'))
    assert r.success, r.message
    t1 = g.sim.hw.t
    g.run_until(t1 + 2.0)
    d = np.array([x for _, x in g.pwm])
    assert np.all(np.isfinite(d)) and np.max(np.abs(d)) <= 100.0
    a = g.gt_arrays()
    wd_id = g.ctl._p['identify.omega_d']
    sel = (a['t'] > 2.0) & (a['t'] < 3.0)
    assert np.mean(a['w'][sel]) == pytest.approx(wd_id, rel=0.05)
    assert np.mean(np.abs(a['w'][a['t'] > t1 + 1.0])) > 0.5 * g.ctl._p['omega_d']


def test_diagnostics_at_1_hz_from_both_nodes(graph, tmp_path):
    """/diagnostics (wall-clock 1 Hz): the sim's status counts frames and commands, the
    controller's reports mode, sensor rate and the lambda bound."""
    import time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    g = graph('basketball', sim={'sim_node.real_time_factor': 2.0},
              control={'control_node.mode': 'control',
                       'control_node.identification_file': _true_identification(tmp_path)})
    got = []
    g.mon.create_subscription(DiagnosticArray, '/diagnostics',
                              lambda m: got.extend((time.monotonic(), s) for s in m.status),
                              QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    g.spin(2.3)
    sim = [(w, s) for w, s in got if s.name.startswith('sim_node')]
    ctl = [(w, s) for w, s in got if s.name.startswith('control_node')]
    assert len(sim) >= 2 and len(ctl) >= 2
    assert 0.8 < sim[-1][0] - sim[-2][0] < 1.2            # 1 Hz
    v = {kv.key: kv.value for kv in sim[-1][1].values}
    assert int(v['frames']) > 100 and int(v['commands']) > 100
    assert v['robot'] == 'basketball' and v['clock'].startswith('sim')
    assert float(v['round_trip_p99_ms']) > 0.0 and int(v['commands_refused']) == 0
    c = {kv.key: kv.value for kv in ctl[-1][1].values}
    assert c['mode'] == 'control' and c['sensors_ok'] == 'True'
    assert float(c['sensor_rate_hz']) == pytest.approx(100.0, rel=1e-6)   # stamps, sim time
    assert float(c['lambda_bound']) == pytest.approx(9.627, abs=1e-3)
    assert ctl[-1][1].level == b'\x00'
