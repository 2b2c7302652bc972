"""``ros2 topic`` and ``ros2 node`` against real nodes in other processes (DDS on localhost).

One talker node (test/ros2cli/nodes/talker.py, plain rclpy) runs for the whole module:

  /imu    sensor_msgs/msg/Imu         reliable, 50 Hz (nested messages, float64[9] arrays)
  /range  sensor_msgs/msg/Range       best effort (float32 fields)
  /joint  sensor_msgs/msg/JointState  reliable (sequences)
  /mixed  std_msgs/msg/String         one reliable and one best-effort publisher
  /_hidden_topic std_msgs/msg/String  (hidden)
  /cmd    std_msgs/msg/String         subscription only

Graph queries retry while discovery is incomplete instead of sleeping a fixed time.
"""

import os
import re
import signal
import time

import pytest
from conftest import CLI, Proc, node_cmd, retry_until

pytestmark = pytest.mark.ros

TALKER = 'cli_test_talker'
IMU_YAML = ('{header: {frame_id: imu_link}, orientation: {w: 1.0}, '
            'orientation_covariance: [0.1, 0, 0, 0, 0.2, 0, 0, 0, 0.3], '
            'angular_velocity: {z: -2.5}, linear_acceleration: {z: 9.81}}')
EXPECTED_IMU = (
    'header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: imu_link\n'
    'orientation:\n  x: 0.0\n  y: 0.0\n  z: 0.0\n  w: 1.0\n'
    'orientation_covariance:\n- 0.1\n- 0.0\n- 0.0\n- 0.0\n- 0.2\n- 0.0\n- 0.0\n- 0.0\n- 0.3\n'
    'angular_velocity:\n  x: 0.0\n  y: 0.0\n  z: -2.5\n'
    'angular_velocity_covariance:\n' + '- 0.0\n' * 9 +
    'linear_acceleration:\n  x: 0.0\n  y: 0.0\n  z: 9.81\n'
    'linear_acceleration_covariance:\n' + '- 0.0\n' * 9 +
    '---\n')
VISIBLE = ['/cmd', '/imu', '/joint', '/mixed', '/parameter_events', '/range', '/rosout']


@pytest.fixture(scope='module')
def talker():
    proc = Proc(node_cmd(
        'talker.py', '--name', TALKER, '--rate', '50',
        '--pub', '/imu', 'sensor_msgs/msg/Imu', IMU_YAML,
        '--pub', '/range', 'sensor_msgs/msg/Range',
        '{radiation_type: 1, field_of_view: 0.5, min_range: 0.02, max_range: 0.8, range: 0.1}',
        'best_effort',
        '--pub', '/joint', 'sensor_msgs/msg/JointState',
        "{name: [spinner, 'yes'], position: [1.5, -0.25]}",
        '--pub', '/mixed', 'std_msgs/msg/String', '{data: m}', 'reliable',
        '--pub', '/mixed', 'std_msgs/msg/String', '{data: m}', 'best_effort',
        '--pub', '/_hidden_topic', 'std_msgs/msg/String',
        '--sub', '/cmd', 'std_msgs/msg/String'))
    try:
        proc.wait_for('^READY$')
        yield proc
    finally:
        proc.kill()


def _lines(p):
    return p.stdout.splitlines()


# --------------------------------------------------------------------------- list / info
def test_topic_list_forms(talker, ros2_all):
    expected = [
        VISIBLE,
        ['/cmd [std_msgs/msg/String]', '/imu [sensor_msgs/msg/Imu]',
         '/joint [sensor_msgs/msg/JointState]', '/mixed [std_msgs/msg/String]',
         '/parameter_events [rcl_interfaces/msg/ParameterEvent]',
         '/range [sensor_msgs/msg/Range]', '/rosout [rcl_interfaces/msg/Log]'],
        ['8'],
        sorted(VISIBLE + ['/_hidden_topic'])]
    procs = retry_until(
        lambda: ros2_all(['topic', 'list'], ['topic', 'list', '-t'],
                         ['topic', 'list', '-c', '--include-hidden-topics'],
                         ['topic', '--include-hidden-topics', 'list']),
        lambda ps: [_lines(p) for p in ps] == expected)
    assert [_lines(p) for p in procs] == expected
    assert [p.popen.returncode for p in procs] == [0, 0, 0, 0]


