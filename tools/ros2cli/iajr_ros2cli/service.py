"""``ros2 service``: list, type, call (ros2cli 0.32.x, Jazzy).

* ``list [-t] [-c] [--include-hidden-services]``: one name per line (``-t``: `` [pkg/srv/T]``,
  several types joined by ``, ``), ``-c``: only the count. Hidden services (a token starting
  with ``_``) only with ``--include-hidden-services`` (also accepted before the verb, with
  ``-a`` / ``--all``, as ros2cli's ``service`` command takes it).
* ``type SERVICE``: the type(s), one a line; exit 1 with no output for an unknown service.
* ``call SERVICE TYPE [VALUES | --stdin] [-r RATE]``: fills the request from the YAML
  mapping (``msgconv.set_message_fields``, ros2cli's coercions), prints
  ``waiting for service to become available...`` when the server is not matched yet and waits
  for it (no timeout, as ros2cli), then ``requester: making request: <repr>`` and
  ``response:\\n<repr>`` (each followed by a blank line); with ``-r`` again at that rate until
  Ctrl-C. Errors as ros2cli: ``The passed service type is invalid``, ``The passed type is not a
  service``, ``Failed to populate field: ...``, ``rate must be greater than zero`` (stderr,
  exit 1).
"""

import argparse
import sys
import time

import yaml

from . import common
from .common import CliNode
from .msgconv import get_service, set_message_fields

_REQUESTER_NAME = common.CLI_NODE_NAME_PREFIX + '_requester_%s_%s'


# --------------------------------------------------------------------------- graph helpers
def get_service_names_and_types(node, include_hidden_services=False):
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    names_and_types = node.get_service_names_and_types()
    if not include_hidden_services:
        names_and_types = [(n, t) for (n, t) in names_and_types
                           if not topic_or_service_is_hidden(n)]
    return names_and_types


# --------------------------------------------------------------------------- list / type
def _list(args):
    with CliNode(args) as cli:
        cli.wait_for(cli.others_known, cli.grace_left())
        names_and_types = get_service_names_and_types(
            cli.node, include_hidden_services=args.include_hidden_services)
    if args.count_services:
        print(len(names_and_types))
        return
    for name, types in names_and_types:
        print(f'{name} [{", ".join(types)}]' if args.show_types else name)


def _type(args):
    with CliNode(args) as cli:
        def lookup():
            for name, types in get_service_names_and_types(
                    cli.node, include_hidden_services=args.include_hidden_services):
                if name == args.service_name:
                    return types
            return None
        types = cli.wait_for(lookup, cli.grace_left())
    if types is None:
        return 1
    for t in types:
        print(t)
    return 0


# --------------------------------------------------------------------------- call
def _service_class(service_type):
    try:
        return get_service(service_type)
    except TypeError:
        raise RuntimeError('The passed type is not a service')
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError('The passed service type is invalid')


def _call(args):
    if args.rate is not None and args.rate <= 0:
        raise RuntimeError('rate must be greater than zero')
    period = 1.0 / args.rate if args.rate else None
    values = sys.stdin.read() if args.stdin else args.values
    srv_class = _service_class(args.service_type)
    try:
        values_dictionary = yaml.safe_load(values)
    except yaml.YAMLError as e:  # ros2cli shows a traceback here
        return 'Failed to populate field: the values are not valid YAML: {0}'.format(
            str(e).replace('\n', ' '))
    parts = args.service_type.split('/')
    node_name = _REQUESTER_NAME % (parts[0], parts[-1])
    # ros2cli's requester does not spin for discovery: it asks the graph at once.
    with CliNode(args, node_name=node_name, spin_time=0.0) as cli:
        client = cli.node.create_client(srv_class, args.service_name)
        request = srv_class.Request()
        try:
            set_message_fields(request, values_dictionary)
        except Exception as e:
            return 'Failed to populate field: {0}'.format(e)
        if not client.service_is_ready():
            print('waiting for service to become available...')
            cli.wait_for(client.service_is_ready, float('inf'))
        while cli.ok():
            print('requester: making request: %r\n' % request)
            last_call = time.monotonic()
            future = cli.call(client, request)
            if future.result() is None:
                raise RuntimeError('Exception while calling service: %r' % future.exception())
            print('response:\n%r\n' % future.result())
            if period is None:
                break
            cli.spin_for(last_call + period - time.monotonic())
    return 0


# --------------------------------------------------------------------------- parsers
def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'service', 'Various service related sub-commands')
    parser.add_argument('--include-hidden-services', '-a', '--all', action='store_true',
                        help='Consider hidden services as well')

    p = verbs.add_parser('list', help='Output a list of available services',
                         description='Output a list of available services')
    common.add_strategy_arguments(p)
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the service type')
    p.add_argument('-c', '--count-services', action='store_true',
                   help='Only display the number of services discovered')
    p.add_argument('--include-hidden-services', action='store_true',
                   default=argparse.SUPPRESS, help='Consider hidden services as well')
    p.set_defaults(func=_list)

    p = verbs.add_parser('type', help="Output a service's type",
                         description="Output a service's type")
    p.add_argument('service_name',
                   help="Name of the ROS service to get type (e.g. '/talker/list_parameters')")
    p.set_defaults(func=_type)

    p = verbs.add_parser('call', help='Call a service', description='Call a service')
    p.add_argument('service_name',
                   help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    p.add_argument('service_type',
                   help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    group = p.add_mutually_exclusive_group()
    group.add_argument('values', nargs='?', default='{}',
                       help="Values to fill the service request with in YAML format (e.g. "
                            "'{a: 1, b: 2}'), otherwise the service request will be "
                            'published with default values')
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    p.add_argument('-r', '--rate', metavar='N', type=float,
                   help='Repeat the call at a specific rate in Hz')
    p.set_defaults(func=_call)
    return parser
