"""Issue 2 acceptance: a custom iajr_msgs message round-trips between two processes over DDS.

Both ends are plain rclpy processes (test/ros2cli/nodes), so this checks the generated
iajr_msgs type support itself; the last test reads the same message with our ``ros2``.
"""

import json

import pytest
from conftest import node_cmd

pytestmark = pytest.mark.ros

SENT = {
    'header': {'stamp': {'sec': 1700000000, 'nanosec': 123456789}, 'frame_id': 'spinner'},
    'count': 4095, 'revolutions': -3, 'counts_per_rev': 4096, 'index_seen': True,
    # Not exactly representable in binary: must arrive bit for bit all the same.
    'angle': -18.849555921538759, 'angular_velocity': 0.1,
}


def test_encoder_reading_round_trips_between_processes(spawn):
    listener = spawn(*node_cmd('listener.py', '/iajr/encoder', 'iajr_msgs/msg/EncoderReading',
                               '--count', '3'))
    listener.wait_for('^READY$')
    talker = spawn(*node_cmd('talker.py', '--name', 'encoder_talker', '--rate', '20',
                             '--pub', '/iajr/encoder', 'iajr_msgs/msg/EncoderReading',
                             json.dumps(SENT)))
    talker.wait_for('^READY$')
    assert listener.wait(20) == 0, listener.stderr
    received = [json.loads(line) for line in listener.lines[1:]]
    assert len(received) == 3
    assert all(msg == SENT for msg in received)
    assert list(received[0]) == ['header', 'count', 'revolutions', 'counts_per_rev',
                                 'index_seen', 'angle', 'angular_velocity']


def test_other_iajr_messages_round_trip(spawn):
    sent = {'duty': -37.5}
    listener = spawn(*node_cmd('listener.py', '/iajr/pwm', 'iajr_msgs/msg/PwmCommand',
                               '--count', '1'))
    listener.wait_for('^READY$')
    spawn(*node_cmd('talker.py', '--name', 'pwm_talker', '--rate', '20',
                    '--pub', '/iajr/pwm', 'iajr_msgs/msg/PwmCommand', json.dumps(sent)))
    assert listener.wait(20) == 0, listener.stderr
    assert json.loads(listener.lines[1])['duty'] == -37.5


def test_echo_shows_a_custom_message(spawn, ros2):
    spawn(*node_cmd('talker.py', '--name', 'encoder_talker', '--rate', '20',
                    '--pub', '/iajr/encoder', 'iajr_msgs/msg/EncoderReading',
                    json.dumps(SENT))).wait_for('^READY$')
    p = ros2('topic', 'echo', '/iajr/encoder', '--once')
    assert (p.popen.returncode, p.stderr) == (0, '')
    assert p.stdout == (
        'header:\n  stamp:\n    sec: 1700000000\n    nanosec: 123456789\n'
        '  frame_id: spinner\n'
        'count: 4095\nrevolutions: -3\ncounts_per_rev: 4096\nindex_seen: true\n'
        f'angle: {SENT["angle"]!r}\nangular_velocity: 0.1\n---\n')