def test_topic_list_verbose(talker, ros2):
    p = retry_until(lambda: ros2('topic', 'list', '-v'),
                    lambda p: ' * /cmd [std_msgs/msg/String] 1 subscriber' in p.stdout
                    and '/range' in p.stdout)
    text = p.stdout
    published, subscribed = text.split('\n\nSubscribed topics:\n')
    assert published.splitlines() == [
        'Published topics:',
        ' * /imu [sensor_msgs/msg/Imu] 1 publisher',
        ' * /joint [sensor_msgs/msg/JointState] 1 publisher',
        ' * /mixed [std_msgs/msg/String] 2 publishers',
        # the talker's and the CLI node's own
        ' * /parameter_events [rcl_interfaces/msg/ParameterEvent] 2 publishers',
        ' * /range [sensor_msgs/msg/Range] 1 publisher',
        ' * /rosout [rcl_interfaces/msg/Log] 2 publishers']
    assert subscribed.splitlines()[0] == ' * /cmd [std_msgs/msg/String] 1 subscriber'
    assert text.endswith('\n\n')


def test_topic_info(talker, ros2_all):
    mixed, cmd, typ = retry_until(
        lambda: ros2_all(['topic', 'info', '/mixed'], ['topic', 'info', '/cmd', '-v'],
                         ['topic', 'type', '/joint']),
        lambda ps: 'Publisher count: 2' in ps[0].stdout
        and f'Node name: {TALKER}' in ps[1].stdout)
    assert (mixed.popen.returncode, mixed.stdout) == (
        0, 'Type: std_msgs/msg/String\nPublisher count: 2\nSubscription count: 0\n')
    blocks = cmd.stdout.split('\n\n')
    assert blocks[:3] == ['Type: std_msgs/msg/String', 'Publisher count: 0',
                          'Subscription count: 1']
    endpoint = blocks[3].splitlines()
    assert endpoint[:3] == [f'Node name: {TALKER}', 'Node namespace: /',
                            'Topic type: std_msgs/msg/String']
    assert re.fullmatch(r'Topic type hash: RIHS01_[0-9a-f]{64}', endpoint[3])
    assert endpoint[4] == 'Endpoint type: SUBSCRIPTION'
    assert re.fullmatch(r'GID: ([0-9a-f]{2}\.){15}[0-9a-f]{2}', endpoint[5])
    assert endpoint[6:9] == ['QoS profile:', '  Reliability: RELIABLE',
                             '  History (Depth): UNKNOWN']  # not part of DDS discovery data
    assert typ.stdout == 'sensor_msgs/msg/JointState\n'


def test_unknown_topics_are_errors(talker, ros2_bg):
    # Started together: each waits out the discovery grace before giving up.
    echo = ros2_bg('topic', 'echo', '/no_such_topic')
    info = ros2_bg('topic', 'info', '/no_such_topic')
    typ = ros2_bg('topic', 'type', '/no_such_topic')
    assert echo.wait(20) == 1
    assert echo.stdout == 'WARNING: topic [/no_such_topic] does not appear to be published yet\n'
    assert echo.stderr == 'Could not determine the type for the passed topic\n'
    assert (info.wait(20), info.stderr) == (1, "Unknown topic '/no_such_topic'\n")
    assert (typ.wait(20), typ.stdout) == (1, '')


# --------------------------------------------------------------------------- echo
def test_echo_once_nested_message(talker, ros2_all):
    full, field = ros2_all(
        ['topic', 'echo', '/imu', '--once'],
        ['topic', 'echo', '/imu', 'sensor_msgs/msg/Imu', '--once', '--field', 'header'])
    assert (full.popen.returncode, full.stdout, full.stderr) == (0, EXPECTED_IMU, '')
    assert field.stdout == 'stamp:\n  sec: 0\n  nanosec: 0\nframe_id: imu_link\n---\n'


