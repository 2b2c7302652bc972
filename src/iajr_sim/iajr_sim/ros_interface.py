"""The ROS side shared by the sim node, the hardware bridge node and the control node.

Topic names, QoS profiles, the conversion of a decoded sensor frame into the published
messages, robot-parameter declaration, and the node entry-point wrapper (clean exit on Ctrl-C
and SIGTERM, clear refusal of bad parameters). Because the sim node and the bridge both build
their messages here from the same ``RawSensorFrame``/``SensorReading`` (``sensor_frame.py``),
the controller cannot tell them apart.

Together with the nodes, this is the only place of the package that imports rclpy; the physics
core does not.
"""

from __future__ import annotations

import math
import sys
from typing import Any, Callable, Dict, Optional, Sequence, Tuple

from .params import ParameterError, config_from_parameters, parameter_specs, ROBOTS
from .sensor_frame import RawSensorFrame, SensorReading

# ------------------------------------------------------------------------- topic names
# Relative names: /iajr/... in the root namespace; a namespace (``-r __ns:=/robot1``) moves all.
TOPIC_ENCODER = 'iajr/encoder'
TOPIC_IR_RANGE = 'iajr/ir_range'
TOPIC_CONTACT = 'iajr/contact'
TOPIC_PWM_CMD = 'iajr/pwm_cmd'
TOPIC_CONTROLLER_STATE = 'iajr/controller_state'
TOPIC_RC = 'iajr/rc'
TOPIC_GROUND_TRUTH = 'iajr/ground_truth'
TOPIC_RAW_SENSORS = 'iajr/raw_sensors'
TOPIC_DIAGNOSTICS = '/diagnostics'

FRAME_SPINNER = 'iajr_spinner_link'
FRAME_IR = 'iajr_ir_link'
FRAME_BODY = 'iajr_base_link'

# Sharp GP2Y0A41SK0F class: a narrow beam (datasheet: a few degrees). [rad]
IR_FIELD_OF_VIEW = math.radians(5.0)

ROBOT_REQUIRED_PREFIXES = ('g', 'spinner.', 'motor.', 'body.')


# ------------------------------------------------------------------------- QoS profiles
def sensor_qos():
    """Sensor data: best effort, keep last 5, volatile (rclpy's qos_profile_sensor_data)."""
    from rclpy.qos import qos_profile_sensor_data
    return qos_profile_sensor_data


def command_qos():
    """PWM commands: reliable, keep last 1 (only the newest command matters), volatile."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def state_qos():
    """Controller state, ground truth, diagnostics: reliable, keep last 10, volatile."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


# ------------------------------------------------------------------------- messages
def range_value(reading: SensorReading, min_range: float, max_range: float) -> float:
    """``sensor_msgs/Range.range`` per REP 117: the distance inside [min, max]; ``-inf`` below
    the minimum (too close), ``+inf`` above the maximum or without a signal (nothing seen)."""
    d = reading.ir_distance
    if not math.isfinite(d) or d > max_range:
        return math.inf
    if d < min_range:
        return -math.inf
    return d


def sensor_messages(reading: SensorReading, frame: RawSensorFrame, stamp, counts_per_rev: int,
                    ir_min_range: float, ir_max_range: float):
    """``(EncoderReading, Range, ContactState)`` for one decoded frame, all with ``stamp``."""
    from iajr_msgs.msg import ContactState, EncoderReading
    from sensor_msgs.msg import Range

    enc = EncoderReading()
    enc.header.stamp = stamp
    enc.header.frame_id = FRAME_SPINNER
    enc.count = int(frame.encoder_count)
    enc.revolutions = int(frame.revolutions)
    enc.counts_per_rev = int(counts_per_rev)
    enc.index_seen = bool(frame.index_seen)
    enc.angle = float(reading.theta_hat)
    enc.angular_velocity = float(reading.omega)

    rng = Range()
    rng.header.stamp = stamp
    rng.header.frame_id = FRAME_IR
    rng.radiation_type = Range.INFRARED
    rng.field_of_view = IR_FIELD_OF_VIEW
    rng.min_range = float(ir_min_range)
    rng.max_range = float(ir_max_range)
    rng.range = range_value(reading, ir_min_range, ir_max_range)

    con = ContactState()
    con.header.stamp = stamp
    con.header.frame_id = FRAME_BODY
    con.in_contact = bool(reading.contact)
    return enc, rng, con


