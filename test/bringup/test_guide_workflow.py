"""docs/bringup.md end to end against the emulated Due: the guide's commands, in its order.

One rehearsal of the whole bring-up, as a user would do it (each step a test; they share one
rig and run in file order): the robot file is a copy of config/tapping.yaml (the thesis's own
hardware; its bench is config/fixed_pivot.yaml). Every command given to ``G()`` is taken
verbatim from the guide and run by bash with ``IAJR_ROBOT`` / ``IAJR_PORT`` set, in a scratch
folder (``config`` links to the repository's).

The emulated Due is the "hardware": for the IR calibration its robot is clamped at a known
height and its Sharp sensor follows a *known* curve (b, m differing from the robot file's
nominal values), so the calibration must find that curve from the raw signal.

About 2 minutes, nearly all of it real time on the emulated Due (the bench identification's
three runs take 25-50 s, depending on the machine's load).
"""
import math
import os
import re
import shutil
import time

import pytest
import yaml

import bringup_helpers as bh
from bringup_helpers import G

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip('rclpy', reason='needs the ROS 2 environment (source env.sh)')

TRUE_B, TRUE_M = -0.0095, 160.0        # the emulated sensor's curve (file: -0.0073, 152.5)
H1, H2 = 0.110, 0.210                  # [m] the two heights of the calibration
RC_ON = '1500,1500,1500,1500,2000,1500'


class Rig:
    def __init__(self, root):
        self.root = root
        os.symlink(bh.CONFIG, root / 'config')
        self.robot = root / 'my_robot.yaml'
        shutil.copy(bh.CONFIG / 'tapping.yaml', self.robot)
        self.original = self.robot.read_text()
        self.port = str(root / 'iajr_due')
        self.env = bh.ros_env(IAJR_ROBOT=self.robot, IAJR_PORT=self.port)
        self.sp = bh.Spawner(env=self.env, cwd=str(root))
        self.due = None
        self.bridge = None
        self.control = None
        self.links = 0
        self.failed = False

    # ---- the emulated Due ---------------------------------------------------------------
    def stop_due(self):
        if self.due is not None:
            self.due.interrupt()
            self.due.wait(10)
            assert 'emulated_due: stopped' in self.due.text, self.due.text
            self.due = None

    def start_due(self, command):
        self.stop_due()
        self.due = self.sp.shell(command)
        line = self.due.wait_for(r'emulated Due ready on', 20)[0]
        self.due_pid = int(re.search(r'pid (\d+)', line).group(1))
        self.env['IAJR_DUE_PID'] = str(self.due_pid)
        if self.bridge is not None:
            self.wait_linked()

    def truth_due(self, name, **params):
        path = bh.truth_file(self.root / name, self.robot, clamp=True, **params)
        self.start_due(f'ros2 run iajr_hw_bridge emulated_due --config {path} '
                       f'--link {self.port} --rc {RC_ON}')

    def wait_linked(self, timeout=10.0):
        self.links += 1
        self.bridge.wait_for(r'linked to .iajr-due', timeout, count=self.links)

    # ---- tools ----------------------------------------------------------------------------
    def run(self, command, timeout=60.0, stdin=None):
        p = self.sp.shell(command)
        rc = p.wait(timeout)
        return rc, p

    def ir(self):
        doc = yaml.safe_load(self.robot.read_text())['/**']['ros__parameters']['sensors']['ir']
        return doc['b'], doc['m']


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    r = Rig(tmp_path_factory.mktemp('guide'))
    yield r
    r.sp.close()


@pytest.fixture(autouse=True)
def _in_order(rig, request):
    """Later steps build on earlier ones: after a failure they are skipped (with that reason),
    not run on a broken rig (conftest.py records each test's outcome)."""
    if rig.failed:
        pytest.skip(f'an earlier step of the guide failed: {rig.failed}')
    yield
    if getattr(request.node, 'bringup_call_failed', False):
        rig.failed = request.node.name


