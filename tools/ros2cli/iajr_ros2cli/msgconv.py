"""Message <-> ordered dict <-> YAML / CSV, and message type lookup.

This plays the role of ``rosidl_runtime_py`` (not installable from the wheels) for our
``ros2`` command. The output must be byte-for-byte what ros2cli prints, so the rules are:

* fields in ``get_fields_and_field_types()`` order (the .msg order), paired with
  ``SLOT_TYPES`` (``rosidl_parser.definition`` types) for the ``--no-arr`` abbreviations;
* ``bytes`` become a string of ``chr()`` characters, every array kind (list, tuple,
  ``array.array``, ``numpy.ndarray``) becomes a list, numpy scalars become Python scalars
  (``.item()``, so a float32 shows its float32 value, 0.10000000149011612), nested messages
  recurse;
* YAML via PyYAML's default ``Dumper`` with an order-keeping mapping representer and
  ``allow_unicode=True, width=sys.maxsize, default_flow_style=False``.

Going the other way, :func:`set_message_fields` fills a message from a YAML mapping with the
same coercions ros2cli applies (``float(1)``, ``str(5)``, nested mappings, lists of nested
mappings) and the ``now`` / ``auto`` placeholders for ``builtin_interfaces/Time`` fields and
``std_msgs/Header`` fields.

No rclpy import here: this module works on any generated Python message class.
"""

import array
from collections import OrderedDict
import copy
import functools
import importlib
import os
import sys
from typing import Any, Callable, List, Optional

import numpy
import yaml

try:  # rosidl_parser ships with every ROS 2 install (generated messages import it).
    import rosidl_parser.definition as _idl
except ImportError:  # pragma: no cover - only without ROS
    _idl = None

_ARRAY_TYPES = (list, tuple, array.array, numpy.ndarray)


# --------------------------------------------------------------------------- type lookup
def is_message(obj: Any) -> bool:
    """True for a generated message instance or class (has fields and slot types)."""
    return hasattr(obj, 'get_fields_and_field_types') and hasattr(obj, 'SLOT_TYPES')


def _extend_sys_path_for(package: str) -> bool:
    """Add the Python directories of ``package``'s ament prefix to sys.path.

    Returns True if something was added. Lets ``pkg/msg/T`` resolve for a package that is in
    the ament index but whose install space is not on PYTHONPATH (e.g. no setup.bash sourced).
    """
    added = False
    version = 'python%d.%d' % sys.version_info[:2]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if not prefix or not os.path.exists(
                os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                             package)):
            continue
        for sub in (('lib', version, 'site-packages'),
                    ('local', 'lib', version, 'dist-packages'),
                    ('lib', version, 'dist-packages')):
            path = os.path.join(prefix, *sub)
            if os.path.isdir(path) and path not in sys.path:
                sys.path.append(path)
                added = True
    return added


def get_interface_class(identifier: str, kind: str = 'msg'):
    """Return the class for ``pkg/msg/T`` or ``pkg/T`` (``kind`` is the default middle part).

    Raises ValueError for a malformed name, ModuleNotFoundError / AttributeError if the
    package or the type does not exist (the exceptions ros2cli turns into
    'The passed message type is invalid').
    """
    parts = identifier.split('/')
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(
            f"Invalid name '{identifier}'. Expected three parts separated by '/'")
    package, middle, name = parts
    module_name = f'{package}.{middle}'
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError:
        if not _extend_sys_path_for(package):
            raise
        importlib.invalidate_caches()
        module = importlib.import_module(module_name)
    return getattr(module, name)


def get_message(identifier: str):
    """Return the message class for ``pkg/msg/T`` or ``pkg/T``."""
    cls = get_interface_class(identifier, 'msg')
    if not is_message(cls):
        raise ValueError(f"Expected the full name of a message, got '{identifier}'")
    return cls


def get_service(identifier: str):
    """Return the service class for ``pkg/srv/T`` or ``pkg/T``.

    Raises ValueError / ModuleNotFoundError / AttributeError as :func:`get_interface_class`
    for a name that is not a type, and TypeError for a type that is not a service (no
    ``Request`` / ``Response``).
    """
    cls = get_interface_class(identifier, 'srv')
    if not (hasattr(cls, 'Request') and hasattr(cls, 'Response')):
        raise TypeError(f"'{identifier}' is not a service")
    return cls


def _class_of_namespaced_type(value_type):
    module = importlib.import_module('.'.join(value_type.namespaces))
    return getattr(module, value_type.name)


# --------------------------------------------------------------------------- msg -> dict
def _type_name(value_type) -> str:
    if _idl is None:
        return 'unknown'
    if isinstance(value_type, _idl.BasicType):
        return value_type.typename
    if isinstance(value_type, _idl.AbstractString):
        return 'string'
    if isinstance(value_type, _idl.AbstractWString):
        return 'wstring'
    if isinstance(value_type, _idl.NamedType):
        return value_type.name
    if isinstance(value_type, _idl.NamespacedType):
        return '/'.join(value_type.namespaced_name())
    return 'unknown'


def abbreviate_array(value, field_type) -> str:
    """The ``--no-arr`` text for an array field: '<array type: double[9]>' and friends."""
    if _idl is None:
        return 'unknown'
    name = _type_name(field_type.value_type)
    if isinstance(field_type, _idl.Array):
        return f'<array type: {name}[{field_type.size}]>'
    if isinstance(field_type, _idl.BoundedSequence):
        return f'<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>'
    if isinstance(field_type, _idl.UnboundedSequence):
        return f'<sequence type: {name}, length: {len(value)}>'
    return 'unknown'