def raw_sensors_message(frame: RawSensorFrame, stamp):
    """``iajr_msgs/RawSensors`` for one frame (published next to the SI topics, same stamp)."""
    from iajr_msgs.msg import RawSensors

    def u16(v) -> int:
        return min(max(int(v), 0), 0xFFFF)
    msg = RawSensors()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_BODY
    msg.device_time_us = max(int(frame.timestamp_us), 0)
    msg.seq = int(frame.seq) & 0xFFFF
    msg.encoder_count = int(frame.encoder_count)
    msg.revolutions = int(frame.revolutions)
    msg.index_seen = bool(frame.index_seen)
    msg.ir_adc = u16(frame.ir_adc)
    msg.contact = bool(frame.contact)
    msg.battery_mv = u16(frame.battery_mv)
    rc = [u16(v) for v in tuple(frame.rc_us)[:6]]
    msg.rc_us = rc + [0] * (6 - len(rc))
    msg.duty_applied = float(frame.duty_applied)
    msg.watchdog_tripped = bool(frame.watchdog_tripped)
    msg.command_fault = bool(frame.command_fault)
    return msg


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: Dict[str, Any]):
    """One ``diagnostic_msgs/DiagnosticStatus`` (level: 0 OK, 1 WARN, 2 ERROR, 3 STALE)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    st = DiagnosticStatus()
    st.level = bytes([int(level)])
    st.name = name
    st.hardware_id = hardware_id
    st.message = message
    st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    return st


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)


# ------------------------------------------------------------------------- parameters
def _descriptor(ptype: str, description: str, read_only: bool = True):
    from rcl_interfaces.msg import ParameterDescriptor, ParameterType
    t = {'double': ParameterType.PARAMETER_DOUBLE, 'integer': ParameterType.PARAMETER_INTEGER,
         'string': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL}[ptype]
    return ParameterDescriptor(type=t, description=description, read_only=read_only)


def declare_and_get(node, name: str, ptype: str, default: Any, description: str = '',
                    read_only: bool = False) -> Any:
    """Declare one parameter and return its value; a wrong type from the params file becomes a
    ``ParameterError`` naming the parameter (e.g. ``1182`` written where ``1182.0`` is meant).
    ``default=None`` makes the parameter required."""
    from rclpy.exceptions import (InvalidParameterTypeException,
                                  ParameterUninitializedException)
    from rclpy.parameter import Parameter
    desc = _descriptor(ptype, description, read_only)
    ros_type = {'double': Parameter.Type.DOUBLE, 'integer': Parameter.Type.INTEGER,
                'string': Parameter.Type.STRING, 'bool': Parameter.Type.BOOL}[ptype]
    try:
        if default is None:
            node.declare_parameter(name, ros_type, desc)
        else:
            node.declare_parameter(name, default, desc)
        return node.get_parameter(name).value
    except InvalidParameterTypeException as exc:
        hint = ' (write floats with a decimal point, e.g. 1182.0)' if ptype == 'double' else ''
        raise ParameterError(f"parameter '{name}': expected {ptype}{hint}: {exc}", name) from None
    except ParameterUninitializedException:
        raise ParameterError(f"parameter '{name}' is missing (start the node with "
                             "--ros-args --params-file config/<robot>.yaml)", name) from None


def declare_robot_config(node):
    """Declare the robot-model parameters (``robot``, ``g``, ``spinner.*``, ``motor.*``,
    ``body.*``, ``sensors.*``) on ``node`` and build the validated ``RobotConfig``.

    Physical parameters are required (they come from the params file); sensor parameters,
    ``seed`` and ``variant`` default to the core's defaults. Raises ``ParameterError`` naming
    the bad parameter."""
    robot = declare_and_get(node, 'robot', 'string', None,
                            'robot model: ' + ' | '.join(ROBOTS), read_only=True)
    if robot not in ROBOTS:
        raise ParameterError(f"parameter 'robot': {robot!r} is not one of {', '.join(ROBOTS)}",
                             'robot')
    flat: Dict[str, Any] = {'robot': robot}
    for spec in parameter_specs(robot):
        if spec.name == 'robot':
            continue
        required = spec.name == 'g' or spec.name.startswith(ROBOT_REQUIRED_PREFIXES[1:])
        flat[spec.name] = declare_and_get(node, spec.name, spec.type,
                                          None if required else spec.default,
                                          spec.description, read_only=True)
    return config_from_parameters(flat)


# ------------------------------------------------------------------------- executor
EXECUTORS = ('events', 'single')


def make_executor(context=None, kind: Optional[str] = None):
    """The executor the iajr nodes spin on (``run_node(..., executor_factory=make_executor)``).

    ``kind``: ``'events'`` -- rclpy's ``EventsExecutor`` (C++ event queue; in a sim <-> control
    round trip across two processes it is faster and lighter than the default, see
    bench/bench_nodes.py) -- or ``'single'`` (``SingleThreadedExecutor``).  Default: the
    environment variable ``IAJR_EXECUTOR``, else ``'events'``."""
    import os
    kind = kind or os.environ.get('IAJR_EXECUTOR', '') or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f"IAJR_EXECUTOR must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


# ------------------------------------------------------------------------- entry point
def run_node(make_node: Callable[[], Any], name: str, args: Optional[Sequence[str]] = None,
             executor_factory: Optional[Callable[[], Any]] = None) -> int:
    """Run one node until Ctrl-C or SIGTERM; return the process exit code.

    ``make_node()`` builds the node (inside an initialised rclpy). A ``ParameterError`` while
    building is logged as one clear line and exits 2 without a traceback. Ctrl-C (SIGINT) and
    SIGTERM stop the spin loop while the ROS context is still alive, so the node's
    ``safe_stop()`` (if any) can still publish, e.g. a 0 % PWM command; then the node is
    destroyed and rclpy shut down, exit code 0.
    """
    import signal
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=list(sys.argv if args is None else args),
               signal_handler_options=SignalHandlerOptions.NO)
    logger = rclpy.logging.get_logger(name)
    stopping = []

    def _on_signal(signum, _frame):
        stopping.append(signum)

    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        try:
            node = make_node()
        except ParameterError as exc:
            logger.fatal(f'refusing to start: {exc}')
            return 2
        executor = executor_factory() if executor_factory else SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while not stopping and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        if stopping:
            logger.info(f'{signal.Signals(stopping[0]).name} received, shutting down')
    finally:
        if node is not None:
            stop = getattr(node, 'safe_stop', None)
            if stop is not None:
                try:
                    stop()
                except Exception as exc:  # noqa: BLE001 - shutting down: report, go on
                    logger.error(f'safe stop failed: {exc}')
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    return 0