def test_4_connect_and_check_the_sensors(rig):
    rig.truth_due('truth_h1.yaml', **{'sensors.ir.b': TRUE_B, 'sensors.ir.m': TRUE_M,
                                      'sensors.ir.mount_dz': H1})
    rig.bridge = rig.sp.shell(G('ros2 run iajr_hw_bridge bridge_node --ros-args --params-file '
                                '$IAJR_ROBOT -p bridge_node.port:=$IAJR_PORT'))
    rig.wait_linked(15)
    hz = rig.sp.shell(G('ros2 topic hz /iajr/encoder'))
    line = hz.wait_for(r'average rate: [\d.]+', 20)[0]
    hz.interrupt()
    rate = float(re.search(r'average rate: ([\d.]+)', line).group(1))
    assert rate == pytest.approx(100.0, rel=0.03)
    rc, p = rig.run(G('ros2 topic echo --once /iajr/raw_sensors'), 20)
    assert rc == 0, p.text
    raw = yaml.safe_load('\n'.join(ln for ln in p.out if ln != '---'))
    # the known curve at H1 (the emulated sensor's noise is a few counts)
    assert raw['ir_adc'] == pytest.approx(TRUE_M / (H1 - TRUE_B), abs=12)
    assert raw['battery_mv'] == round(1000 * 11.6)
    assert raw['duty_applied'] == 0.0
    msg, values = _bridge_status(rig, 'streaming')
    assert msg.startswith('linked to iajr-due') and int(values['frames_good']) > 100


def test_5_ir_calibration_interactive(rig):
    cal = rig.sp.shell(G('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT'), stdin=True)
    cal.wait_for(r'^> Step 1', 20)
    cal.send('')
    cal.wait_for(r'^> caliper height 1', 20)
    cal.send('11.0')
    cal.wait_for(r'^> Step 2', 10)
    # "raise the robot by about 10 cm": the emulated robot comes back at the second height
    rig.truth_due('truth_h2.yaml', **{'sensors.ir.b': TRUE_B, 'sensors.ir.m': TRUE_M,
                                      'sensors.ir.mount_dz': H2})
    cal.send('')
    cal.wait_for(r'^> caliper height 2', 20)
    cal.send('21 cm')
    cal.wait_for(r'^> write b and m into', 10)
    cal.send('y')
    assert cal.wait(20) == 0, cal.text
    b, m = rig.ir()
    assert b == pytest.approx(TRUE_B, rel=0.02) and m == pytest.approx(TRUE_M, rel=0.02)
    # the rest of the file, comments included, is as it was
    old, new = rig.original.splitlines(), rig.robot.read_text().splitlines()
    assert len(old) == len(new)
    changed = [(a, c) for a, c in zip(old, new) if a != c]
    assert [a.split(':')[0].strip() for a, _ in changed] == ['b', 'm']
    for a, c in changed:
        assert a[a.index('#'):] == c[c.index('#'):]
    assert (rig.root / 'ir_calibration.png').stat().st_size > 10_000
    assert 'refused' not in cal.text


def test_5_ir_calibration_step_by_step(rig):
    rig.robot.write_text(rig.original)           # start again from the nominal calibration
    rig.truth_due('truth_h1.yaml', **{'sensors.ir.b': TRUE_B, 'sensors.ir.m': TRUE_M,
                                      'sensors.ir.mount_dz': H1})
    rc, p = rig.run(G('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT --measure-only '
                      '--out low.json'))
    assert rc == 0, p.text
    rig.truth_due('truth_h2.yaml', **{'sensors.ir.b': TRUE_B, 'sensors.ir.m': TRUE_M,
                                      'sensors.ir.mount_dz': H2})
    rc, p = rig.run(G('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT --measure-only '
                      '--out high.json'))
    assert rc == 0, p.text
    assert rig.robot.read_text() == rig.original          # measuring writes nothing
    rc, p = rig.run(G('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT --point low.json '
                      '11.0 --point high.json 21.0 --yes'))
    assert rc == 0, p.text
    b, m = rig.ir()
    assert b == pytest.approx(TRUE_B, rel=0.02) and m == pytest.approx(TRUE_M, rel=0.02)


@pytest.mark.parametrize('args, reason', [
    ('--point high.json 11.0 --point same.json 21.0', 'equal_signals'),
    ('--point low.json 2.5 --point high.json 21.0', 'height_out_of_range'),
    ('--point low.json 11.0 --point high.json 35.0', 'height_out_of_range'),
    ('--point low.json 11.0 --point high.json 11.5', 'heights_too_close'),
    ('--point high.json 11.0 --point low.json 21.0', 'inconsistent'),
    ('--measure-only --out short.json --duration 0.3', 'too_few_samples'),
])
def test_5_degenerate_input_is_refused_with_its_reason(rig, args, reason):
    if not (rig.root / 'same.json').exists():      # a second measurement at the same height
        rc, p = rig.run('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT '
                        '--measure-only --out same.json')
        assert rc == 0, p.text
    before = rig.robot.read_text()
    rc, p = rig.run(f'ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT {args} --yes')
    assert rc == 1, p.text
    assert f'refused: {reason}:' in p.text
    assert rig.robot.read_text() == before
    assert not (rig.root / 'short.json').exists()


