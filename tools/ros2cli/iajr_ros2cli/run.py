"""``ros2 run [--prefix CMD] PKG EXE [args...]``.

Finds ``<prefix>/lib/<PKG>/**/<EXE>`` through the ament index, runs it with everything after
EXE passed verbatim, and returns its exit code.

Signals (better than Jazzy, which does not forward SIGTERM): SIGINT and SIGTERM that another
process sends to ``ros2`` (``kill``, a supervisor, a test) are forwarded to the child. A
SIGINT the terminal generates for Ctrl-C already reaches the child (same foreground process
group), so it is not sent a second time. Either way ``ros2 run`` waits for the child.
"""

import argparse
import os
import shlex
import signal
import subprocess

from .pkg import PackageNotFound, get_executable_paths

ROS2RUN_MSG_PREFIX = '[ros2run]:'
# SIGINT/SIGTERM as ros2cli should (Jazzy's ros2 run does not forward SIGTERM); SIGUSR1/2 too, so
# tools driven by user signals (the emulated Due's unplug/replug) work through `ros2 run`.
_FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2)
# si_code values from <asm-generic/siginfo.h>: sent by kill()/tgkill()/sigqueue() vs kernel
_SI_KERNEL = 0x80


class MultipleExecutables(Exception):
    def __init__(self, paths):
        super().__init__(paths)
        self.paths = paths


def get_executable_path(*, package_name, executable_name):
    matches = [p for p in get_executable_paths(package_name=package_name)
               if os.path.basename(p) == executable_name]
    if not matches:
        return None
    if len(matches) > 1:
        raise MultipleExecutables(matches)
    return matches[0]


def _unblock_in_child():
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _WATCHED)


_WATCHED = set(_FORWARDED) | {signal.SIGCHLD}


def run_executable(*, path, argv, prefix=None):
    """Run ``[prefix...] path argv...``, forwarding SIGINT/SIGTERM; return its exit code.

    The signals are blocked here and collected with sigtimedwait, so none is lost between
    start and wait and ``ros2 run`` itself cannot be interrupted before its child; the child
    starts with them unblocked and at their default action (even when ``ros2 run`` was
    started with SIGINT ignored, as ``cmd &`` in a script does).
    """
    cmd = [path] + list(argv)
    if prefix is not None:
        cmd = prefix + cmd
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _WATCHED)
    old_handlers = {sig: signal.signal(sig, signal.SIG_DFL) for sig in _FORWARDED}
    try:
        try:
            process = subprocess.Popen(cmd, preexec_fn=_unblock_in_child)
        except OSError as e:
            raise RuntimeError(f"Failed to run '{' '.join(cmd)}': {e.strerror}")
        while process.poll() is None:
            info = signal.sigtimedwait(_WATCHED, 0.5)
            if info is None or info.si_signo == signal.SIGCHLD:
                continue
            # Terminal-generated signals (si_code SI_KERNEL) reached the child already.
            if info.si_code != _SI_KERNEL and process.poll() is None:
                try:
                    os.kill(process.pid, info.si_signo)
                except ProcessLookupError:
                    pass
        rc = process.returncode
    finally:
        while signal.sigtimedwait(_WATCHED, 0) is not None:  # drop what is still pending
            pass
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
    if rc != 0:
        if rc < 0 and -rc in signal.valid_signals():
            print(ROS2RUN_MSG_PREFIX, signal.strsignal(-rc), flush=True)
        else:
            print(ROS2RUN_MSG_PREFIX, 'Process exited with failure %d' % rc, flush=True)
    return rc


def _main(args):
    try:
        path = get_executable_path(
            package_name=args.package_name, executable_name=args.executable_name)
    except PackageNotFound:
        raise RuntimeError(f"Package '{args.package_name}' not found")
    except MultipleExecutables as e:
        raise RuntimeError('Multiple executables found:' + ''.join(f'\n- {p}' for p in e.paths))
    if path is None:
        return 'No executable found'
    prefix = shlex.split(args.prefix) if args.prefix is not None else None
    return run_executable(path=path, argv=args.argv, prefix=prefix)


def add_parser(subparsers):
    parser = subparsers.add_parser(
        'run', help='Run a package specific executable',
        description='Run a package specific executable')
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. Command must be wrapped '
             "in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='Pass arbitrary arguments to the executable')
    parser.set_defaults(func=_main, uses_own_signals=True)
    return parser
