"""In-process pieces of ``ros2 param`` (no DDS): value printing, typing of a VALUE, nesting
of dotted names for ``dump``. Expected texts from ros2cli's rules, written out by hand."""

import pytest

pytestmark = pytest.mark.ros

from iajr_ros2cli import param  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402


@pytest.mark.parametrize('text, ptype, field, value', [
    ('3', ParameterType.PARAMETER_INTEGER, 'integer_value', 3),
    ('3.0', ParameterType.PARAMETER_DOUBLE, 'double_value', 3.0),
    ('true', ParameterType.PARAMETER_BOOL, 'bool_value', True),
    ('control', ParameterType.PARAMETER_STRING, 'string_value', 'control'),
    ('', ParameterType.PARAMETER_STRING, 'string_value', ''),
    ('[1.0, 2.5]', ParameterType.PARAMETER_DOUBLE_ARRAY, 'double_array_value', [1.0, 2.5]),
    ('[1, 2.5]', ParameterType.PARAMETER_STRING, 'string_value', '[1, 2.5]'),  # mixed
    ('[a, b]', ParameterType.PARAMETER_STRING_ARRAY, 'string_array_value', ['a', 'b']),
    # PyYAML cannot scan this (rclpy would raise): taken as the string itself.
    ('a: b: c', ParameterType.PARAMETER_STRING, 'string_value', 'a: b: c'),
])
def test_value_typing_as_rclpy(text, ptype, field, value):
    v = param.get_parameter_value(text)
    assert v.type == ptype
    got = getattr(v, field)
    assert (list(got) if field.endswith('array_value') else got) == value


def test_printed_labels():
    T = ParameterType
    cases = [
        (ParameterValue(type=T.PARAMETER_BOOL, bool_value=True), 'Boolean value is: True'),
        (ParameterValue(type=T.PARAMETER_INTEGER, integer_value=-4), 'Integer value is: -4'),
        (ParameterValue(type=T.PARAMETER_DOUBLE, double_value=3.0), 'Double value is: 3.0'),
        (ParameterValue(type=T.PARAMETER_STRING, string_value='idle'),
         'String value is: idle'),
        (ParameterValue(type=T.PARAMETER_INTEGER_ARRAY, integer_array_value=[1, 2]),
         'Integer values are: [1, 2]'),
        (ParameterValue(type=T.PARAMETER_DOUBLE_ARRAY, double_array_value=[0.5]),
         'Double values are: [0.5]'),
        (ParameterValue(type=T.PARAMETER_NOT_SET), 'Parameter not set.'),
    ]
    for pvalue, text in cases:
        label, value = param.format_parameter_value(pvalue)
        assert (f'{label} {value}' if value is not None else label) == text
    with pytest.raises(ValueError, match="Unknown parameter type '42'"):
        param.format_parameter_value(ParameterValue(type=42))


def test_dump_nesting_and_node_sort_order():
    d = {}
    for name, value in (('a.b.c', 1), ('a.b.d', 2.0), ('a.e', 'x'), ('f', None)):
        param.insert_dict(d, name, value)
    assert d == {'a': {'b': {'c': 1, 'd': 2.0}, 'e': 'x'}, 'f': None}
    names = ['/cli_param_node', '/zz/alpha', '/b/alpha', '/beta']
    assert sorted(names, key=param._sort_key) == [
        '/b/alpha', '/zz/alpha', '/beta', '/cli_param_node']
    assert param.get_absolute_node_name('control_node') == '/control_node'
    assert param.get_absolute_node_name('/ns/n') == '/ns/n'