def test_5_noisy_average_is_refused(rig):
    rig.truth_due('truth_noisy.yaml', **{'sensors.ir.b': TRUE_B, 'sensors.ir.m': TRUE_M,
                                         'sensors.ir.mount_dz': H1,
                                         'sensors.ir.noise_std': 60.0})
    before = rig.robot.read_text()
    rc, p = rig.run('ros2 run iajr_bringup calibrate_ir --config $IAJR_ROBOT --measure-only '
                    '--out noisy.json --duration 1.5')
    assert rc == 1 and 'refused: noisy:' in p.text, p.text
    assert rig.robot.read_text() == before and not (rig.root / 'noisy.json').exists()


def _check_rule_held(trace_path, hold=1.0, threshold=0.0013):
    """Independent check of the stop rule on a saved trace: over the last ``hold`` s no
    estimate changed by more than ``threshold`` per 10 ms step."""
    from iajr_bringup.identification_run import load_trace
    import numpy as np
    a = load_trace(trace_path).array()
    tail = a[a[:, 0] >= a[-1, 0] - hold + 1e-6]
    d = np.abs(np.diff(tail[:, 1:4], axis=0)) * 0.01 / np.diff(tail[:, 0])[:, None]
    assert len(tail) >= 0.9 * hold * 100 and d.max() < threshold
    # ... and it did not hold over the whole run (the rule decided, not the timer)
    head = a[: int(len(a) / 4)]
    d0 = np.abs(np.diff(head[:, 1:4], axis=0)) * 0.01 / np.diff(head[:, 0])[:, None]
    assert d0.max() > threshold
    return a


def test_6_bench_identification_three_runs(rig):
    from iajr_control.identification import load_identification
    from iajr_control.plant import spinner_plant
    from iajr_sim.params import load_config
    rig.start_due(G('ros2 run iajr_hw_bridge emulated_due --config config/fixed_pivot.yaml '
                    '--link $IAJR_PORT --rc 1500,1500,1500,1500,2000,1500'))
    rig.control = rig.sp.shell(G('ros2 run iajr_control control_node --ros-args --params-file '
                                 '$IAJR_ROBOT'))
    rig.control.wait_for(r'mode idle', 20)
    rc, p = rig.run(G('ros2 run iajr_bringup bench_identify --omega-d 5 --initial blue '
                      '--initial orange --initial green --min-duration 5 --out spinner.yaml '
                      '--yes'), timeout=150)
    assert rc == 0, p.text
    assert len(re.findall(r'^run (blue|orange|green): converged after', p.text, re.M)) == 3
    assert p.text.count('0 % commanded and applied at the driver') >= 3
    true = spinner_plant(load_config(bh.CONFIG / 'fixed_pivot.yaml'))
    amp = math.hypot(true.a3, true.a4)
    for label, ini in (('blue', [0, 0, 0]), ('orange', [0, 10, 10]), ('green', [2.3, 30, 30])):
        ident = load_identification(rig.root / f'spinner.{label}.yaml')
        assert ident.a2 == pytest.approx(true.a2, rel=0.03), label
        assert ident.a3 == pytest.approx(true.a3, abs=0.05 * amp), label
        assert ident.a4 == pytest.approx(true.a4, abs=0.05 * amp), label
        c = ident.conditions
        assert c['initial'] == [float(v) for v in ini] and c['omega_d'] == 5.0
        assert c['stop_reason'] == 'converged' and c['adapting_time'] >= 5.0
        assert c['V_b'] == 11.6 and c['V_b_measured'] == pytest.approx(11.6, abs=0.01)
        for key in ('lam', 'gamma1', 'gamma2', 'estimator', 'duration', 'date'):
            assert key in c
        _check_rule_held(rig.root / f'spinner.{label}.csv')
    best = load_identification(rig.root / 'spinner.yaml')
    assert best.a2 == pytest.approx(true.a2, rel=0.03)
    assert (rig.root / 'spinner_runs.png').stat().st_size > 20_000
    leftovers = [f for f in os.listdir(rig.root) if f.endswith('.tmp')]
    assert not leftovers


def _raw_duties(rig, n=100):
    """duty_applied at the driver in ``n`` consecutive raw frames (as ros2 topic echo shows)."""
    p = rig.sp.shell('ros2 topic echo /iajr/raw_sensors --field duty_applied')
    p.wait_for(r'^-?\d', 20, count=n)
    p.interrupt()
    p.wait(10)
    return [float(v) for v in p.out if re.match(r'^-?\d', v)]


