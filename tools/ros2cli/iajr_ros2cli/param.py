"""``ros2 param``: list, get, set, dump (ros2cli 0.32.x, Jazzy).

The verbs talk to a node's parameter services (``<node>/list_parameters``,
``get_parameters``, ``set_parameters``, ``describe_parameters``), as ros2cli does:

* ``list [NODE] [--param-prefixes P ...] [--param-type] [--filter REGEX]``: per node (sorted
  by base name, as ros2cli sorts its NodeName tuples) a ``/ns/node:`` header when no NODE was
  given, then ``  name`` lines (sorted; ``  name (type: double)`` with ``--param-type``).
* ``get NODE NAME [--hide-type]``: ``Boolean value is: True``, ``Integer value is: 3``,
  ``Double value is: 3.0``, ``String value is: idle``, ``Byte values are: [...]``,
  ``Boolean values are: [...]``, ``Integer values are: [...]``, ``Double values are: [...]``,
  ``String values are: [...]``; ``Parameter not set.`` for a NOT_SET value (exit 0); an
  undeclared name gets no value back: ``Parameter not set`` on stderr, exit 1.
* ``set NODE NAME VALUE``: VALUE typed by YAML as ``rclpy.parameter.get_parameter_value``
  does (``3`` integer, ``3.0`` double, ``true`` bool, ``[1.0, 2.0]`` double array, else a
  string); ``Set parameter successful`` (stdout) or ``Setting parameter failed: <reason>``
  (stderr) -- both exit 0, as in ros2cli -- where the reason is the node's own (its
  on-set-parameters callback).
* ``dump NODE``: ``yaml.dump({'/ns/node': {'ros__parameters': {...}}},
  default_flow_style=False)`` + newline, dotted names nested.

``Node not found`` (exit 1) when the node is not in the graph within ``--timeout`` seconds
(default 1; we look at least for the discovery grace, common.DISCOVERY_GRACE, as we have no
daemon); ``Wait for service timed out`` when its parameter services do not answer within 5 s.
"""

import re
import sys
import time

from . import common
from .common import CliNode
from .node import get_node_names

SERVICE_WAIT = 5.0  # [s] ros2cli's wait for a node's parameter services
# [s] how long the node list must stay unchanged before ``param list`` (no node) asks them:
# a little more than the participant announcement period of tools/fastdds_profile.xml (0.5 s).
SETTLE_TIME = 0.6
PARAMETER_SEPARATOR_STRING = '.'


# --------------------------------------------------------------------------- node names
def get_absolute_node_name(node_name):
    if not node_name:
        return None
    return node_name if node_name.startswith('/') else '/' + node_name


def _sort_key(full_name):
    """ros2cli sorts NodeName(name, namespace, full_name) tuples: base name first."""
    namespace, _, name = full_name.rpartition('/')
    return (name, namespace or '/', full_name)


def _other_node_names(cli, include_hidden_nodes):
    me = cli.node.get_fully_qualified_name()
    return [n for n in get_node_names(cli.node, include_hidden_nodes=include_hidden_nodes)
            if n != me]


def wait_for_nodes_settled(cli, include_hidden_nodes, quiet=SETTLE_TIME):
    """Once a node is known, keep looking until no new node appeared for ``quiet`` s (within
    the discovery grace): ``param list`` without a node asks every node, and a node's
    announcement lost at our start comes with its next periodic one."""
    cli.wait_for(cli.others_known, cli.grace_left())
    seen = set(_other_node_names(cli, include_hidden_nodes))
    last_change = time.monotonic()
    while cli.ok() and cli.grace_left() > 0 and time.monotonic() - last_change < quiet:
        cli.spin_once(0.05)
        now = set(_other_node_names(cli, include_hidden_nodes))
        if now - seen:
            last_change = time.monotonic()
        seen |= now
    return sorted(seen, key=_sort_key)


def wait_for_node(cli, full_name, include_hidden_nodes, timeout):
    """True once ``full_name`` is in the graph (looking ``timeout`` s, at least the grace)."""
    return cli.wait_for(
        lambda: full_name in _other_node_names(cli, include_hidden_nodes),
        max(float(timeout), cli.grace_left()))


# --------------------------------------------------------------------------- service calls
def _client(cli, node_name, srv_type, suffix):
    return cli.node.create_client(srv_type, f'{node_name}/{suffix}')


def _call(cli, node_name, srv_type, suffix, request):
    """Call ``<node_name>/<suffix>``; RuntimeError as ros2cli's api on failure."""
    client = _client(cli, node_name, srv_type, suffix)
    if not cli.wait_for(client.service_is_ready, SERVICE_WAIT):
        raise RuntimeError('Wait for service timed out')
    future = cli.call(client, request)
    if future.result() is None:
        raise RuntimeError('Exception while calling service of node '
                           f'{node_name}: {future.exception()}')
    return future.result()


def call_get_parameters(cli, node_name, names):
    from rcl_interfaces.srv import GetParameters
    return _call(cli, node_name, GetParameters, 'get_parameters',
                 GetParameters.Request(names=list(names)))


