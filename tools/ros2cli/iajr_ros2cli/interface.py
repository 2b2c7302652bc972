"""``ros2 interface show TYPE [--all-comments | --no-comments]``.

Prints the interface file from ``<prefix>/share/<pkg>/<msg|srv|action>/<Name>.<ext>`` with
right-stripped lines; every field of a non-primitive type is followed by that type's
definition, one tab deeper (nested definitions without comments and blank lines unless
``--all-comments``); ``--no-comments`` drops comment lines, blank lines and trailing comments
everywhere (as ros2cli's own tests expect). Nested types are found with ``rosidl_adapter``'s
.msg parser, as ros2cli does.
"""

import argparse
import os
import sys

from rosidl_adapter.parser import (ACTION_REQUEST_RESPONSE_SEPARATOR,
                                   SERVICE_REQUEST_RESPONSE_SEPARATOR,
                                   parse_message_string)


def get_interface_path(interface_name: str) -> str:
    from ament_index_python import has_resource
    parts = interface_name.split('/')
    if len(parts) < 2:
        raise ValueError(
            f"Invalid name '{interface_name}'. Expected at least two parts separated by '/'")
    if not all(parts):
        raise ValueError(f"Invalid name '{interface_name}'. Must not contain empty parts")
    if '..' in parts:
        raise ValueError(f"Invalid name '{interface_name}'. Must not contain '..'")
    if len(parts) == 3 and '.' not in parts[-1]:
        interface_name += '.' + parts[1]
    prefix = has_resource('packages', parts[0])
    if not prefix:
        raise LookupError(f"Unknown package '{parts[0]}'")
    path = os.path.join(prefix, 'share', interface_name)
    if not os.path.exists(path):
        raise LookupError(f"Could not find the interface '{path}'")
    return path


class _Line:
    """One line of an interface file.

    A line whose first non-blank character is ``#`` is a comment (a bare ``#`` too); in any
    other line the definition ends at the first ``#``, exactly where the rosidl parser ends
    it. The definition is classified with ``rosidl_adapter``'s .msg parser to find fields of
    non-primitive types (which it resolves relative to the package, as for the message)."""

    def __init__(self, pkg, name, text):
        self.text = text
        self.definition = text if '#' not in text else text[:text.find('#')].rstrip()
        self.field = None
        if self.definition.strip() and self.definition not in (
                SERVICE_REQUEST_RESPONSE_SEPARATOR, ACTION_REQUEST_RESPONSE_SEPARATOR):
            spec = parse_message_string(pkg_name=pkg, msg_name=name,
                                        message_string=self.definition)
            self.field = spec.fields[0] if spec.fields else None

    def is_comment(self):
        return self.text.lstrip().startswith('#')

    def nested_type(self):
        if self.field is None or '/' not in str(self.field.type):
            return None
        name = str(self.field.type)
        if self.field.type.is_array:
            name = name[:name.find('[')]
        return name.replace('/', '/msg/')


def _lines(identifier):
    parts = identifier.split('/')
    if len(parts) != 3:
        raise ValueError(f"Invalid name '{identifier}'. Expected three parts separated by '/'")
    pkg, _, name = parts
    with open(get_interface_path(identifier)) as f:
        for raw in f:
            yield _Line(pkg, name, raw.rstrip())


def _print_line(line, show_comments, indent):
    text = line.text
    if not show_comments:
        if not text.strip() or line.is_comment():
            return
        if line.definition != text:  # a trailing comment was cut off
            text = line.definition.strip()
    if text:
        print('\t' * indent + text)
    else:
        print()


def show_interface(identifier, show_comments=True, show_nested_comments=False, indent=0):
    for line in _lines(identifier):
        _print_line(line, show_comments, indent)
        nested = line.nested_type()
        if nested:
            show_interface(nested, show_nested_comments, show_nested_comments, indent + 1)


class _ReadStdinPipe(argparse.Action):
    """``-`` reads the type from stdin (``ros2 topic type /x | ros2 interface show -``)."""

    def __call__(self, parser, namespace, values, option_string=None):
        if values == '-':
            if sys.stdin.isatty():
                parser.error('expected stdin pipe')
            values = sys.stdin.readline().strip()
        if not values:
            parser.error('the passed value is empty')
        setattr(namespace, self.dest, values)


def _show(args):
    try:
        show_interface(args.type, show_comments=args.all_comments or not args.no_comments,
                       show_nested_comments=args.all_comments)
    except (ValueError, LookupError) as e:
        return str(e)


def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'interface',
                               'Show information about ROS interfaces')
    p = verbs.add_parser('show', help='Output the interface definition',
                         description='Output the interface definition')
    group = p.add_mutually_exclusive_group()
    group.add_argument('--all-comments', default=False, action='store_true',
                       help='Show all comments, including for nested interface definitions')
    group.add_argument('--no-comments', default=False, action='store_true',
                       help='Show no comments or whitespace')
    p.add_argument('type', action=_ReadStdinPipe,
                   help="Show an interface definition (e.g. 'example_interfaces/msg/String'). "
                        "Passing '-' reads the argument from stdin (e.g. "
                        "'ros2 topic type /chatter | ros2 interface show -').")
    p.set_defaults(func=_show)
    return parser