def test_6_ctrl_c_mid_run_stops_the_motor_and_saves_nothing(rig):
    bench = rig.sp.shell('ros2 run iajr_bringup bench_identify --omega-d 5 --initial 0,10,10 '
                         '--min-duration 60 --out interrupted.yaml --yes')
    bench.wait_for(r't=\s+2\.\d s', 30)
    duties = _raw_duties(rig, 30)
    assert max(abs(d) for d in duties) > 1.0         # it was driving the spinner
    bench.interrupt()
    assert bench.wait(20) == 130, bench.text
    assert 'interrupted' in bench.text and 'nothing saved' in bench.text
    assert not (rig.root / 'interrupted.yaml').exists()
    assert not [f for f in os.listdir(rig.root) if f.endswith('.tmp')]
    duties = _raw_duties(rig, 100)
    assert len(duties) >= 100 and all(d == 0.0 for d in duties)


def test_7_first_hops_with_the_identified_spinner_and_recording(rig):
    from iajr_control.identification import load_identification
    rig.control.interrupt()
    assert rig.control.wait(15) == 0
    rig.start_due(G('ros2 run iajr_hw_bridge emulated_due --config $IAJR_ROBOT --link $IAJR_PORT '
                    '--rc 1500,1500,1500,1500,2000,1500'))
    rig.control = rig.sp.shell(G(
        'ros2 run iajr_control control_node --ros-args --params-file $IAJR_ROBOT -p '
        'control_node.identification_file:=spinner.yaml -p control_node.mode:=control -p '
        'control_node.rc.omega_d_max:=20.0'))
    rig.control.wait_for(r'mode control', 20)
    rec = rig.sp.shell(G('ros2 run iajr_bringup recorder --ros-args -p output_dir:=runs/hop1'))
    rec.wait_for(r'recording \d+ topics', 20)
    enc = rig.root / 'runs' / 'hop1' / 'iajr.encoder.csv'
    end = time.monotonic() + 30                  # a few seconds of the robot under control
    while not (enc.exists() and enc.read_text().count('\n') > 400):
        assert time.monotonic() < end, rec.text
        time.sleep(0.2)
    rc, p = rig.run('ros2 topic echo --once /iajr/controller_state', 20)
    st = yaml.safe_load('\n'.join(ln for ln in p.out if ln != '---'))
    ident = load_identification(rig.root / 'spinner.yaml')
    # the control mode runs on the saved estimates, at the stick's speed (mid: 10 rad/s)
    assert (st['mode'], st['a2'], st['a3'], st['a4']) == (2, ident.a2, ident.a3, ident.a4)
    assert st['omega_d'] == pytest.approx(10.0, abs=0.01)
    assert st['spinner_velocity'] == pytest.approx(10.0, abs=2.0)
    rec.interrupt()
    assert rec.wait(15) == 0, rec.text
    run = rig.root / 'runs' / 'hop1'
    manifest = yaml.safe_load((run / 'manifest.yaml').read_text())
    assert manifest['recorder']['complete'] is True
    assert manifest['topics']['/iajr/encoder']['rows'] > 300
    rc, p = rig.run(G('ros2 run iajr_bringup plot_run runs/hop1'))
    assert rc == 0, p.text
    for name in ('spinner_speed.png', 'height.png', 'pwm.png', 'estimates.png'):
        assert (run / 'plots' / name).stat().st_size > 10_000


def _bridge_status(rig, want, budget=40.0):
    """Run the guide's diagnostics command until the bridge's status message contains
    ``want`` (other publishers' arrays may come first); returns (message, values)."""
    end = time.monotonic() + budget
    while time.monotonic() < end:
        rc, p = rig.run(G('ros2 topic echo --once /diagnostics'), 20)
        doc = yaml.safe_load('\n'.join(ln for ln in p.out if ln != '---')) or {}
        for st in doc.get('status', []):
            if st['name'].endswith('serial link') and want in st['message']:
                return st['message'], {kv['key']: kv['value'] for kv in st['values']}
    raise AssertionError(f'no bridge status with {want!r} within {budget} s')


def test_10_when_the_link_drops(rig):
    rc, _ = rig.run(G('kill -USR1 $IAJR_DUE_PID'))
    assert rc == 0
    rig.bridge.wait_for(r'serial link on .* lost', 5)
    msg, v1 = _bridge_status(rig, 'not connected')
    assert msg.startswith('device not connected on ' + rig.port)
    _, v2 = _bridge_status(rig, 'not connected')
    while float(v2['state_age_s']) < float(v1['state_age_s']) + 0.9:     # a later report
        _, v2 = _bridge_status(rig, 'not connected')
    assert v2['published_frames'] == v1['published_frames']      # nothing (stale) published
    rc, _ = rig.run(G('kill -USR2 $IAJR_DUE_PID'))
    assert rc == 0
    rig.wait_linked(10)
    msg, v3 = _bridge_status(rig, 'streaming')
    assert int(v3['published_frames']) > int(v2['published_frames'])
