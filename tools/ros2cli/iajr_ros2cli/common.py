"""Shared pieces of the verbs: argument types, the hidden CLI node, signals, ament paths."""

import argparse
import os
import signal
import sys
import time

HIDDEN_NODE_PREFIX = '_'
CLI_NODE_NAME_PREFIX = HIDDEN_NODE_PREFIX + 'ros2cli'
DEFAULT_SPIN_TIME = 0.5
# How long to keep looking for something the graph should have before saying it is not there.
# Fast DDS answers a new participant's announcement with its own at once, but here that answer
# is lost often enough (measured: 25-75 % of fresh CLI processes on this 2-core machine) that
# discovery then waits for the remote's periodic announcement, every 3 s by default. ros2cli
# hides this behind its daemon; we have none, so we wait up to this long instead.
DISCOVERY_GRACE = 3.5
# Longest time the process sits in rclpy's C wait before Python gets a chance to run its
# signal handlers (rclpy's own handlers are off, see CliNode).
SPIN_SLICE = 0.1


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM; ros2cli exits 15 on it."""


def _raise_terminated(signum, frame):
    raise Terminated()


def install_signal_handlers():
    """SIGINT -> KeyboardInterrupt (even if inherited as ignored, e.g. from ``cmd &`` in a
    script: rclpy's handler in ros2cli reacts to it too), SIGTERM -> :class:`Terminated`."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _raise_terminated)


# --------------------------------------------------------------------------- ament index
def ensure_ament_prefix_path():
    """Make the ament index of this interpreter's prefix visible.

    The ROS wheels install their index under ``sys.prefix`` but leave AMENT_PREFIX_PATH
    unset; append ``sys.prefix`` (lowest priority) when it has an index and is missing.
    """
    index = os.path.join(sys.prefix, 'share', 'ament_index', 'resource_index')
    entries = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    norm = {os.path.realpath(p) for p in entries}
    if os.path.isdir(index) and os.path.realpath(sys.prefix) not in norm:
        entries.append(sys.prefix)
        os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(entries)


# --------------------------------------------------------------------------- argument types
def positive_int(string):
    try:
        value = int(string)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def unsigned_int(string):
    try:
        value = int(string)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be non-negative integer')
    return value


def nonnegative_int(string):
    value = int(string)  # ValueError -> argparse's "invalid nonnegative_int value"
    if value < 0:
        raise ValueError('Value must be positive or zero')
    return value


def positive_float(string):
    try:
        value = float(string)
    except ValueError:
        raise argparse.ArgumentTypeError('Expects a floating point number')
    if value <= 0.0:
        raise argparse.ArgumentTypeError('Value must be positive')
    return value


def add_direct_arguments(parser):
    """Options of ros2cli's DirectNode (used by hz and pub)."""
    parser.add_argument(
        '--spin-time', type=float, default=DEFAULT_SPIN_TIME,
        help='Spin time in seconds to wait for discovery (only applies when not using an '
             'already running daemon)')
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true',
        help='Enable ROS simulation time')


def add_strategy_arguments(parser):
    """Options of ros2cli's NodeStrategy (list, echo, info, node list)."""
    parser.add_argument(
        '--no-daemon', action='store_true',
        help='Do not spawn nor use an already running daemon (accepted for compatibility: '
             'this implementation never uses a daemon)')
    add_direct_arguments(parser)


def add_qos_arguments(parser, entity: str, default_profile, default_text=None):
    """The --qos-* options of ros2cli (choices from rclpy)."""
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSLivelinessPolicy,
                           QoSPresetProfiles, QoSReliabilityPolicy)
    parser.add_argument(
        '--qos-profile', choices=QoSPresetProfiles.short_keys(), default=default_profile,
        help=f'Quality of service preset profile to {entity} with (default: '
             f'{default_text or default_profile})')
    parser.add_argument(
        '--qos-depth', metavar='N', type=int, default=None,
        help=f'Queue size setting to {entity} with (overrides depth value of --qos-profile '
             'option)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(), default=None,
        help=f'History of samples setting to {entity} with (overrides history value of '
             '--qos-profile option)')
    parser.add_argument(
        '--qos-reliability', choices=QoSReliabilityPolicy.short_keys(), default=None,
        help=f'Quality of service reliability setting to {entity} with (overrides '
             'reliability value of --qos-profile option, default: Compatible profile with '
             'running endpoints )')
    parser.add_argument(
        '--qos-durability', choices=QoSDurabilityPolicy.short_keys(), default=None,
        help=f'Quality of service durability setting to {entity} with (overrides durability '
             'value of --qos-profile option, default: Compatible profile with running '
             'endpoints )')
    parser.add_argument(
        '--qos-liveliness', choices=QoSLivelinessPolicy.short_keys(), default=None,
        help=f'Quality of service liveliness setting to {entity} with (overrides liveliness '
             'value of --qos-profile option')
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds', type=float, default=None,
        help=f'Quality of service liveliness lease duration setting to {entity} with '
             '(overrides liveliness lease duration value of --qos-profile option')


