"""The sim node on wall-clock time (``sim_node.sim_time: false``, what ``ros2 run`` gives by
default): its sensor-clock thread publishes frames on the 10 ms schedule whatever the executor
is doing, a command answering frame k takes effect from frame k's time (the physics of the next
period is computed as soon as it arrives), a reset keeps the schedule, and ``destroy_node``
stops the thread.  In process, one executor spun by the test, as in test_graph.py."""
import time

import pytest

from graph_harness import make_executor, new_context, ros_args

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

pytestmark = pytest.mark.ros


def _answer(k: int) -> float:
    """The duty [%] the test controller answers frame k with: changes every frame."""
    return 10.0 + 5.0 * (k % 5)


@pytest.fixture
def rt_graph():
    from iajr_sim.sim_node import SimNode
    from iajr_msgs.msg import EncoderReading, PwmCommand, RawSensors
    from iajr_sim.ros_interface import command_qos, sensor_qos
    ctx = new_context()
    nodes = []
    ex = None
    try:
        sim = SimNode(context=ctx, cli_args=ros_args('basketball', {}))
        nodes.append(sim)
        ctl = Node('test_controller', context=ctx)
        nodes.append(ctl)
        raw = []                     # (stamp [ns], seq, duty_applied)
        answered = {}                # frame stamp [ns] -> duty answered
        t0 = []
        pub = ctl.create_publisher(PwmCommand, 'iajr/pwm_cmd', command_qos())

        def on_encoder(m):
            ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            if not t0:
                t0.append(ns)
            k = round((ns - t0[0]) / 10_000_000)
            cmd = PwmCommand()
            cmd.header.stamp = m.header.stamp
            cmd.duty = _answer(k)
            answered[ns] = cmd.duty
            pub.publish(cmd)

        ctl.create_subscription(EncoderReading, 'iajr/encoder', on_encoder, sensor_qos())
        ctl.create_subscription(
            RawSensors, 'iajr/raw_sensors',
            lambda m: raw.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                                  m.seq, m.duty_applied)),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
        ex = make_executor(ctx)
        for n in nodes:
            ex.add_node(n)

        def spin(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
        yield sim, ctl, ex, spin, raw, answered, t0
    finally:
        if ex is not None:
            ex.shutdown()
        for n in nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001 - a test may have destroyed it already
                pass
        rclpy.try_shutdown(context=ctx)


def test_frames_keep_the_10_ms_schedule_and_answers_act_from_their_frame(rt_graph):
    sim, ctl, ex, spin, raw, answered, t0 = rt_graph
    spin(0.5)                                # discovery, first frames
    n0 = len(raw)
    w0 = time.monotonic()
    spin(2.0)
    rate = (len(raw) - n0) / (time.monotonic() - w0)
    assert 90.0 < rate < 110.0, rate
    stamps = [r[0] for r in raw]
    steps = {b - a for a, b in zip(stamps, stamps[1:])}
    assert sim.n_overruns == 0 and steps == {10_000_000}, sorted(steps)
    assert all((b[1] - a[1]) % 65536 == 1 for a, b in zip(raw, raw[1:]))   # no frame lost
    # frame j shows the duty that answered frame j-1 (held from j-1's time on) -- unless that
    # answer came too late for its period, then the one before it is still held
    ok = late = 0
    for (s_prev, _, _), (s, _, duty) in zip(raw, raw[1:]):
        want = answered.get(s_prev)
        if want is None:
            continue
        if duty == want:
            ok += 1
        else:
            late += 1
    assert ok > 150 and late <= 0.1 * (ok + late), (ok, late)
    assert 10.0 <= min(r[2] for r in raw[n0:]) and max(r[2] for r in raw[n0:]) <= 30.0
    assert sim.n_commands >= ok and sim.n_watchdog_trips == 0


def test_reset_keeps_the_schedule_and_destroy_stops_the_clock(rt_graph):
    from std_srvs.srv import Trigger
    sim, ctl, ex, spin, raw, answered, t0 = rt_graph
    spin(0.5)
    cli = ctl.create_client(Trigger, 'sim_node/reset')
    end = time.monotonic() + 5.0
    while not cli.service_is_ready() and time.monotonic() < end:
        spin(0.02)
    fut = cli.call_async(Trigger.Request())
    while not fut.done() and time.monotonic() < end:
        spin(0.02)
    assert fut.done() and fut.result().success and sim.n_resets == 1
    n = len(raw)
    spin(0.5)
    assert len(raw) > n + 30
    stamps = [r[0] for r in raw]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {10_000_000}
    th = sim._clock_thread
    assert th is not None and th.is_alive() and th.name == 'iajr_sim_sensor_clock'
    ex.remove_node(sim)
    sim.destroy_node()
    assert not th.is_alive()
    n = len(raw)
    spin(0.2)
    assert len(raw) == n                    # nothing published after destroy_node
