#!/usr/bin/env python3
"""Benchmark of the hardware bridge (issue 6): latency from a SENSOR frame read off the port to
its messages published (p50/p99), and from the sample (the header stamp: the device's sample
time on the host clock, anchored on the fastest arrivals) to a subscriber in another node; the
heartbeat round trip through the pty; the per-frame cost of the ROS-free pipeline (decode ->
RawSensorFrame -> SensorDecoder -> RC mapping) and with the message construction; the emulated
Due's tick cost.

    source env.sh && python bench/bench_bridge.py [--seconds 5] [--json out.json]

Runs the emulated Due (firmware core, real time) as its own process, as a board would be, and
the bridge node in this process with a probe node subscribing to iajr/encoder (ROS discovery
off: in-process only) and PWM commands at 100 Hz. About --seconds + 4 s, two processes.
``--in-process`` runs the emulator in this process too (GIL shared: higher latency).
"""
import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

from benchlib import pct, rate

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("iajr_hw_bridge", "iajr_sim"):
    try:
        __import__(pkg)
    except ImportError:
        sys.path.insert(0, str(ROOT / "src" / pkg))


def pipeline(seconds):
    """Frames per second of the bridge's per-frame work without I/O."""
    from iajr_hw_bridge import protocol as p
    from iajr_hw_bridge.bridge_core import BridgeCore
    from iajr_hw_bridge.rc_mapping import RcMapping
    from iajr_sim.params import load_config
    from iajr_sim.sensor_frame import SensorDecoder
    cfg = load_config(ROOT / "config" / "basketball.yaml")
    enc = p.FrameEncoder()
    wires = [enc.encode(p.SensorFrame(t_us=10_000 * k, count=(37 * k) % 4096, revolutions=k // 50,
                                      ir_adc=1300 + k % 7, battery_mv=12600,
                                      rc_us=(1500, 1500, 1200, 1500, 1900, 1700),
                                      flags=int(p.SensorFlag.INDEX_SEEN)))
             for k in range(1000)]
    s = p.HostSession()
    s.start(0)
    s.linked = True
    core = BridgeCore(SensorDecoder.from_config(cfg), RcMapping(), 2)
    it = iter(range(10 ** 12))

    def one():
        k = next(it)
        frames, _ = s.receive(wires[k % 1000], k * 10_000)
        for f in frames:
            core.process(f.message, s.device_time.update(f.message.t_us), f.seq)
    res = {"pipeline_fps": rate(one, seconds)}
    try:
        from iajr_sim.ros_interface import raw_sensors_message, sensor_messages
        from builtin_interfaces.msg import Time
    except ImportError:
        return res
    stamp = Time()

    def with_msgs():
        k = next(it)
        frames, _ = s.receive(wires[k % 1000], k * 10_000)
        for f in frames:
            q = core.process(f.message, s.device_time.update(f.message.t_us), f.seq)
            sensor_messages(q.reading, q.raw, stamp, 4096, 0.04, 0.30)
            raw_sensors_message(q.raw, stamp)
    res["pipeline_with_messages_fps"] = rate(with_msgs, seconds)
    # the same, one frame every 10 ms as on the line (an idle CPU in between: caches and the
    # VM's vCPU go cold, which is what the live numbers below see)
    costs = []
    for _ in range(100):
        time.sleep(0.01)
        t0 = time.perf_counter()
        with_msgs()
        costs.append((time.perf_counter() - t0) * 1e6)
    res["pipeline_with_messages_paced_us_p50"] = pct(costs, 50)
    res["pipeline_with_messages_paced_us_p99"] = pct(costs, 99)
    return res


