"""Message flattening in `ros2 topic echo --csv` order and the streaming CSV writer."""
import math
import sys

import pytest

import bringup_helpers
from iajr_bringup.csv_record import TopicCsv, file_stem_for_topic, flatten, read_csv


class FakeMsg:
    """A minimal generated-message look-alike (ordered fields, nested, arrays)."""

    def __init__(self, **fields):
        self._fields = fields
        for k, v in fields.items():
            setattr(self, k, v)

    def get_fields_and_field_types(self):
        return {k: 'x' for k in self._fields}


def test_flatten_orders_and_names_fields():
    inner = FakeMsg(sec=3, nanosec=5)
    msg = FakeMsg(stamp=inner, name='a,b', values=[1.5, 2.0], items=[FakeMsg(k='x', v=1)],
                  empty=[], flag=True, level=b'\x01')
    names, values = flatten(msg)
    assert names == ['stamp.sec', 'stamp.nanosec', 'name', 'values[0]', 'values[1]',
                     'items[0].k', 'items[0].v', 'empty[]', 'flag', 'level']
    assert values == ['3', '5', 'a,b', '1.5', '2.0', 'x', '1', '', 'True', "b'\\x01'"]


def test_topic_file_names_are_one_to_one():
    assert file_stem_for_topic('/iajr/encoder') == 'iajr.encoder'
    assert file_stem_for_topic('/diagnostics') == 'diagnostics'
    assert file_stem_for_topic('/a_b') != file_stem_for_topic('/a/b')


def test_writer_streams_splits_layouts_and_flushes(tmp_path):
    now = [0.0]
    w = TopicCsv(str(tmp_path), '/diagnostics', flush_period=1.0, clock=lambda: now[0])
    w.write(1.0, FakeMsg(status=[FakeMsg(name='a', level=0)]))
    w.write(1.5, FakeMsg(status=[FakeMsg(name='a', level=0), FakeMsg(name='b', level=1)]))
    w.write(2.0, FakeMsg(status=[FakeMsg(name='c', level=2)]))
    first = tmp_path / 'diagnostics.csv'
    # nothing flushed yet (bounded by the period, not per row)...
    now[0] = 1.2
    w.write(2.5, FakeMsg(status=[FakeMsg(name='d', level=0)]))
    # ...the period has passed: everything so far is on disk, readable while recording
    header, rows = read_csv(first)
    assert header == ['time', 'status[0].name', 'status[0].level']
    assert rows == [['1.0', 'a', '0'], ['2.0', 'c', '2'], ['2.5', 'd', '0']]
    w.close()
    header2, rows2 = read_csv(tmp_path / 'diagnostics~2.csv')
    assert header2 == ['time', 'status[0].name', 'status[0].level', 'status[1].name',
                       'status[1].level']
    assert rows2 == [['1.5', 'a', '0', 'b', '1']]
    assert w.rows == 4 and not w.write(3.0, FakeMsg(status=[]))    # closed


def test_layout_limit_drops_and_counts(tmp_path):
    w = TopicCsv(str(tmp_path), '/x', max_layouts=2)
    for n in range(1, 5):
        w.write(float(n), FakeMsg(v=[0.0] * n))
    w.close()
    assert w.dropped == 2 and len(w.files) == 2


def test_float_values_round_trip_exactly(tmp_path):
    w = TopicCsv(str(tmp_path), '/f')
    vals = [0.1, 1 / 3, -1e-300, math.pi * 1e10, math.inf, -math.inf]
    for i, v in enumerate(vals):
        w.write(0.01 * i, FakeMsg(x=v))
    w.close()
    _, rows = read_csv(tmp_path / 'f.csv')
    assert [float(r[1]) for r in rows] == vals
    assert [float(r[0]) for r in rows] == [0.01 * i for i in range(len(vals))]


# ---------------------------------------------------------------- real messages (built workspace)
def _echo_csv():
    """tools/ros2cli's `ros2 topic echo --csv` formatter (test only: the recorder does not
    import it, tools/ros2cli is installed only where no real ros2 exists)."""
    pytest.importorskip('rosidl_parser', reason='needs the ROS 2 environment (source env.sh)')
    sys.path.insert(0, str(bringup_helpers.REPO / 'tools' / 'ros2cli'))
    from iajr_ros2cli.msgconv import message_to_csv
    return message_to_csv


def _messages():
    pytest.importorskip('diagnostic_msgs', reason='needs the built workspace (source env.sh)')
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from iajr_msgs.msg import ControllerState, EncoderReading, GroundTruth, PwmCommand
    from sensor_msgs.msg import Joy, Range
    enc = EncoderReading(count=17, revolutions=-2, counts_per_rev=4096, index_seen=True,
                         angle=-12.3456789, angular_velocity=0.1)
    enc.header.stamp.sec, enc.header.stamp.nanosec, enc.header.frame_id = 12, 340000000, 'x'
    gt = GroundTruth(robot='basketball', mode='flight', coordinate_names=['y_m', 'theta'],
                     position=[0.11, 1.0], velocity=[0.0, 5.0], body_height=0.1234)
    diag = DiagnosticArray(status=[DiagnosticStatus(level=b'\x01', name='iajr: link',
                                                    message='ok, fine',
                                                    values=[KeyValue(key='a', value='1')]),
                                   DiagnosticStatus(name='empty')])
    return [enc, Range(range=math.inf, min_range=0.04, max_range=0.3), PwmCommand(duty=-12.5),
            ControllerState(a2=1.2, a3=35.0), gt, Joy(axes=[0.5, -1.0], buttons=[1, 0]),
            Joy(), diag]


@pytest.mark.ros
def test_rows_are_what_ros2_topic_echo_csv_prints():
    message_to_csv = _echo_csv()
    for msg in _messages():
        names, values = flatten(msg)
        assert len(names) == len(values) == len(set(names))
        line = message_to_csv(msg)
        # the echo line split at commas is our values (strings with commas aside)
        if not any(',' in v for v in values):
            assert line.split(',') == values, type(msg).__name__
        else:
            assert line == ','.join(values)


@pytest.mark.ros
def test_real_messages_round_trip_through_the_file(tmp_path):
    msgs = _messages()
    w = TopicCsv(str(tmp_path), '/t')
    for i, m in enumerate(msgs[:1] * 3):
        m.count = i
        w.write(float(i), m)
    w.close()
    header, rows = read_csv(tmp_path / 't.csv')
    assert header[0] == 'time' and header[1:4] == ['header.stamp.sec', 'header.stamp.nanosec',
                                                   'header.frame_id']
    assert [r[header.index('count')] for r in rows] == ['0', '1', '2']
    assert float(rows[0][header.index('angle')]) == -12.3456789