def call_set_parameters(cli, node_name, parameters):
    from rcl_interfaces.srv import SetParameters
    return _call(cli, node_name, SetParameters, 'set_parameters',
                 SetParameters.Request(parameters=list(parameters)))


def call_describe_parameters(cli, node_name, names):
    from rcl_interfaces.srv import DescribeParameters
    return _call(cli, node_name, DescribeParameters, 'describe_parameters',
                 DescribeParameters.Request(names=list(names)))


def get_parameter_type_string(parameter_type):
    from rcl_interfaces.msg import ParameterType as T
    return {
        T.PARAMETER_BOOL: 'boolean', T.PARAMETER_INTEGER: 'integer',
        T.PARAMETER_DOUBLE: 'double', T.PARAMETER_STRING: 'string',
        T.PARAMETER_BYTE_ARRAY: 'byte array', T.PARAMETER_BOOL_ARRAY: 'boolean array',
        T.PARAMETER_INTEGER_ARRAY: 'integer array', T.PARAMETER_DOUBLE_ARRAY: 'double array',
        T.PARAMETER_STRING_ARRAY: 'string array', T.PARAMETER_NOT_SET: 'not set',
    }[parameter_type]


def get_parameter_value(string_value):
    """rclpy's guess of the parameter type from YAML; text YAML cannot parse is a string
    (rclpy catches only ParserError and lets e.g. a ScannerError through as a traceback)."""
    import yaml
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rclpy.parameter import get_parameter_value as rclpy_get_parameter_value
    try:
        return rclpy_get_parameter_value(string_value)
    except yaml.YAMLError:
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=string_value)


# --------------------------------------------------------------------------- list
def _list(args):
    from rcl_interfaces.srv import ListParameters
    try:
        regex = re.compile(args.filter[0]) if args.filter is not None else None
    except re.error as e:  # ros2cli shows a traceback here
        return f"Invalid --filter regular expression '{args.filter[0]}': {e}"
    node_name = get_absolute_node_name(args.node_name)
    with CliNode(args) as cli:
        if node_name:
            if not wait_for_node(cli, node_name, args.include_hidden_nodes, 0):
                return 'Node not found'
            node_names = [node_name]
        else:
            node_names = wait_for_nodes_settled(cli, args.include_hidden_nodes)
        clients = {n: _client(cli, n, ListParameters, 'list_parameters') for n in node_names}
        cli.wait_for(lambda: all(c.service_is_ready() for c in clients.values()),
                     SERVICE_WAIT)
        futures = {}
        for n, client in clients.items():
            if client.service_is_ready():
                futures[n] = client.call_async(
                    ListParameters.Request(prefixes=list(args.param_prefixes)))
        while not all(f.done() for f in futures.values()):
            cli.spin_once()
        for n in node_names:
            future = futures.get(n)
            if future is None:
                print('Wait for service timed out waiting for '
                      f'parameter services for node {n}', file=sys.stderr)
                continue
            if future.result() is None:
                print(f"Exception while calling service of node '{n}': {future.exception()}",
                      file=sys.stderr)
                continue
            names = sorted(future.result().result.names)
            if regex is not None:
                names = [name for name in names if regex.match(name)]
            if not args.node_name and names:
                print(f'{n}:')
            types = {}
            if args.param_type:
                response = call_describe_parameters(cli, n, names)
                for descriptor in response.descriptors:
                    types[descriptor.name] = get_parameter_type_string(descriptor.type)
            for name in names:
                if args.param_type:
                    print(f'  {name} (type: {types[name]})')
                else:
                    print(f'  {name}')


# --------------------------------------------------------------------------- get
def format_parameter_value(pvalue):
    """(label, value) as ``ros2 param get`` prints them; value None prints the label alone.

    Raises ValueError for an unknown type."""
    from rcl_interfaces.msg import ParameterType as T
    t = pvalue.type
    if t == T.PARAMETER_BOOL:
        return 'Boolean value is:', pvalue.bool_value
    if t == T.PARAMETER_INTEGER:
        return 'Integer value is:', pvalue.integer_value
    if t == T.PARAMETER_DOUBLE:
        return 'Double value is:', pvalue.double_value
    if t == T.PARAMETER_STRING:
        return 'String value is:', pvalue.string_value
    if t == T.PARAMETER_BYTE_ARRAY:
        return 'Byte values are:', pvalue.byte_array_value
    if t == T.PARAMETER_BOOL_ARRAY:
        return 'Boolean values are:', pvalue.bool_array_value
    if t == T.PARAMETER_INTEGER_ARRAY:
        return 'Integer values are:', pvalue.integer_array_value.tolist()
    if t == T.PARAMETER_DOUBLE_ARRAY:
        return 'Double values are:', pvalue.double_array_value.tolist()
    if t == T.PARAMETER_STRING_ARRAY:
        return 'String values are:', pvalue.string_array_value
    if t == T.PARAMETER_NOT_SET:
        return 'Parameter not set.', None
    raise ValueError(f"Unknown parameter type '{t}'")


