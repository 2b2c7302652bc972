"""The bridge node in-process with rclpy (a fresh Context per test, DDS discovery off: nothing
outside this process is seen) against the emulated Due over a real pty: the documented topics
with their types, QoS and SI units, PWM commands (refused ones never on the wire), the firmware
watchdog through the whole path, RC -> Joy, /diagnostics
through unplug/replug, safe stop and refused parameters."""
import math
import os
import random
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS 2 environment (source env.sh)")

from bridge_testing import CONFIG, basketball, host_duties, make_due  # noqa: E402,F401

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from iajr_msgs.msg import ContactState, EncoderReading, PwmCommand, RawSensors  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Joy, Range  # noqa: E402

from iajr_hw_bridge.bridge_node import BridgeNode  # noqa: E402
from iajr_sim import ros_interface as ri  # noqa: E402
from iajr_sim.params import ParameterError, load_config  # noqa: E402

pytestmark = pytest.mark.ros

DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(150, 230))


class Graph:
    """One context, the bridge node, a probe node (subscriptions + PWM publisher), an executor."""

    def __init__(self, port, extra=(), config=CONFIG):
        self.ctx = Context()
        old = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"    # in-process only: no cross-talk
        try:
            rclpy.init(context=self.ctx, domain_id=DOMAIN,
                       args=["--ros-args", "--params-file", str(config),
                             "-p", f"bridge_node.port:={port}", *extra])
        finally:
            if old is None:
                os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")
            else:
                os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = old
        self.bridge = None
        self.probe = rclpy.create_node("probe", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.probe)
        self.msgs = {k: [] for k in ("encoder", "range", "contact", "raw", "rc", "diag")}
        for key, typ, topic, qos in (
                ("encoder", EncoderReading, ri.TOPIC_ENCODER, ri.sensor_qos()),
                ("range", Range, ri.TOPIC_IR_RANGE, ri.sensor_qos()),
                ("contact", ContactState, ri.TOPIC_CONTACT, ri.sensor_qos()),
                ("raw", RawSensors, ri.TOPIC_RAW_SENSORS, ri.sensor_qos()),
                ("rc", Joy, ri.TOPIC_RC, ri.sensor_qos()),
                ("diag", DiagnosticArray, ri.TOPIC_DIAGNOSTICS, ri.state_qos())):
            self.probe.create_subscription(
                typ, topic, lambda m, k=key: self.msgs[k].append((time.monotonic(), m)), qos)
        self.pwm = self.probe.create_publisher(PwmCommand, ri.TOPIC_PWM_CMD, ri.command_qos())

    def start_bridge(self):
        self.bridge = BridgeNode(context=self.ctx)
        self.ex.add_node(self.bridge)
        return self.bridge

    def spin_until(self, cond, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.005)
        return bool(cond())

    def spin_for(self, seconds, duty=None):
        """Spin; with ``duty`` publish it at 100 Hz as a controller would."""
        end = time.monotonic() + seconds
        nxt = time.monotonic()
        while time.monotonic() < end:
            if duty is not None and time.monotonic() >= nxt:
                self.pwm.publish(PwmCommand(duty=float(duty)))
                nxt += 0.01
            self.ex.spin_once(timeout_sec=0.002)

    def close(self):
        self.ex.shutdown()
        if self.bridge is not None:
            self.bridge.destroy_node()
        self.probe.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def graph():
    graphs = []

    def make(port, extra=(), start=True, config=CONFIG):
        g = Graph(port, extra, config)
        graphs.append(g)
        if start:
            g.start_bridge()
        return g

    yield make
    for g in graphs:
        g.close()


def diag_status(g):
    return g.msgs["diag"][-1][1].status[0]


def diag_values(status):
    return {kv.key: kv.value for kv in status.values}