def test_echo_float32_and_options(talker, ros2_all):
    t0 = time.monotonic()
    rng, csv, no_arr, position, name, nope, reliable = ros2_all(
        ['topic', 'echo', '/range', '--once'],
        ['topic', 'echo', '/joint', '--once', '--csv'],
        ['topic', 'echo', '/joint', '--once', '--no-arr'],
        ['topic', 'echo', '/joint', '--once', '--field', 'position'],
        ['topic', 'echo', '/joint', '--once', '--field', 'name'],
        ['topic', 'echo', '/joint', '--once', '--field', 'nope'],
        # A reliable subscription cannot match the best-effort /range publisher.
        ['topic', 'echo', '/range', '--qos-reliability', 'reliable', '--timeout', '1.5'])
    assert rng.stdout == (
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n"
        'radiation_type: 1\n'
        'field_of_view: 0.5\n'  # exact in float32
        'min_range: 0.019999999552965164\n'
        'max_range: 0.800000011920929\n'
        'range: 0.10000000149011612\n'
        'variance: 0.0\n---\n')
    assert csv.stdout == '0,0,,spinner,yes,1.5,-0.25,,\n'
    assert no_arr.stdout == (
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n"
        "name: '<sequence type: string, length: 2>'\n"
        "position: '<sequence type: double, length: 2>'\n"
        "velocity: '<sequence type: double, length: 0>'\n"
        "effort: '<sequence type: double, length: 0>'\n---\n")
    assert position.stdout == "array('d', [1.5, -0.25])\n---\n"
    assert name.stdout == "['spinner', 'yes']\n---\n"
    assert nope.popen.returncode == 1
    assert nope.stderr.startswith("Invalid field 'nope': ")
    assert (reliable.popen.returncode, reliable.stdout) == (0, '')
    assert time.monotonic() - t0 >= 1.5


def test_echo_adapts_qos_to_mixed_publishers(talker, ros2):
    p = ros2('topic', 'echo', '/mixed', '--once')
    assert p.stdout == (
        'Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. Falling '
        'back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all publishers\n'
        'data: m\n---\n')


# --------------------------------------------------------------------------- hz
def test_hz_reports_the_publish_rate(talker, ros2_bg):
    p = ros2_bg('topic', 'hz', '/imu')
    small = ros2_bg('topic', 'hz', '/imu', '-w', '5')
    rates = p.wait_for(r'^average rate: ', timeout=20, count=3)
    small.wait_for(r'^average rate: ', timeout=10, count=2)
    p.signal(signal.SIGINT)
    small.signal(signal.SIGTERM)
    assert p.wait(10) == 2  # Ctrl-C
    assert small.wait(10) == 15  # SIGTERM
    stats = [ln for ln in p.lines if ln.startswith('\t')]
    assert len(stats) >= 3
    for line in stats:
        assert re.fullmatch(
            r'\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+', line), line
    for line in rates:
        assert re.fullmatch(r'average rate: \d+\.\d{3}', line)
        assert float(line.split()[-1]) == pytest.approx(50.0, rel=0.05)
    windows = [int(s.split()[-1]) for s in stats[:3]]
    # One report a second: the window grows by about 50 intervals each time.
    assert windows[0] >= 45 and all(40 <= b - a <= 60 for a, b in zip(windows, windows[1:]))
    assert [ln.split()[-1] for ln in small.lines if ln.startswith('\t')][:2] == ['5', '5']


# --------------------------------------------------------------------------- pub
def test_pub_to_echo_round_trip(ros2, ros2_bg):
    echo = ros2_bg('topic', 'echo', '/chat', 'std_msgs/msg/String')
    pub = ros2('topic', 'pub', '-t', '3', '-r', '10', '/chat', 'std_msgs/msg/String',
               '{data: hello}')
    assert pub.popen.returncode == 0, pub.stderr
    lines = _lines(pub)
    assert lines[lines.index('publisher: beginning loop') + 1:] == [
        "publishing #1: std_msgs.msg.String(data='hello')", '',
        "publishing #2: std_msgs.msg.String(data='hello')", '',
        "publishing #3: std_msgs.msg.String(data='hello')", '']
    assert all(ln == 'Waiting for at least 1 matching subscription(s)...'
               for ln in lines[:lines.index('publisher: beginning loop')])
    # The first sample can race the subscriber's own match; the later ones arrive.
    echo.wait_for('^data: hello$', count=2, timeout=10)
    assert set(echo.lines) == {'data: hello', '---'}


