"""``ros2 node list [-a] [-c]``."""

import sys

from . import common
from .common import HIDDEN_NODE_PREFIX, CliNode


def get_node_names(node, include_hidden_nodes=False):
    """Full names (``/ns/name``) of the nodes in the graph, hidden ones on request."""
    names = []
    for name, namespace in node.get_node_names_and_namespaces():
        if include_hidden_nodes or (name and not name.startswith(HIDDEN_NODE_PREFIX)):
            names.append(namespace + ('' if namespace.endswith('/') else '/') + name)
    return names


def _list(args):
    with CliNode(args) as cli:
        cli.wait_for(cli.others_known, cli.grace_left())
        names = get_node_names(cli.node, include_hidden_nodes=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        names = sorted(names)
        if len(set(names)) < len(names):
            print('WARNING: Be aware that there are nodes in the graph that share an exact '
                  'name, which can have unintended side effects.', file=sys.stderr)
        print(*names, sep='\n')


def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'node', 'Various node related sub-commands')
    p = verbs.add_parser('list', help='Output a list of available nodes',
                         description='Output a list of available nodes')
    common.add_strategy_arguments(p)
    p.add_argument('-a', '--all', action='store_true',
                   help='Display all nodes even hidden ones')
    p.add_argument('-c', '--count-nodes', '--count', action='store_true',
                   help='Only display the number of nodes discovered')
    p.set_defaults(func=_list)
    return parser
