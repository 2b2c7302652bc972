"""The recorder: a 10 s basketball run round-trips through its CSV files, and a recorder stopped
by SIGTERM leaves complete files.

In-process run: sim node (lock-step simulated time) + control node (control mode on the true
spinner coefficients, RC not required) + the recorder + a plain subscriber node, one fresh
``rclpy.Context`` with discovery off (nothing else can talk to it), one executor. Every message
the subscriber saw must be a row of the recorder's file, value for value, in order.
"""
import os
import time

import pytest
import yaml

import bringup_helpers as bh

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip('rclpy', reason='needs the ROS 2 environment (source env.sh)')

from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from iajr_bringup.csv_record import file_stem_for_topic, flatten, read_csv  # noqa: E402
from iajr_bringup.recorder import RecorderNode  # noqa: E402
from iajr_bringup.ros_tools import KNOWN_TOPICS, message_class, qos_for  # noqa: E402

DURATION = 10.0


def _context():
    ctx = Context()
    old = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    try:
        rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    finally:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = old or 'LOCALHOST'
    return ctx


def _args(params_file, overrides):
    out = ['--ros-args', '--params-file', str(params_file)]
    for k, v in overrides.items():
        v = ('true' if v else 'false') if isinstance(v, bool) else v
        out += ['-p', f'{k}:={v}']
    return out


@pytest.fixture(scope='module')
def basketball_run(tmp_path_factory):
    from iajr_control.control_node import ControlNode
    from iajr_control.identification import Identification, save_identification
    from iajr_control.plant import spinner_plant
    from iajr_sim.params import load_config
    from iajr_sim.ros_interface import make_executor
    from iajr_sim.sim_node import SimNode
    tmp_path = tmp_path_factory.mktemp('recording')
    cfg_path = bh.CONFIG / 'basketball.yaml'
    pl = spinner_plant(load_config(cfg_path))
    ident = tmp_path / 'true_spinner.yaml'
    save_identification(ident, Identification(a2=pl.a2, a3=pl.a3, a4=pl.a4,
                                              robot='basketball', estimator='true'))
    ctx = _context()
    nodes = []
    try:
        out_dir = tmp_path / 'run'
        rec = RecorderNode(context=ctx, cli_args=_args(cfg_path, {
            'use_sim_time': True, 'output_dir': str(out_dir), 'flush_period': 0.5}))
        nodes.append(rec)
        sub = Node('test_subscriber', context=ctx,
                   parameter_overrides=[Parameter('use_sim_time', value=True)])
        nodes.append(sub)
        seen = {}
        for name, (type_name, kind) in KNOWN_TOPICS.items():
            full = sub.resolve_topic_name(name)
            seen[full] = []
            sub.create_subscription(message_class(type_name), name, seen[full].append,
                                    qos_for(kind, depth=1000))
        sim = SimNode(context=ctx, cli_args=_args(cfg_path, {
            'sim_node.sim_time': True, 'sim_node.lockstep_timeout': 5.0,
            'sim_node.wait_for_controller': True}))
        nodes.append(sim)
        ctl = ControlNode(context=ctx, cli_args=_args(cfg_path, {
            'use_sim_time': True, 'control_node.rc.required': False,
            'control_node.identification_file': str(ident), 'control_node.mode': 'control'}))
        nodes.append(ctl)
        ex = make_executor(ctx)
        for n in nodes:
            ex.add_node(n)
        end = time.monotonic() + 120.0
        while sim.hw.t < DURATION:
            assert time.monotonic() < end, f'simulation stuck at {sim.hw.t} s'
            ex.spin_once(timeout_sec=0.05)
        ex.remove_node(sim)                 # stop the robot, then let everything in flight arrive
        quiet, last = 0, None
        while quiet < 20:
            ex.spin_once(timeout_sec=0.01)
            now = (sum(len(v) for v in seen.values()), sum(w.rows for w in rec.writers.values()))
            quiet = quiet + 1 if now == last else 0
            last = now
        rec.safe_stop()
        yield {'dir': out_dir, 'seen': seen, 'rec': rec, 'cfg': load_config(cfg_path)}
        ex.shutdown()
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_a_10_s_basketball_run_round_trips(basketball_run):
    run = basketball_run['dir']
    seen = basketball_run['seen']
    manifest = yaml.safe_load((run / 'manifest.yaml').read_text())
    assert manifest['recorder']['complete'] is True
    checked = 0
    for topic, msgs in seen.items():
        path = run / (file_stem_for_topic(topic) + '.csv')
        if not msgs:
            assert topic in ('/iajr/rc', '/iajr/raw_sensors', '/diagnostics') or \
                not path.exists(), topic
            continue
        header, rows = read_csv(path)
        names = flatten(msgs[0])[0]
        assert header == ['time'] + names, topic
        got = [r[1:] for r in rows]
        want = [flatten(m)[1] for m in msgs if flatten(m)[0] == names]
        assert got == want, f'{topic}: {len(got)} rows vs {len(want)} messages'
        # every message is in one of the topic's files (one per flattened layout)
        files = manifest['topics'][topic]['files']
        assert sum(len(read_csv(run / f)[1]) for f in files) == len(msgs) == \
            manifest['topics'][topic]['rows'], topic
        checked += 1
        # first column: the recorder's (simulated) clock at reception, in order
        t = [float(r[0]) for r in rows]
        assert t == sorted(t) and 0.0 <= t[0] and t[-1] <= DURATION + 0.5
    assert checked >= 6
    # 100 Hz for 10 s of simulated time on the sensor topics, values exactly as published
    enc = seen['/iajr/encoder']
    assert len(enc) == pytest.approx(DURATION * 100, abs=3)
    header, rows = read_csv(run / 'iajr.encoder.csv')
    i = header.index('angle')
    assert [float(r[i]) for r in rows] == [m.angle for m in enc]
    # reception time is the frame's own time (lock-step: /clock first, then the frame)
    st = header.index('header.stamp.sec'), header.index('header.stamp.nanosec')
    for r in rows[::50]:
        stamp = int(r[st[0]]) + int(r[st[1]]) * 1e-9
        assert 0.0 <= float(r[0]) - stamp < 0.0105


