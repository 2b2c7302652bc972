"""Message <-> YAML/CSV conversion of our ros2 command, in process (no DDS).

Expected texts are written out by hand from ros2cli's rules (field order of the .msg file,
PyYAML block style with list items at the parent key's indent, floats as repr with '.0e'
exponents, quoting of ambiguous strings), not captured from our own output.
"""

import array
import math

import numpy
import pytest
from iajr_ros2cli import msgconv

pytestmark = pytest.mark.ros

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from iajr_msgs.msg import EncoderReading  # noqa: E402
from sensor_msgs.msg import Imu, JointState, Range  # noqa: E402
from std_msgs.msg import Empty, Float64, Header, String, UInt8MultiArray  # noqa: E402


def test_nested_message_with_fixed_arrays_to_yaml():
    m = Imu()
    m.header.stamp.sec = 12
    m.header.stamp.nanosec = 500
    m.header.frame_id = 'imu_link'
    m.orientation.w = 1.0
    m.orientation_covariance[0] = 0.1
    m.angular_velocity.z = -2.5
    m.angular_velocity_covariance[:] = 1e-07
    m.linear_acceleration.z = 9.81
    zeros = ''.join('- 0.0\n' for _ in range(9))
    expected = (
        'header:\n'
        '  stamp:\n'
        '    sec: 12\n'
        '    nanosec: 500\n'
        '  frame_id: imu_link\n'
        'orientation:\n'
        '  x: 0.0\n  y: 0.0\n  z: 0.0\n  w: 1.0\n'
        'orientation_covariance:\n'
        '- 0.1\n' + ''.join('- 0.0\n' for _ in range(8)) +
        'angular_velocity:\n'
        '  x: 0.0\n  y: 0.0\n  z: -2.5\n'
        'angular_velocity_covariance:\n' + ''.join('- 1.0e-07\n' for _ in range(9)) +
        'linear_acceleration:\n'
        '  x: 0.0\n  y: 0.0\n  z: 9.81\n'
        'linear_acceleration_covariance:\n' + zeros)
    assert msgconv.message_to_yaml(m) == expected


def test_float32_fields_show_their_float32_value():
    # A received float32 field holds the float32 value as a Python float (the DDS round trip
    # is tested in test_topic.py); PyYAML writes its full repr.
    m = Range(range=float(numpy.float32(0.1)), min_range=0.02, max_range=float('inf'),
              field_of_view=float('nan'))
    text = msgconv.message_to_yaml(m)
    assert 'range: 0.10000000149011612\n' in text
    assert 'min_range: 0.02\n' in text
    assert 'max_range: .inf\n' in text
    assert 'field_of_view: .nan\n' in text
    assert text.startswith('header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: \'\'\n'
                           'radiation_type: 0\n')


def test_strings_sequences_and_empty_message():
    assert msgconv.message_to_yaml(String(data='yes')) == "data: 'yes'\n"
    assert msgconv.message_to_yaml(String(data='')) == "data: ''\n"
    assert msgconv.message_to_yaml(String(data='Grüße, θ̇')) == 'data: Grüße, θ̇\n'
    assert msgconv.message_to_yaml(Empty()) == '{}\n'
    js = JointState(name=['spinner', 'null'], position=[1.5, -0.25])
    assert msgconv.message_to_yaml(js) == (
        'header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: \'\'\n'
        'name:\n- spinner\n- \'null\'\n'
        'position:\n- 1.5\n- -0.25\n'
        'velocity: []\n'
        'effort: []\n')
    # A uint8[] comes as array.array('B'): a list of ints.
    assert msgconv.message_to_yaml(UInt8MultiArray(data=[1, 255])).endswith(
        'data:\n- 1\n- 255\n')


def test_sequence_of_messages_and_flow_style():
    arr = DiagnosticArray(status=[DiagnosticStatus(
        level=b'\x01', name='link', values=[KeyValue(key='rx', value='7')])])
    assert msgconv.message_to_yaml(arr) == (
        'header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: \'\'\n'
        'status:\n'
        '- level: "\\x01"\n'
        '  name: link\n'
        "  message: ''\n"
        "  hardware_id: ''\n"
        '  values:\n'
        '  - key: rx\n'
        "    value: '7'\n")
    # --flow-style: ros2cli's mapping representer leaves mappings in block style, lists
    # (represented by PyYAML itself) follow default_flow_style.
    js = JointState(name=['a'], position=[1.5, -0.25])
    assert msgconv.message_to_yaml(js, flow_style=True) == (
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n"
        'name: [a]\nposition: [1.5, -0.25]\nvelocity: []\neffort: []\n')


def test_no_arr_no_str_and_truncation():
    m = Imu()
    m.header.frame_id = 'x' * 5
    text = msgconv.message_to_yaml(m, no_arr=True, no_str=True)
    assert "orientation_covariance: '<array type: double[9]>'\n" in text
    assert "frame_id: '<string length: <5>>'\n" in text
    js = JointState(position=[1.0, 2.0])
    assert "position: '<sequence type: double, length: 2>'\n" in \
        msgconv.message_to_yaml(js, no_arr=True)
    long = JointState(position=list(range(5)), name=['abcdef'])
    text = msgconv.message_to_yaml(long, truncate_length=3)
    assert 'position:\n- 0.0\n- 1.0\n- 2.0\n- \'...\'\n' in text
    assert 'name:\n- abc...\n' in text