def qos_args_given(args) -> bool:
    return any(getattr(args, k, None) is not None for k in (
        'qos_reliability', 'qos_durability', 'qos_depth', 'qos_history', 'qos_liveliness',
        'qos_liveliness_lease_duration_seconds'))


def configure_qos(profile, args):
    """Apply the --qos-* overrides of ``args`` to ``profile`` (in place) and return it."""
    from rclpy.duration import Duration
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSLivelinessPolicy,
                           QoSReliabilityPolicy)
    if getattr(args, 'qos_history', None):
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if getattr(args, 'qos_durability', None):
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if getattr(args, 'qos_reliability', None):
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if getattr(args, 'qos_liveliness', None):
        profile.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    lease = getattr(args, 'qos_liveliness_lease_duration_seconds', None)
    if lease is not None and lease >= 0:
        profile.liveliness_lease_duration = Duration(seconds=lease)
    depth = getattr(args, 'qos_depth', None)
    if depth is not None and depth >= 0:
        profile.depth = depth
    elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1
    return profile


# --------------------------------------------------------------------------- the CLI node
class CliNode:
    """A hidden node ``_ros2cli_<pid>`` that has spun ``--spin-time`` s for discovery.

    rclpy's signal handlers are not installed: SIGINT is Python's KeyboardInterrupt and
    SIGTERM our :class:`Terminated`, delivered between short waits (:data:`SPIN_SLICE`).
    """

    def __init__(self, args, node_name=None, spin_time=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        if node_name is not None:
            from rclpy.validate_node_name import validate_node_name
            validate_node_name(node_name)  # InvalidNodeNameException: reported, exit 1
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = None
        self.executor = None
        try:
            name = node_name or f'{CLI_NODE_NAME_PREFIX}_{os.getpid()}'
            self.node = rclpy.create_node(
                name, context=self.context, start_parameter_services=False,
                parameter_overrides=[Parameter(
                    'use_sim_time', value=bool(getattr(args, 'use_sim_time', False)))])
            self._created = time.monotonic()
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
            self.spin_for(getattr(args, 'spin_time', DEFAULT_SPIN_TIME)
                          if spin_time is None else spin_time)
        except BaseException:
            self.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def ok(self) -> bool:
        return self.context.ok()

    def spin_once(self, timeout=SPIN_SLICE):
        self.executor.spin_once(timeout_sec=max(0.0, min(timeout, SPIN_SLICE)))

    def spin_for(self, seconds):
        end = time.monotonic() + max(0.0, seconds)
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.spin_once(left)

    def wait_for(self, predicate, timeout):
        """Spin until ``predicate()`` is true or ``timeout`` s passed; returns its last value."""
        end = time.monotonic() + max(0.0, timeout)
        while True:
            value = predicate()
            left = end - time.monotonic()
            if value or left <= 0 or not self.ok():
                return value
            self.spin_once(min(left, 0.05))

    def call(self, client, request):
        """Call a service and spin until its answer; returns the future (done)."""
        future = client.call_async(request)
        while not future.done():
            if not self.ok():
                raise Terminated()
            self.spin_once()
        return future

    def grace_left(self):
        """Seconds of :data:`DISCOVERY_GRACE` not yet spent since the node was created."""
        return max(0.0, self._created + DISCOVERY_GRACE - time.monotonic())

    def others_known(self):
        """True once a node that is not hidden (not another CLI instance) is in the graph."""
        return any(name and not name.startswith(HIDDEN_NODE_PREFIX)
                   for name, _ in self.node.get_node_names_and_namespaces())

    def close(self):
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=0)
            if self.node is not None:
                self.node.destroy_node()
        except Exception:
            pass
        finally:
            try:
                if self.context.ok():
                    self._rclpy.shutdown(context=self.context)
            except Exception:
                pass
            self.executor = None
            self.node = None


def is_hidden_name(name: str) -> bool:
    """True if any token of a ROS name starts with '_' (hidden)."""
    return any(part.startswith(HIDDEN_NODE_PREFIX) for part in name.split('/'))