def live(seconds, in_process=False):
    import signal
    import subprocess
    import tempfile
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from iajr_msgs.msg import EncoderReading
    from iajr_hw_bridge.bridge_node import BridgeNode
    from iajr_hw_bridge.emulated_due import EmulatedDue
    from iajr_sim import ros_interface as ri
    from iajr_sim.params import load_config

    cfg = load_config(ROOT / "config" / "basketball.yaml")
    link = os.path.join(tempfile.mkdtemp(prefix="iajr_bench_"), "due")
    rc = [1500, 1500, 1200, 1500, 1900, 1700]
    tick_cost = []
    last = [time.perf_counter()]

    def hook(d):                                    # wall time between ticks' ends
        now = time.perf_counter()
        tick_cost.append(now - last[0])
        last[0] = now
    due = proc = None
    if in_process:
        due = EmulatedDue(cfg, link=link, rc_us=rc)
        due.start()
    else:
        proc = subprocess.Popen(
            [sys.executable, "-m", "iajr_hw_bridge.emulated_due", "--config",
             str(ROOT / "config" / "basketball.yaml"), "--link", link, "--status-period", "0",
             "--rc", ",".join(map(str, rc))], stdout=subprocess.PIPE, text=True,
            start_new_session=True)
        proc.stdout.readline()                     # "emulated Due ready on ..."
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args", "--params-file",
                                  str(ROOT / "config" / "basketball.yaml"),
                                  "-p", f"bridge_node.port:={link}"])
    bridge = BridgeNode(context=ctx)
    probe = rclpy.create_node("bench_probe", context=ctx)
    recv = []

    def on_enc(m):
        recv.append(time.time_ns() - (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec))
    probe.create_subscription(EncoderReading, ri.TOPIC_ENCODER, on_enc, ri.sensor_qos())
    ex = EventsExecutor(context=ctx)
    ex.add_node(bridge)
    ex.add_node(probe)
    t_end = time.monotonic() + 1.0
    while time.monotonic() < t_end:               # warm-up (link, discovery)
        ex.spin_once(timeout_sec=0.01)
    bridge.latency_ns.clear()
    recv.clear()
    cpu0 = time.process_time()
    if due is not None:
        due.add_tick_hook(hook)
    t0 = time.monotonic()
    next_cmd = t0
    while time.monotonic() < t0 + seconds:
        ex.spin_once(timeout_sec=max(0.0, next_cmd - time.monotonic()))
        if time.monotonic() >= next_cmd:           # a controller's 100 Hz commands
            bridge.link.command(10.0)
            next_cmd += 0.01
    wall = time.monotonic() - t0
    cpu = time.process_time() - cpu0
    diag = bridge.link.diagnostics()
    lat = [x / 1e3 for x in bridge.latency_ns]
    sub = [x / 1e3 for x in recv]
    ex.shutdown()
    bridge.destroy_node()
    probe.destroy_node()
    rclpy.try_shutdown(context=ctx)
    if due is not None:
        due.stop()
    else:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(5)
    ticks = [x * 1e6 for x in tick_cost[1:]]
    out = {"emulator": "in this process" if in_process else "own process"}
    out.update({
        "frames": len(lat),
        "read_to_published_us_p50": pct(lat, 50), "read_to_published_us_p99": pct(lat, 99),
        "read_to_published_us_max": max(lat) if lat else float("nan"),
        "sample_to_subscriber_us_p50": pct(sub, 50), "sample_to_subscriber_us_p99": pct(sub, 99),
        "heartbeat_rtt_ms": diag.get("rtt_ms"),
        "frames_bad": diag["frames_bad"], "seq_drops": diag["seq_drops"],
        "sensor_rate_hz": len(lat) / wall,
        "bridge_process_cpu_percent": 100.0 * cpu / wall,
    })
    if ticks:
        out["emulator_tick_period_us_p50"] = pct(ticks, 50)
        out["emulator_tick_period_us_p99"] = pct(ticks, 99)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="live measurement time")
    ap.add_argument("--json", help="also write the results to this file")
    ap.add_argument("--in-process", action="store_true",
                    help="run the emulated Due in this process too")
    args = ap.parse_args()
    res = pipeline(min(1.0, args.seconds))
    res.update(live(args.seconds, args.in_process))
    w = max(len(k) for k in res)
    for k, v in res.items():
        print(f"{k:<{w}}  {v:.4g}" if isinstance(v, float) else f"{k:<{w}}  {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