def test_the_recording_plots(basketball_run, tmp_path):
    from iajr_bringup.run_plots import plot_recording
    res = plot_recording(str(basketball_run['dir']), str(tmp_path / 'plots'))
    names = sorted(os.path.basename(f) for f in res['figures'])
    assert names == ['estimates.png', 'height.png', 'jump_apexes.png', 'pwm.png',
                     'spinner_speed.png']
    # the robot jumps: flights with apexes above the springs' free length
    s = res['summary']
    assert s['jumps'] >= 5 and s['apex_last5_mean'] > basketball_run['cfg'].body.S_f


def test_sigterm_leaves_complete_files(spawn, tmp_path):
    import signal
    sim = spawn('ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file',
                str(bh.CONFIG / 'fixed_pivot.yaml'))
    rec = spawn('ros2', 'run', 'iajr_bringup', 'recorder', '--ros-args', '-p',
                f'output_dir:={tmp_path / "r"}', '-p', 'flush_period:=0.3',
                '-p', 'topics:=[iajr/encoder, iajr/raw_sensors, /diagnostics, /no/such/topic]')
    rec.wait_for(r'recording 4 topics', 20)
    path = tmp_path / 'r' / 'iajr.encoder.csv'
    end = time.monotonic() + 20
    while not (path.exists() and path.stat().st_size > 20_000):   # data flowing, flushed
        assert time.monotonic() < end, rec.text + sim.text
        time.sleep(0.1)
    rec.popen.send_signal(signal.SIGTERM)     # ros2 run forwards it to the recorder
    rec.wait(15)
    assert 'SIGTERM received' in rec.text
    manifest = yaml.safe_load((tmp_path / 'r' / 'manifest.yaml').read_text())
    assert manifest['recorder']['complete'] is True
    assert manifest['pending'] == ['/no/such/topic']
    for name in ('iajr.encoder.csv', 'iajr.raw_sensors.csv'):
        text = (tmp_path / 'r' / name).read_text()
        assert text.endswith('\n')
        header, rows = read_csv(tmp_path / 'r' / name)
        assert len(rows) > 100 and all(len(r) == len(header) for r in rows)
        assert manifest['topics']['/' + name[:-4].replace('.', '/')]['rows'] == len(rows)