def test_pub_custom_message_with_auto_header(ros2, ros2_bg):
    echo = ros2_bg('topic', 'echo', '/enc', 'iajr_msgs/msg/EncoderReading',
                   '--qos-reliability', 'reliable', '--qos-durability', 'transient_local',
                   '--once')
    t0 = time.time()
    pub = ros2('topic', 'pub', '--once', '/enc', 'iajr_msgs/msg/EncoderReading',
               '{header: auto, count: 1023, revolutions: -2, counts_per_rev: 4096, '
               'index_seen: true, angle: -12.5, angular_velocity: 0.25}')
    assert pub.popen.returncode == 0, pub.stderr
    assert echo.wait(15) == 0, echo.stderr
    text = echo.stdout
    sec = int(re.search(r'^    sec: (\d+)$', text, re.M).group(1))
    assert t0 - 2 <= sec <= time.time() + 1
    assert text.endswith(
        "  frame_id: ''\ncount: 1023\nrevolutions: -2\ncounts_per_rev: 4096\n"
        'index_seen: true\nangle: -12.5\nangular_velocity: 0.25\n---\n')


def test_pub_errors(ros2):
    p = ros2('topic', 'pub', '/x', 'std_msgs/msg/Nope', '{}')
    assert (p.popen.returncode, p.stderr) == (1, 'The passed message type is invalid\n')
    p = ros2('topic', 'pub', '/x', 'std_msgs/msg/String', '[1, 2]')
    assert p.stderr == 'The passed value needs to be a dictionary in YAML format\n'
    p = ros2('topic', 'pub', '-w', '0', '--once', '/x', 'std_msgs/msg/String', '{nope: 1}')
    assert p.stderr == "Failed to populate field: 'String' object has no attribute 'nope'\n"


# --------------------------------------------------------------------------- node list
def test_node_list(talker, ros2_all):
    plain, every, count = retry_until(
        lambda: ros2_all(['node', 'list'], ['node', 'list', '-a'], ['node', 'list', '-c']),
        lambda ps: ps[0].stdout == f'/{TALKER}\n' and ps[2].stdout == '1\n'
        and f'/{TALKER}' in _lines(ps[1]))
    assert (plain.popen.returncode, plain.stdout, count.stdout) == (0, f'/{TALKER}\n', '1\n')
    # The CLI's own node is hidden and named after its PID.
    assert f'/_ros2cli_{every.pid}' in _lines(every)
    assert f'/{TALKER}' in _lines(every)
    assert _lines(every) == sorted(_lines(every))


def test_run_node_with_ros_args(ros2, ros2_bg, tmp_path):
    # A fake install prefix whose package 'fakepkg' has our talker as executable 'talker'.
    prefix = tmp_path / 'prefix'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'fakepkg').write_text('')
    exe = prefix / 'lib' / 'fakepkg' / 'talker'
    exe.parent.mkdir(parents=True)
    exe.write_text('#!/bin/sh\nexec "%s" "%s" "$@"\n' % (CLI[0], node_cmd('talker.py')[1]))
    exe.chmod(0o755)
    env = dict(os.environ, AMENT_PREFIX_PATH=f'{prefix}{os.pathsep}'
               + os.environ['AMENT_PREFIX_PATH'])
    run = ros2_bg('run', 'fakepkg', 'talker', '--pub', 'chatter', 'std_msgs/msg/String',
                  '{data: hi}', '--ros-args', '-r', '__node:=renamed', '-r', '__ns:=/demo',
                  env=env)
    run.wait_for('^READY$')
    p = retry_until(lambda: ros2('node', 'list'), lambda p: '/demo/renamed' in _lines(p))
    assert '/demo/renamed' in _lines(p)
    p = ros2('topic', 'echo', '/demo/chatter', '--once')
    assert p.stdout == 'data: hi\n---\n'
    run.signal(signal.SIGINT)  # forwarded to the node, which exits cleanly
    assert run.wait(10) == 0