def _get(args):
    node_name = get_absolute_node_name(args.node_name)
    with CliNode(args) as cli:
        if not wait_for_node(cli, node_name, args.include_hidden_nodes, args.timeout):
            return 'Node not found'
        response = call_get_parameters(cli, node_name, [args.parameter_name])
    if not response.values:
        return 'Parameter not set'
    try:
        label, value = format_parameter_value(response.values[0])
    except ValueError as e:
        return str(e)
    if args.hide_type:
        print(value)
    elif value is not None:
        print(label, value)
    else:
        print(label)


# --------------------------------------------------------------------------- set
def _set(args):
    from rcl_interfaces.msg import Parameter
    node_name = get_absolute_node_name(args.node_name)
    with CliNode(args) as cli:
        if not wait_for_node(cli, node_name, args.include_hidden_nodes, args.timeout):
            return 'Node not found'
        parameter = Parameter(name=args.parameter_name,
                              value=get_parameter_value(args.value))
        response = call_set_parameters(cli, node_name, [parameter])
    if len(response.results) != 1:
        return (f'Expected 1 result from {node_name}/set_parameters, '
                f'got {len(response.results)}')
    result = response.results[0]
    if result.successful:
        msg = 'Set parameter successful'
        if result.reason:
            msg += ': ' + result.reason
        print(msg)
    else:
        msg = 'Setting parameter failed'
        if result.reason:
            msg += ': ' + result.reason
        print(msg, file=sys.stderr)


# --------------------------------------------------------------------------- dump
def insert_dict(dictionary, key, value):
    """``a.b.c: v`` -> ``{'a': {'b': {'c': v}}}`` (ros2cli's DumpVerb.insert_dict)."""
    split = key.split(PARAMETER_SEPARATOR_STRING, 1)
    if len(split) > 1:
        if split[0] not in dictionary:
            dictionary[split[0]] = {}
        insert_dict(dictionary[split[0]], split[1], value)
    else:
        dictionary[key] = value


def _dump(args):
    import yaml
    from rcl_interfaces.srv import ListParameters
    from rclpy.parameter import parameter_value_to_python
    node_name = get_absolute_node_name(args.node_name)
    with CliNode(args) as cli:
        if not wait_for_node(cli, node_name, args.include_hidden_nodes, args.timeout):
            return 'Node not found'
        client = _client(cli, node_name, ListParameters, 'list_parameters')
        if not cli.wait_for(client.service_is_ready, SERVICE_WAIT):
            raise RuntimeError('Wait for service timed out waiting for '
                               f'parameter services for node {node_name}')
        future = cli.call(client, ListParameters.Request())
        if future.result() is None:
            raise RuntimeError(
                f"Exception while calling service of node '{node_name}': "
                f'{future.exception()}')
        names = sorted(future.result().result.names)
        response = call_get_parameters(cli, node_name, names)
    if not response.values:
        raise RuntimeError(f"Exception while calling service of node '{node_name}'")
    output = {node_name: {'ros__parameters': {}}}
    for name, pvalue in zip(names, response.values):
        try:
            value = parameter_value_to_python(pvalue)
        except RuntimeError as e:
            print(f'Runtime error {e} raised')
            value = None
        insert_dict(output[node_name]['ros__parameters'], name, value)
    print(yaml.dump(output, default_flow_style=False))


# --------------------------------------------------------------------------- parsers
def _node_arguments(p, node_help='Name of the ROS node', optional=False, timeout=True):
    common.add_strategy_arguments(p)
    p.add_argument('node_name', nargs='?' if optional else None, help=node_help)
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    if timeout:
        p.add_argument('--timeout', metavar='N', type=int, default=1,
                       help='Wait for N seconds until node becomes available (default '
                            '%(default)s sec)')


def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'param', 'Various param related sub-commands')

    p = verbs.add_parser('list', help='Output a list of available parameters',
                         description='Output a list of available parameters')
    _node_arguments(p, optional=True, timeout=False)
    p.add_argument('--filter', nargs=1,
                   help='Only parameters matching the regex expression will be showed. '
                        'Supports `re` regex syntax.')
    p.add_argument('--param-prefixes', nargs='+', default=[],
                   help='Only list parameters with the provided prefixes')
    p.add_argument('--param-type', action='store_true',
                   help='Print parameter types with parameter names')
    p.set_defaults(func=_list)

    p = verbs.add_parser('get', help='Get parameter', description='Get parameter')
    _node_arguments(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    p.set_defaults(func=_get)

    p = verbs.add_parser('set', help='Set parameter', description='Set parameter')
    _node_arguments(p)
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('value', help='Value of the parameter')
    p.set_defaults(func=_set)

    p = verbs.add_parser(
        'dump', help='Show all of the parameters of a node in a YAML file format',
        description='Show all of the parameters of a node in a YAML file format')
    _node_arguments(p)
    p.set_defaults(func=_dump)
    return parser
