"""ROS 2 node ``bridge_node``: the Arduino Due (or the emulated Due) as the same topics as the sim
node. Wiring only; the logic lives in ``link`` (serial thread, reconnects), ``bridge_core``
(frame -> SI through iajr_sim's SensorDecoder) and ``rc_mapping`` (RC -> Joy).

    ros2 run iajr_hw_bridge bridge_node --ros-args --params-file config/basketball.yaml \\
        -p bridge_node.port:=/dev/ttyACM0

Publishes ``iajr/raw_sensors``, ``iajr/ir_range``, ``iajr/contact``, ``iajr/encoder`` (in this
order, as the sim node: the encoder message closes a frame; sensor-data QoS, one message each per
SENSOR frame, 100 Hz, same stamp), ``iajr/rc`` (``sensor_msgs/Joy`` at ``bridge_node.rc.rate_hz``,
nothing while the RC signal is lost) and ``/diagnostics`` (1 Hz); subscribes ``iajr/pwm_cmd``.
Calibration (encoder counts per revolution, ``spinner.delta_theta``, IR ``b``/``m``/range) comes
from the robot parameters of the same file; the node's own settings from ``bridge_node.*``.
Messages are published from the serial thread as frames arrive, so the executor never waits on
the port. Header stamps are the device's sample times on the node's clock
(``bridge_core.DeviceClock``: 10 ms apart as the firmware samples, never later than the arrival),
because controllers difference them.
"""
from __future__ import annotations

import collections
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from iajr_msgs.msg import ContactState, EncoderReading, PwmCommand, RawSensors
from rclpy.node import Node
from rclpy.time import Time as RosTime
from sensor_msgs.msg import Joy, Range

from iajr_sim.params import ParameterError
from iajr_sim.ros_interface import (TOPIC_CONTACT, TOPIC_DIAGNOSTICS, TOPIC_ENCODER,
                                    TOPIC_IR_RANGE, TOPIC_PWM_CMD, TOPIC_RAW_SENSORS, TOPIC_RC,
                                    command_qos, declare_and_get, declare_robot_config,
                                    diagnostic_status, make_executor, raw_sensors_message, run_node,
                                    sensor_messages, sensor_qos, state_qos)
from iajr_sim.sensor_frame import SensorDecoder

from .bridge_core import BridgeCore
from .link import LinkConfig, LinkConfigError, LinkListener, SerialLink, health
from .protocol import DEFAULT_BAUD, FAULT_STOPS_MOTOR, Fault, FaultFlag, Hello, Nack
from .rc_mapping import RcMapping, RcMappingError

__all__ = ["BridgeNode", "main", "NODE_NAME"]

NODE_NAME = "bridge_node"
P = "bridge_node."          # parameter prefix (the bridge_node: section of config/<robot>.yaml)
SENSOR_RATE_HZ = 100.0      # the firmware's SENSOR rate (docs/protocol.md)