def test_bounded_sequence_abbreviation():
    from rosidl_parser.definition import BasicType, BoundedSequence
    assert msgconv.abbreviate_array([1, 2], BoundedSequence(BasicType('int32'), 5)) == \
        '<sequence type: int32[5], length: 2>'


def test_csv():
    e = EncoderReading(count=1023, revolutions=-2, counts_per_rev=4096, index_seen=True,
                       angle=-12.5, angular_velocity=0.5)
    e.header.frame_id = 'spinner'
    assert msgconv.message_to_csv(e) == '0,0,spinner,1023,-2,4096,True,-12.5,0.5'
    js = JointState(name=['a', 'b'], position=[1.0, 2.5])
    assert msgconv.message_to_csv(js) == '0,0,,a,b,1.0,2.5,,'
    assert msgconv.message_to_csv(js, no_arr=True) == \
        '0,0,,<sequence type: string, length: 2>,<sequence type: double, length: 2>,' \
        '<sequence type: double, length: 0>,<sequence type: double, length: 0>'
    assert msgconv.message_to_csv(js, truncate_length=1) == '0,0,,a,...,1.0,...,,'


def test_set_message_fields_coerces_like_ros2cli():
    e = EncoderReading()
    msgconv.set_message_fields(e, {'count': 5, 'angle': 2, 'index_seen': True,
                                   'header': {'frame_id': 'enc', 'stamp': {'sec': 3}}})
    assert (e.count, e.angle, e.index_seen) == (5, 2.0, True)
    assert isinstance(e.angle, float)
    assert e.header.frame_id == 'enc' and e.header.stamp.sec == 3
    s = String()
    msgconv.set_message_fields(s, {'data': 5})  # str(5)
    assert s.data == '5'
    imu = Imu()
    msgconv.set_message_fields(imu, {'orientation_covariance': [float(i) for i in range(9)]})
    assert isinstance(imu.orientation_covariance, numpy.ndarray)
    assert imu.orientation_covariance[8] == 8.0
    js = JointState()
    msgconv.set_message_fields(js, {'position': [1, 2]})
    assert isinstance(js.position, array.array) and list(js.position) == [1.0, 2.0]
    arr = DiagnosticArray()
    values = {'status': [{'name': 'a', 'values': [{'key': 'k', 'value': 'v'}]}, {'name': 'b'}]}
    msgconv.set_message_fields(arr, values)
    assert [st.name for st in arr.status] == ['a', 'b']
    assert arr.status[0].values[0].value == 'v'
    assert values['status'][0] == {'name': 'a', 'values': [{'key': 'k', 'value': 'v'}]}


def test_set_message_fields_errors():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        msgconv.set_message_fields(String(), {'nope': 1})
    with pytest.raises(ValueError):
        msgconv.set_message_fields(EncoderReading(), {'count': 'many'})
    with pytest.raises(TypeError, match='expected to be a dictionary'):
        msgconv.set_message_fields(EncoderReading(), {'header': [1, 2]})


def test_now_and_auto_placeholders():
    e = EncoderReading()
    setters = msgconv.set_message_fields(e, {'header': 'auto'}, expand_header_auto=True)
    assert len(setters) == 1
    setters[0](Time(sec=7, nanosec=9))
    assert (e.header.stamp.sec, e.header.stamp.nanosec, e.header.frame_id) == (7, 9, '')
    h = Header()
    setters = msgconv.set_message_fields(h, {'stamp': 'now', 'frame_id': 'f'},
                                         expand_time_now=True)
    setters[0](Time(sec=1, nanosec=2))
    assert (h.stamp.sec, h.stamp.nanosec, h.frame_id) == (1, 2, 'f')
    # Without the expansion 'now' is not a Time.
    with pytest.raises(TypeError):
        msgconv.set_message_fields(Header(), {'stamp': 'now'})


def test_get_message_forms():
    assert msgconv.get_message('std_msgs/msg/String') is String
    assert msgconv.get_message('std_msgs/String') is String
    assert msgconv.get_message('iajr_msgs/msg/EncoderReading') is EncoderReading
    with pytest.raises(ValueError):
        msgconv.get_message('std_msgs')
    with pytest.raises(ValueError):
        msgconv.get_message('a/b/c/d')
    with pytest.raises(ModuleNotFoundError):
        msgconv.get_message('no_such_pkg/msg/X')
    with pytest.raises(AttributeError):
        msgconv.get_message('std_msgs/msg/NoSuchType')


def test_yaml_round_trip_of_special_floats():
    import yaml
    m = Float64(data=float('-inf'))
    assert msgconv.message_to_yaml(m) == 'data: -.inf\n'
    assert math.isinf(yaml.safe_load(msgconv.message_to_yaml(m))['data'])


def test_get_service_forms():
    from std_srvs.srv import SetBool
    assert msgconv.get_service('std_srvs/srv/SetBool') is SetBool
    assert msgconv.get_service('std_srvs/SetBool') is SetBool
    with pytest.raises(TypeError):
        msgconv.get_service('std_msgs/msg/String')  # a message, not a service
    with pytest.raises((AttributeError, ModuleNotFoundError, ValueError)):
        msgconv.get_service('std_srvs/srv/NoSuchService')
    request = SetBool.Request()
    msgconv.set_message_fields(request, {'data': 1})  # coerced as ros2cli: bool(1)
    assert request.data is True
