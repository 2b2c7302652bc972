"""The rclpy side shared by the bring-up commands: a session (own context, node, executor and
Ctrl-C/SIGTERM handling), waiting on conditions, service calls and remote parameters, and the
topics' types and QoS.

Command-line tools here are procedures (measure, then ask, then write), not long-running nodes,
so they run their own loop instead of ``ros_interface.run_node``: ``RosSession`` turns SIGINT
and SIGTERM into ``stop_requested`` while the ROS context stays alive, so the tool can still
switch the control node to idle (0 %) before it exits. Each session has its own
``rclpy.Context``, so tests can run a tool's ``main()`` in-process many times.
"""

from __future__ import annotations

import signal
import sys
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

__all__ = ['RosSession', 'RemoteError', 'split_ros_args', 'KNOWN_TOPICS', 'qos_for',
           'message_class', 'raw_sensors_class', 'stamp_seconds']


class RemoteError(RuntimeError):
    """A node did not answer, or refused a request (the message says which and why)."""


def split_ros_args(argv: Optional[Sequence[str]]) -> Tuple[List[str], List[str]]:
    """``(tool args, full argv for rclpy)``: everything from ``--ros-args`` on is ROS's."""
    argv = list(sys.argv if argv is None else argv)
    full = argv
    own = argv[1:]
    if '--ros-args' in own:
        i = own.index('--ros-args')
        own = own[:i]
    return own, full


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


# ------------------------------------------------------------------- topics, types and QoS
# Relative names as in iajr_sim.ros_interface (resolved in the node's namespace); QoS class as
# in the README's topic table.
KNOWN_TOPICS: Dict[str, Tuple[str, str]] = {
    'iajr/encoder': ('iajr_msgs/msg/EncoderReading', 'sensor'),
    'iajr/ir_range': ('sensor_msgs/msg/Range', 'sensor'),
    'iajr/contact': ('iajr_msgs/msg/ContactState', 'sensor'),
    'iajr/raw_sensors': ('iajr_msgs/msg/RawSensors', 'sensor'),
    'iajr/pwm_cmd': ('iajr_msgs/msg/PwmCommand', 'command'),
    'iajr/controller_state': ('iajr_msgs/msg/ControllerState', 'state'),
    'iajr/rc': ('sensor_msgs/msg/Joy', 'sensor'),
    'iajr/ground_truth': ('iajr_msgs/msg/GroundTruth', 'state'),
    '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', 'state'),
}


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the generated class (ImportError/AttributeError if absent)."""
    import importlib
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3:
        raise ValueError(f'not a message type: {type_name!r}')
    return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])


def raw_sensors_class():
    """``iajr_msgs/msg/RawSensors`` if this workspace has it, else None."""
    try:
        return message_class('iajr_msgs/msg/RawSensors')
    except (ImportError, AttributeError):
        return None


def qos_for(kind: str, depth: int = 100):
    """A subscription profile compatible with the publishers of a topic class, with a deep
    history so a busy executor does not lose samples (``sensor``: best effort; ``command``,
    ``state``: reliable; all volatile)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    rel = ReliabilityPolicy.BEST_EFFORT if kind == 'sensor' else ReliabilityPolicy.RELIABLE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=rel,
                      durability=DurabilityPolicy.VOLATILE)


# ------------------------------------------------------------------- the session
class RosSession:
    """``with RosSession('calibrate_ir', argv) as s: s.node ... s.spin_until(...)``."""

    def __init__(self, name: str, argv: Optional[Sequence[str]] = None,
                 handle_signals: bool = True):
        self.name = name
        self.argv = list(sys.argv if argv is None else argv)
        self.handle_signals = handle_signals
        self.stop_requested: Optional[int] = None
        self.context = None
        self.node = None
        self.executor = None
        self._old = {}

    def __enter__(self) -> 'RosSession':
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.context = rclpy.Context()
        rclpy.init(args=self.argv, context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        if self.handle_signals:
            try:
                self._old = {s: signal.signal(s, self._on_signal)
                             for s in (signal.SIGINT, signal.SIGTERM)}
            except ValueError:      # not the main thread: the caller handles stopping
                self._old = {}
        self.node = rclpy.create_node(self.name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def _on_signal(self, signum, _frame):
        if self.stop_requested is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt      # a second Ctrl-C: the caller's finally still runs
        self.stop_requested = signum

    def __exit__(self, *exc) -> None:
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=1.0)
            if self.node is not None:
                self.node.destroy_node()
        finally:
            if self.context is not None:
                self.context.try_shutdown()
            for s, h in self._old.items():
                signal.signal(s, h)

    @property
    def logger(self):
        return self.node.get_logger()

    def spin_once(self, timeout: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, predicate: Callable[[], bool], timeout: float,
                   ignore_stop: bool = False) -> bool:
        """Spin until ``predicate()`` holds (True), ``timeout`` [s] of wall time passes or a
        stop is requested (False)."""
        end = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            if (self.stop_requested is not None and not ignore_stop) \
                    or time.monotonic() >= end:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def resolve(self, name: str) -> str:
        return self.node.resolve_topic_name(name)

    def topic_types(self) -> Dict[str, List[str]]:
        return dict(self.node.get_topic_names_and_types())

    # ---- services -----------------------------------------------------------------------
    def call(self, srv_type, service: str, request, timeout: float = 5.0,
             ignore_stop: bool = True):
        """Call ``service`` (waiting up to ``timeout`` for it to appear and answer)."""
        client = self.node.create_client(srv_type, service)
        try:
            if not self.spin_until(client.service_is_ready, timeout, ignore_stop=ignore_stop):
                raise RemoteError(f'service {self._full(service)} is not available '
                                  f'(waited {timeout:g} s)')
            fut = client.call_async(request)
            if not self.spin_until(fut.done, timeout, ignore_stop=ignore_stop):
                raise RemoteError(f'service {self._full(service)} did not answer within '
                                  f'{timeout:g} s')
            return fut.result()
        finally:
            self.node.destroy_client(client)

    def _full(self, service: str) -> str:
        try:
            return self.node.resolve_service_name(service)
        except Exception:  # noqa: BLE001 - only for the message
            return service

    def wait_for_service(self, srv_type, service: str, timeout: float) -> bool:
        client = self.node.create_client(srv_type, service)
        try:
            return self.spin_until(client.service_is_ready, timeout)
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, target: str, values: Dict[str, Any], timeout: float = 5.0
                       ) -> None:
        """Set parameters of node ``target`` one by one (each checked by the node's own
        validation); ``RemoteError`` with the node's reason on refusal."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        for name, value in values.items():
            req = SetParameters.Request()
            req.parameters = [Parameter(name, value=value).to_parameter_msg()]
            res = self.call(SetParameters, f'{target}/set_parameters', req, timeout)
            r = res.results[0]
            if not r.successful:
                raise RemoteError(f'{target} refused {name} = {value!r}: {r.reason}')

    def get_parameters(self, target: str, names: Iterable[str], timeout: float = 5.0
                       ) -> Dict[str, Any]:
        from rcl_interfaces.msg import ParameterType
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        names = list(names)
        req = GetParameters.Request(names=names)
        res = self.call(GetParameters, f'{target}/get_parameters', req, timeout)
        out = {}
        for n, v in zip(names, res.values):
            out[n] = None if v.type == ParameterType.PARAMETER_NOT_SET \
                else parameter_value_to_python(v)
        return out