def _convert(value, field_type=None, truncate_length=None, no_arr=False, no_str=False):
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return ''.join(chr(c) for c in value[:truncate_length]) + '...'
        return ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, _ARRAY_TYPES):
        if no_arr and field_type is not None:
            return abbreviate_array(value, field_type)
        kind = tuple if isinstance(value, tuple) else list
        items = value
        cut = truncate_length is not None and len(value) > truncate_length
        if cut:
            items = value[:truncate_length]
        out = [_convert(v, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
               for v in items]
        if cut:
            out.append('...')
        return kind(out)
    if isinstance(value, dict):
        new = OrderedDict() if isinstance(value, OrderedDict) else {}
        for k, v in value.items():
            new[_convert(k)] = _convert(
                v, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
        return new
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, float, int)) or value is None:
        return value
    # Neither a collection nor a primitive: a nested message.
    return message_to_ordereddict(
        value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)


def message_to_ordereddict(msg, *, truncate_length: Optional[int] = None,
                           no_arr: bool = False, no_str: bool = False) -> OrderedDict:
    """Message -> OrderedDict of its fields in .msg order (values converted, see module doc)."""
    out = OrderedDict()
    for name, field_type in zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES):
        out[name] = _convert(getattr(msg, name, None), field_type,
                             truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return out


class _OrderedDumper(yaml.Dumper):
    """PyYAML's default Dumper, plus OrderedDict written as a plain mapping in order."""


def _represent_ordereddict(dumper, data):
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', items)


_OrderedDumper.add_representer(OrderedDict, _represent_ordereddict)


def dump_yaml(data, flow_style: bool = False) -> str:
    """yaml.dump exactly as ros2cli calls it (order-keeping mappings)."""
    return yaml.dump(data, Dumper=_OrderedDumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


def message_to_yaml(msg, *, truncate_length: Optional[int] = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """Message -> YAML text as printed by ``ros2 topic echo`` (ends with a newline)."""
    return dump_yaml(message_to_ordereddict(
        msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str), flow_style)


def message_to_csv(msg, *, truncate_length: Optional[int] = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """Message -> one line of comma-separated values (``ros2 topic echo --csv``)."""

    def to_string(val, field_type=None) -> str:
        if isinstance(val, _ARRAY_TYPES):
            if no_arr and field_type is not None:
                return abbreviate_array(val, field_type)
            parts = []
            for i, v in enumerate(val):
                if truncate_length is not None and i >= truncate_length:
                    parts.append('...')
                    break
                parts.append(to_string(v))
            return ','.join(parts)
        if isinstance(val, (bool, bytes, float, int, str, numpy.number)):
            if no_str and isinstance(val, str):
                val = f'<string length: <{len(val)}>>'
            elif isinstance(val, (bytes, str)) and truncate_length is not None \
                    and len(val) > truncate_length:
                val = val[:truncate_length] + (b'...' if isinstance(val, bytes) else '...')
            return str(val)
        return message_to_csv(val, truncate_length=truncate_length, no_arr=no_arr,
                              no_str=no_str)

    return ','.join(
        to_string(getattr(msg, name), field_type)
        for name, field_type in zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES))


# --------------------------------------------------------------------------- dict -> msg
def _qualified(cls) -> str:
    return f'{cls.__module__}.{cls.__name__}'


_HEADER = 'std_msgs.msg._header.Header'
_TIME = 'builtin_interfaces.msg._time.Time'


def set_message_fields(msg, values, expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> List[Callable[[Any], None]]:
    """Fill ``msg`` from the mapping ``values`` (as parsed from YAML), in place.

    Coercion: the field's current Python type is called on the value (``float(1)``,
    ``str(5)``); array fields are rebuilt with their typecode / dtype; a value the type
    cannot take (a mapping for a nested message) fills a fresh nested message recursively;
    sequences of messages are filled element by element.

    With ``expand_time_now`` a ``builtin_interfaces/Time`` field given ``now``, and with
    ``expand_header_auto`` a ``std_msgs/Header`` field given ``auto``, are left for later:
    the returned setters, called with a Time, write the stamp (do it before each publish).

    Raises AttributeError for an unknown field, TypeError / ValueError for a value that does
    not fit (the message says which).
    """
    setters: List[Callable[[Any], None]] = []
    _fill(msg, copy.deepcopy(values), setters, expand_header_auto, expand_time_now)
    return setters


def _fill(msg, values, setters, header_auto, time_now):
    if not isinstance(values, dict):
        raise TypeError("Value '%s' is expected to be a dictionary but is a %s"
                        % (values, type(values).__name__))
    slot_types = dict(zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES))
    for name, given in values.items():
        current = getattr(msg, name)  # AttributeError names the message and the field
        ftype = type(current)
        qual = _qualified(ftype)
        if ftype is array.array:
            value = array.array(current.typecode, given)
        elif ftype is numpy.ndarray:
            value = numpy.array(given, dtype=current.dtype)
        elif type(given) is ftype:
            value = given
        elif qual == _HEADER and given == 'auto' and header_auto:
            setters.append(functools.partial(setattr, current, 'stamp'))
            continue
        elif qual == _TIME and given == 'now' and time_now:
            setters.append(functools.partial(setattr, msg, name))
            continue
        else:
            try:
                value = ftype(given)
            except TypeError:
                value = ftype()
                _fill(value, given, setters, header_auto, time_now)
        rosidl_type = slot_types.get(name)
        if _idl is not None and isinstance(rosidl_type, _idl.AbstractNestedType) \
                and isinstance(rosidl_type.value_type, _idl.NamespacedType):
            element_cls = _class_of_namespaced_type(rosidl_type.value_type)
            for i in range(len(value)):
                sub = element_cls()
                _fill(sub, value[i], setters, header_auto, time_now)
                value[i] = sub
        setattr(msg, name, value)