class BridgeNode(Node, LinkListener):
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        cfg = declare_robot_config(self)
        g = self._declare_settings(cfg)
        self.cfg = cfg
        self.counts_per_rev = cfg.sensors.encoder.counts_per_rev
        self.ir_min = cfg.sensors.ir.min_range
        self.ir_max = cfg.sensors.ir.max_range
        rc_every = max(1, round(SENSOR_RATE_HZ / g["rc.rate_hz"]))
        self.core = BridgeCore(SensorDecoder.from_config(cfg), g["rc"], rc_every)
        self.pub_raw = self.create_publisher(RawSensors, TOPIC_RAW_SENSORS, sensor_qos())
        self.pub_encoder = self.create_publisher(EncoderReading, TOPIC_ENCODER, sensor_qos())
        self.pub_range = self.create_publisher(Range, TOPIC_IR_RANGE, sensor_qos())
        self.pub_contact = self.create_publisher(ContactState, TOPIC_CONTACT, sensor_qos())
        self.pub_rc = self.create_publisher(Joy, TOPIC_RC, sensor_qos())
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, state_qos())
        self.sub_pwm = self.create_subscription(PwmCommand, TOPIC_PWM_CMD, self._on_pwm,
                                                command_qos())
        self.published_frames = 0
        self.published_rc = 0
        #: [ns] read-to-published latency of recent frames (bench/bench_bridge.py)
        self.latency_ns = collections.deque(maxlen=20000)
        self._rc_lost = None
        self._diag_prev = None
        self._stopped = False
        self.link = SerialLink(g["link"], listener=self, logger=self.get_logger())
        self.diag_timer = self.create_timer(g["diagnostics_period"], self._publish_diagnostics)
        self.link.start()
        self.get_logger().info(
            f"bridge for the {cfg.robot} robot on {g['link'].port} at {g['link'].baud} baud "
            f"({self.counts_per_rev} counts/rev, IR {self.ir_min:g}-{self.ir_max:g} m)")

    # ------------------------------------------------------------------ parameters
    def _declare_settings(self, cfg):
        d = lambda name, t, default, desc: declare_and_get(  # noqa: E731
            self, P + name, t, default, desc, read_only=True)
        port = d("port", "string", "/dev/ttyACM0",
                 "serial device of the Due's programming port (or the emulated Due's link)")
        baud = d("baud", "integer", DEFAULT_BAUD,
                 "baud rate (250000; never 1200, which erases the Due)")
        exclusive = d("exclusive", "bool", True, "lock the port against a second opener")
        reconnect = d("reconnect_period", "double", 0.2, "[s] retry opening the port this often")
        stale = d("stale_timeout", "double", 0.25,
                  "[s] no SENSOR frame this long while linked: handshake again")
        diag = d("diagnostics_period", "double", 1.0, "[s] /diagnostics period")
        rc_rate = d("rc.rate_hz", "double", 50.0, "[Hz] iajr/rc publishing rate (<= 100)")
        rc_kw = dict(
            enable_channel=d("rc.enable_channel", "integer", 5,
                             "receiver channel (1-6) of the enable switch -> Joy buttons[0]"),
            speed_channel=d("rc.speed_channel", "integer", 3,
                            "receiver channel of the speed stick -> Joy axes[0]"),
            gain_channel=d("rc.gain_channel", "integer", 6,
                           "receiver channel of the gain knob -> Joy axes[1]"),
            min_us=d("rc.min_us", "double", 1000.0, "[us] pulse width mapped to axis -1"),
            max_us=d("rc.max_us", "double", 2000.0, "[us] pulse width mapped to axis +1"),
            switch_threshold_us=d("rc.switch_threshold_us", "double", 1500.0,
                                  "[us] a switch channel above this is pressed (button 1)"))
        inverted = [rc_kw[k] for k, flag in (
            ("speed_channel", d("rc.invert_speed", "bool", False, "mirror the speed axis")),
            ("gain_channel", d("rc.invert_gain", "bool", False, "mirror the gain axis")),
            ("enable_channel", d("rc.invert_enable", "bool", False,
                                 "enable while the switch is low"))) if flag]
        try:
            rc = RcMapping(inverted=tuple(inverted), **rc_kw)
        except RcMappingError as exc:
            raise ParameterError(f"parameter '{P}rc.{exc.name}': {exc}", P + "rc." + exc.name) \
                from None
        try:
            link = LinkConfig(port=port, baud=baud, exclusive=exclusive,
                              reconnect_period_s=reconnect, stale_timeout_s=stale,
                              expected_counts_per_rev=cfg.sensors.encoder.counts_per_rev)
        except LinkConfigError as exc:
            names = {"reconnect_period_s": "reconnect_period", "stale_timeout_s": "stale_timeout"}
            name = P + names.get(exc.name, exc.name)
            raise ParameterError(f"parameter '{name}': {exc}", name) from None
        for name, v in (("diagnostics_period", diag), ("rc.rate_hz", rc_rate)):
            if not v > 0:
                raise ParameterError(f"parameter '{P}{name}': must be > 0, got {v}", P + name)
        if rc_rate > SENSOR_RATE_HZ:
            raise ParameterError(f"parameter '{P}rc.rate_hz': at most {SENSOR_RATE_HZ:g} Hz (the "
                                 f"SENSOR rate), got {rc_rate}", P + "rc.rate_hz")
        return {"link": link, "rc": rc, "rc.rate_hz": rc_rate, "diagnostics_period": diag}

    # ------------------------------------------------------------------ link events
    # (called from the serial thread)
    def on_session(self, hello: Hello, session: int) -> None:
        self.core.new_session()

    def on_sensor(self, frame, device_time_us, seq, rx_ns) -> None:
        # arrival on the node's clock (rx_ns is the link's monotonic clock)
        arrival = self.get_clock().now().nanoseconds - (time.monotonic_ns() - rx_ns)
        p = self.core.process(frame, device_time_us, seq, self.link.last_command_refused,
                              arrival)
        stamp = RosTime(nanoseconds=p.stamp_ns, clock_type=self.get_clock().clock_type).to_msg()
        enc, rng, con = sensor_messages(p.reading, p.raw, stamp, self.counts_per_rev,
                                        self.ir_min, self.ir_max)
        # the sim node's order: the encoder message closes a frame (controllers run on it)
        self.pub_raw.publish(raw_sensors_message(p.raw, stamp))
        self.pub_range.publish(rng)
        self.pub_contact.publish(con)
        self.pub_encoder.publish(enc)
        self.published_frames += 1
        if p.rc_lost != self._rc_lost:
            if p.rc_lost:
                self.get_logger().warning("RC signal lost: publishing nothing on iajr/rc")
            elif self._rc_lost is not None:
                self.get_logger().info("RC signal back")
            self._rc_lost = p.rc_lost
        if p.joy is not None:
            joy = Joy()
            joy.header.stamp = stamp
            joy.axes = [float(a) for a in p.joy.axes]
            joy.buttons = [int(b) for b in p.joy.buttons]
            self.pub_rc.publish(joy)
            self.published_rc += 1
        self.latency_ns.append(time.monotonic_ns() - rx_ns)

    def on_link_lost(self, reason: str) -> None:
        self._rc_lost = None

    def on_fault(self, fault: Fault) -> None:
        log = self.get_logger()
        text = f"device fault: {fault.describe()}"
        if fault.flags & FaultFlag.CLEARED:
            log.info(text)
        elif fault.code in FAULT_STOPS_MOTOR and fault.flags & FaultFlag.LATCHED:
            log.error(text)
        else:
            log.warning(text)

    def on_nack(self, nack: Nack) -> None:
        self.get_logger().warning(f"the device refused frame seq {nack.seq} (type "
                                  f"0x{nack.type:02x}): {nack.reason_name}",
                                  throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ commands
    def _on_pwm(self, msg) -> None:
        res = self.link.command(msg.duty)
        if res.reason in (None, "not_linked"):
            if res.reason == "not_linked":
                self.get_logger().warning(
                    f"dropping PWM commands: no session with the device "
                    f"({self.link.state.value}); they are not replayed later",
                    throttle_duration_sec=5.0)
            return
        n = self.link.counters["commands_refused"]
        self.get_logger().error(
            f"refused PWM command {msg.duty!r} %: {res.reason.replace('_', ' ')} (limit "
            f"+/-100 %, finite); sent 0 % instead ({n} refused so far)",
            throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        d = self.link.diagnostics()
        level, message = health(d, self._diag_prev)
        self._diag_prev = d
        values = {k: ("n/a" if v is None else v) for k, v in d.items()}
        values["published_frames"] = self.published_frames
        values["published_rc"] = self.published_rc
        values["rc_signal"] = {None: "unknown", True: "lost", False: "ok"}[self._rc_lost]
        values["stamp_reanchors"] = self.core.clock.reanchors
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diagnostic_status(f"{self.get_name()}: serial link", self.link.hardware_id,
                                        level, message, values)]
        self.pub_diag.publish(arr)

    # ------------------------------------------------------------------ shutdown
    def safe_stop(self) -> None:
        """0 % to the device, then close the port (called while the context is alive)."""
        if not self._stopped:
            self._stopped = True
            self.link.stop(send_zero=True)

    def destroy_node(self):
        self.safe_stop()
        return super().destroy_node()


def main(args=None):
    # the nodes' common executor (EventsExecutor unless IAJR_EXECUTOR says otherwise)
    return run_node(BridgeNode, NODE_NAME, args, executor_factory=make_executor)


if __name__ == "__main__":
    sys.exit(main())