def test_publishes_the_documented_topics_with_types_qos_and_units(make_due, graph):
    due = make_due()
    g = graph(due.link)
    assert g.spin_until(lambda: len(g.msgs["encoder"]) >= 80 and g.msgs["diag"], 3.0)
    for topic, typ in ((ri.TOPIC_ENCODER, "iajr_msgs/msg/EncoderReading"),
                       (ri.TOPIC_IR_RANGE, "sensor_msgs/msg/Range"),
                       (ri.TOPIC_CONTACT, "iajr_msgs/msg/ContactState"),
                       (ri.TOPIC_RAW_SENSORS, "iajr_msgs/msg/RawSensors"),
                       (ri.TOPIC_RC, "sensor_msgs/msg/Joy")):
        (info,) = g.probe.get_publishers_info_by_topic("/" + topic)
        assert info.node_name == "bridge_node" and info.topic_type == typ
        assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert info.qos_profile.durability == DurabilityPolicy.VOLATILE
    (info,) = g.probe.get_publishers_info_by_topic(ri.TOPIC_DIAGNOSTICS)
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    subs = [i for i in g.probe.get_subscriptions_info_by_topic("/" + ri.TOPIC_PWM_CMD)
            if i.node_name == "bridge_node"]
    assert subs and subs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert subs[0].qos_profile.history in (HistoryPolicy.KEEP_LAST, HistoryPolicy.UNKNOWN)
    # 100 Hz, stamped at the device's sample times (10 ms apart, not the arrival jitter), never
    # later than received (after the first frames, whose arrival may have been slowed by the
    # start-up); one Range and ContactState per EncoderReading
    stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
              for _, m in g.msgs["encoder"][20:]]
    d = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    assert abs(d[len(d) // 2] - 10_000_000) <= 1_000
    assert d[0] >= 9_000_000 and d[-1] <= 20_001_000          # (best effort: one may be lost)
    assert stamps[-1] <= g.probe.get_clock().now().nanoseconds
    assert abs(len(g.msgs["range"]) - len(g.msgs["encoder"])) <= 2
    # units: the robot rests on its spring
    cfg = basketball()
    gt = due.ground_truth()
    enc = g.msgs["encoder"][-1][1]
    assert enc.header.frame_id == ri.FRAME_SPINNER and enc.counts_per_rev == 4096
    assert enc.angle == pytest.approx(2 * math.pi * (enc.revolutions + enc.count / 4096))
    assert enc.angle == pytest.approx(gt["spinner_angle"], abs=2 * math.pi / 4096 + 1e-9)
    assert enc.index_seen and enc.angular_velocity == pytest.approx(0.0, abs=1e-9)
    rng = g.msgs["range"][-1][1]
    assert rng.radiation_type == Range.INFRARED and rng.header.frame_id == ri.FRAME_IR
    assert (rng.min_range, rng.max_range) == pytest.approx((cfg.sensors.ir.min_range,
                                                            cfg.sensors.ir.max_range))
    assert rng.field_of_view == pytest.approx(ri.IR_FIELD_OF_VIEW)
    assert rng.range == pytest.approx(gt["body_height"], abs=0.001)     # [m], eq 5.1
    con = g.msgs["contact"][-1][1]
    assert con.in_contact is True and con.header.frame_id == ri.FRAME_BODY
    # the raw frame of the same stamps: device time 10 ms apart, eq 5.1 on its IR signal
    raw = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in g.msgs["raw"]}
    key = (enc.header.stamp.sec, enc.header.stamp.nanosec)
    assert key in raw and raw[key].encoder_count == enc.count
    r = raw[(rng.header.stamp.sec, rng.header.stamp.nanosec)]
    assert rng.range == pytest.approx(cfg.sensors.ir.b + cfg.sensors.ir.m / r.ir_adc)
    t_dev = sorted(m.device_time_us for m in raw.values())
    assert {b - a for a, b in zip(t_dev, t_dev[1:])} <= {10_000, 20_000}   # best effort
    assert r.battery_mv == 12600 and list(r.rc_us) == [0] * 6 and not r.command_fault
    assert g.msgs["rc"] == []            # no transmitter: nothing on iajr/rc
    st = diag_status(g)
    assert st.hardware_id == f"iajr-due fw 0.1.0 @ {due.link}"
    assert st.name == "bridge_node: serial link"
    v = diag_values(st)
    assert v["link_state"] == "linked" and v["rc_signal"] == "lost" and v["device"] == "iajr-due"
    for key in ("frames_good", "frames_bad", "seq_drops", "last_seen_age_s", "rtt_ms",
                "battery_v", "device_faults_active", "sessions"):
        assert key in v, key


def test_pwm_commands_drive_the_robot_refused_ones_never_reach_the_wire(make_due, graph):
    due = make_due(record_host_bytes=True)
    trace = []
    due.add_tick_hook(lambda d: trace.append((d.t, d.hw.applied_duty(),
                                              d.core.status().cmd_accepted)))
    g = graph(due.link)
    assert g.spin_until(lambda: g.bridge.link.state.value == "linked", 2.0)
    g.spin_for(1.0, duty=60.0)
    gt = due.ground_truth()
    assert gt["duty_applied"] == 60.0
    enc = g.msgs["encoder"][-1][1]
    assert enc.angular_velocity > 5.0
    assert enc.angular_velocity == pytest.approx(gt["spinner_velocity"], rel=0.15)
    # a NaN from the controller: refused at the bridge, 0 % sent instead, logged + counted
    g.pwm.publish(PwmCommand(duty=math.nan))
    assert g.spin_until(lambda: due.snapshot()["duty_percent"] == 0.0, 0.5)
    assert g.spin_until(lambda: g.msgs["raw"][-1][1].command_fault, 0.5)   # as the sim shows it
    for k, bad in enumerate((1e9, -math.inf), start=2):    # (keep-last-1 QoS: one at a time)
        g.pwm.publish(PwmCommand(duty=bad))
        assert g.spin_until(lambda: g.bridge.link.counters["commands_refused"] == k, 0.5)
    # commands stop: the firmware's watchdog (not the bridge) takes the motor to 0 in 100 ms
    g.spin_for(0.3, duty=25.0)
    g.spin_for(0.25)
    t_last = max(t for (t, _, n), (_, _, n0) in zip(trace[1:], trace) if n > n0)
    assert [u for t, u, _ in trace if t <= t_last][-1] == 25.0
    t_zero = next(t for t, u, _ in trace if t > t_last and u == 0.0)
    assert t_zero - t_last <= 0.1 + 1e-3
    duties = host_duties(due.host_bytes)
    assert all(math.isfinite(x) and abs(x) <= 100.0 for x in duties)
    assert due.core.status().cmd_refused == 0


def test_rc_channels_become_joy_at_50_hz_and_nothing_while_lost(make_due, graph):
    due = make_due(rc_us=[1500, 1500, 1750, 1500, 1900, 1250])
    g = graph(due.link)
    assert g.spin_until(lambda: len(g.msgs["rc"]) >= 25, 2.0)
    joy = g.msgs["rc"][-1][1]
    assert list(joy.axes[:2]) == pytest.approx([0.5, -0.5])        # speed ch3, gain ch6
    assert list(joy.axes[2:]) == pytest.approx([0.0, 0.0, 0.5, 0.0, 0.8, -0.5])
    assert list(joy.buttons) == [1, 0, 0, 1, 0, 1, 0]              # enable ch5 (1900 us)
    t = [tr for tr, _ in g.msgs["rc"][-20:]]
    assert (t[-1] - t[0]) / 19 == pytest.approx(0.02, abs=0.004)
    due.set_rc(None)                                              # transmitter off
    assert g.spin_until(lambda: g.bridge._rc_lost is True, 1.0)
    n_rc, n_enc = len(g.msgs["rc"]), len(g.msgs["encoder"])
    g.spin_for(0.3)
    assert len(g.msgs["rc"]) - n_rc <= 1              # at most one already on its way
    assert len(g.msgs["encoder"]) - n_enc >= 20       # sensors keep coming
    due.set_rc([1500, 1500, 1000, 1500, 1000, 2000])
    assert g.spin_until(lambda: len(g.msgs["rc"]) > n_rc + 3, 1.0)
    assert list(g.msgs["rc"][-1][1].axes[:2]) == pytest.approx([-1.0, 1.0])
    assert g.msgs["rc"][-1][1].buttons[0] == 0


def test_diagnostics_follow_unplug_and_replug_with_no_stale_data(make_due, graph):
    due = make_due()
    g = graph(due.link, extra=["-p", "bridge_node.diagnostics_period:=0.2"])
    assert g.spin_until(lambda: len(g.msgs["encoder"]) > 20, 2.0)
    g.spin_for(0.2, duty=50.0)
    due.unplug()
    assert g.spin_until(lambda: g.msgs["diag"] and diag_values(diag_status(g))["link_state"]
                        == "disconnected", 1.5)
    st = diag_status(g)
    assert st.level == b"\x02" and "not connected" in st.message
    n = len(g.msgs["encoder"])
    g.spin_for(0.5, duty=50.0)                  # the controller keeps talking: dropped
    assert len(g.msgs["encoder"]) <= n + 1      # (one may have been in flight)
    n = len(g.msgs["encoder"])
    t_plug = time.monotonic()
    due.replug()
    assert g.spin_until(lambda: len(g.msgs["encoder"]) > n, 1.0)
    assert g.msgs["encoder"][n][0] - t_plug < 1.0
    first = g.msgs["encoder"][n][1]
    # the rebooted board: counts relative to power-up, no index yet, velocity restarted
    assert first.angular_velocity == 0.0
    assert g.spin_until(lambda: diag_values(diag_status(g)).get("sessions") == "2", 1.0)
    v = diag_values(diag_status(g))
    assert v["link_state"] == "linked" and v["disconnects"] == "1"
    assert int(v["commands_dropped_not_linked"]) >= 20
    assert due.snapshot()["duty_percent"] == 0.0      # nothing replayed


def test_safe_stop_sends_zero_before_closing(make_due, graph):
    due = make_due()
    g = graph(due.link)
    assert g.spin_until(lambda: g.bridge.link.state.value == "linked", 2.0)
    g.spin_for(0.2, duty=-30.0)
    assert due.snapshot()["duty_percent"] == -30.0
    g.bridge.safe_stop()
    assert due.snapshot()["duty_percent"] == 0.0 or g.spin_until(
        lambda: due.snapshot()["duty_percent"] == 0.0, 0.05)
    assert g.bridge.link.state.value == "stopped"


@pytest.mark.parametrize("override, name", [
    ("bridge_node.baud:=1200", "bridge_node.baud"),
    ("bridge_node.rc.speed_channel:=9", "bridge_node.rc.speed_channel"),
    ("bridge_node.rc.max_us:=900.0", "bridge_node.rc.max_us"),
    ("bridge_node.reconnect_period:=0.0", "bridge_node.reconnect_period"),
    ("bridge_node.rc.rate_hz:=200.0", "bridge_node.rc.rate_hz"),
    ("bridge_node.stale_timeout:=1", "bridge_node.stale_timeout"),
])
def test_bad_parameters_are_refused_naming_the_parameter(graph, override, name, tmp_path):
    g = graph(str(tmp_path / "none"), extra=["-p", override], start=False)
    with pytest.raises(ParameterError) as e:
        g.start_bridge()
    assert name in str(e.value)


@pytest.mark.parametrize("robot", ["fixed_pivot", "tapping"])
def test_the_other_robots_run_over_the_bridge_too(make_due, graph, robot):
    config = CONFIG.parent / f"{robot}.yaml"
    cfg = load_config(config)
    due = make_due(cfg)
    g = graph(due.link, config=config)
    assert g.spin_until(lambda: len(g.msgs["encoder"]) >= 10, 2.0)
    g.spin_for(0.3, duty=40.0)
    assert due.ground_truth()["spinner_velocity"] > 1.0
    rng = g.msgs["range"][-1][1]
    assert (rng.min_range, rng.max_range) == pytest.approx((cfg.sensors.ir.min_range,
                                                            cfg.sensors.ir.max_range))
    assert g.msgs["encoder"][-1][1].angular_velocity > 1.0
