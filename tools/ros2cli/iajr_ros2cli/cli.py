"""Entry point of ``ros2``: the iajr compatible subset of ros2cli (ROS 2 Jazzy).

Exit codes as ros2cli: a verb's error text goes to stderr with exit 1, argparse usage errors
exit 2, Ctrl-C (KeyboardInterrupt) exits 2, SIGTERM exits 15, ``ros2 run`` returns the
child's code (256 - N when the child died of signal N).

If another ``ros2`` that is not an iajr one is on PATH (a real ROS 2 install), we exec it with
the same arguments instead, so a sourced ROS install always wins.
"""

import argparse
import os
import sys

DESCRIPTION = (
    'ros2 is an extensible command-line tool for ROS 2.\n\n'
    'This is the iajr compatible subset of ros2cli (ROS 2 Jazzy 0.32.x), installed by\n'
    'scripts/setup because no real ros2 was found. It implements the commands and verbs\n'
    'below with ros2cli\'s options, output and exit codes; anything else needs ros2cli.\n'
    'When a real ros2 appears on PATH, this command hands over to it.')

_MARKER = b'iajr_ros2cli'
_DELEGATED_ENV = 'IAJR_ROS2_DELEGATED'


# --------------------------------------------------------------------------- stepping aside
def _is_iajr_script(path):
    try:
        with open(path, 'rb') as f:
            return _MARKER in f.read(4096)
    except OSError:
        return False


def find_other_ros2(path_env=None, me=None):
    """The first ``ros2`` on PATH that is neither this script nor another iajr copy."""
    me = os.path.realpath(me if me is not None else sys.argv[0])
    for d in (path_env if path_env is not None else os.environ.get('PATH', '')).split(
            os.pathsep):
        candidate = os.path.join(d or os.curdir, 'ros2')
        if not (os.path.isfile(candidate) and os.access(candidate, os.X_OK)):
            continue
        if os.path.realpath(candidate) == me or _is_iajr_script(candidate):
            continue
        return candidate
    return None


def _step_aside(argv):
    if os.environ.get(_DELEGATED_ENV):
        return
    other = find_other_ros2()
    if other is None:
        return
    os.environ[_DELEGATED_ENV] = other
    try:
        os.execv(other, [other] + list(argv))
    except OSError as e:  # not runnable after all: carry on ourselves
        print(f'iajr ros2: could not run {other} ({e.strerror}); using the iajr subset',
              file=sys.stderr)


# --------------------------------------------------------------------------- parser
def _make_group(subparsers, name, help_text):
    """A command with verbs (``ros2 topic <verb>``); alone it prints its help."""
    parser = subparsers.add_parser(
        name, help=help_text, description=help_text,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(
        title='Commands', dest='verb', required=False,
        metavar=f'Call `ros2 {name} <command> -h` for more detailed usage.')
    parser.set_defaults(func=None, group_parser=parser)
    _LISTINGS.append((parser, verbs))
    return parser, verbs


_LISTINGS = []


def _list_in_description(parser, subparsers_action):
    """Show the sub-commands as ros2cli does: a two-column list as the group description,
    followed by the 'Call `... -h`' line (argparse would list them with deep indentation)."""
    entries = sorted((a.dest, a.help or '') for a in subparsers_action._choices_actions)
    width = max((len(n) for n, _ in entries), default=0)
    listing = '\n'.join(f'{n.ljust(width)}  {h}' for n, h in entries)
    for group in parser._action_groups:
        if subparsers_action in group._group_actions:
            group.description = listing
    subparsers_action._choices_actions = []


def build_parser():
    from . import interface, node, param, pkg, run, service, topic

    parser = argparse.ArgumentParser(prog='ros2', description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        '--use-python-default-buffering', action='store_true', default=False,
        help='Do not force line buffering in stdout and instead use the python default '
             'buffering, which might be affected by PYTHONUNBUFFERED/-u and depends on '
             'whatever stdout is interactive or not')
    commands = parser.add_subparsers(
        title='Commands', dest='command', required=False,
        metavar='Call `ros2 <command> -h` for more detailed usage.')
    interface.add_parser(commands, _make_group)
    node.add_parser(commands, _make_group)
    param.add_parser(commands, _make_group)
    pkg.add_parser(commands, _make_group)
    run.add_parser(commands)
    service.add_parser(commands, _make_group)
    topic.add_parser(commands, _make_group)
    _list_in_description(parser, commands)
    for group_parser, verbs in _LISTINGS:
        _list_in_description(group_parser, verbs)
    _LISTINGS.clear()
    return parser


# --------------------------------------------------------------------------- main
def _run(argv):
    from .common import Terminated, ensure_ament_prefix_path, install_signal_handlers

    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.use_python_default_buffering:
        try:
            sys.stdout.reconfigure(line_buffering=True)
        except (AttributeError, ValueError):
            pass
    if args.command is None:
        parser.print_help()
        return 0
    if getattr(args, 'func', None) is None:
        args.group_parser.print_help()
        return 0
    ensure_ament_prefix_path()
    if not getattr(args, 'uses_own_signals', False):
        install_signal_handlers()
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 2
    except Terminated:
        return 15
    except RuntimeError as e:
        return str(e)
    except Exception as e:
        # A bad topic or node name (rclpy's NameValidationException) is the user's error:
        # say what is wrong instead of a traceback.
        if type(e).__module__ == 'rclpy.exceptions':
            return str(e)
        raise


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    _step_aside(argv)
    try:
        rc = _run(argv)
    except KeyboardInterrupt:  # Ctrl-C outside a verb (while parsing / importing)
        rc = 2
    except BrokenPipeError:  # e.g. `ros2 topic echo /x | head`: stop quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except OSError:
            pass
        rc = 1
    if isinstance(rc, str):
        print(rc, file=sys.stderr)
        rc = 1
    elif rc is None:
        rc = 0
    # Same as sys.exit(rc) for ints; flushing first so that a closed pipe stays quiet.
    try:
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
    return rc


if __name__ == '__main__':
    sys.exit(main())
