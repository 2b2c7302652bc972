#!/usr/bin/env python3
"""Benchmark of the serial protocol codec (issue 6): Python encode and decode throughput in
frames per second, and the link budget - bytes per second used at the design rates (100 Hz
SENSOR frames and PWM commands, 10 Hz heartbeats) against the capacity at the chosen baud.

    python bench/bench_codec.py [--seconds 1.0] [--json out.json]

Runs single-threaded for about 4 x --seconds; no ROS.
"""
import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / "iajr_hw_bridge"))

from iajr_hw_bridge import protocol as p  # noqa: E402
from benchlib import rate as _rate  # noqa: E402


def rate(fn, seconds):
    return _rate(fn, seconds, check_every=200)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    ap.add_argument("--json", help="also write the results to this file")
    args = ap.parse_args()

    sensor = p.SensorFrame(t_us=123456789, count=1234, revolutions=-3, ir_adc=2048,
                           battery_mv=12100, rc_us=(1500, 1500, 1000, 1500, 2000, 1000),
                           duty_cp=-2500, last_cmd_seq=77, flags=0x1B)
    pwm = p.pwm_command(37.25)
    enc = p.FrameEncoder()
    sensor_wire = enc.encode(sensor)
    pwm_wire = enc.encode(pwm)
    batch = sensor_wire * 100  # one second of sensor traffic

    res = {}
    res["encode_sensor_fps"] = rate(lambda: enc.encode(sensor), args.seconds)
    res["encode_pwm_fps"] = rate(lambda: enc.encode(p.pwm_command(37.25)), args.seconds)
    dec = p.FrameDecoder()
    res["decode_sensor_fps_single"] = rate(lambda: dec.feed(sensor_wire), args.seconds)
    dec2 = p.FrameDecoder()
    res["decode_sensor_fps_batched"] = 100 * rate(lambda: dec2.feed(batch), args.seconds)

    hb = len(enc.encode(p.Heartbeat()))
    baud = p.DEFAULT_BAUD
    capacity = baud / 10.0  # 8N1: 10 bits per byte
    down = len(sensor_wire) * 100 + hb * 10
    up = len(pwm_wire) * 100 + hb * 10
    res.update({
        "baud": baud, "capacity_bytes_per_s": capacity,
        "sensor_frame_bytes": len(sensor_wire), "pwm_frame_bytes": len(pwm_wire),
        "heartbeat_frame_bytes": hb,
        "device_to_host_bytes_per_s": down, "host_to_device_bytes_per_s": up,
        "device_to_host_load": down / capacity, "host_to_device_load": up / capacity,
        "sensor_frame_line_time_ms": len(sensor_wire) * 10 / baud * 1e3,
        "load_at_115200_device_to_host": down / 11520.0,
        "python_decode_cpu_at_100hz": 100 / res["decode_sensor_fps_single"],
    })

    print(f"Python codec ({sys.version.split()[0]}):")
    print(f"  encode SENSOR          {res['encode_sensor_fps']:>10,.0f} frames/s")
    print(f"  encode PWM (validated) {res['encode_pwm_fps']:>10,.0f} frames/s")
    print(f"  decode SENSOR, 1/feed  {res['decode_sensor_fps_single']:>10,.0f} frames/s")
    print(f"  decode SENSOR, batched {res['decode_sensor_fps_batched']:>10,.0f} frames/s")
    print(f"  CPU for decoding 100 frames/s: {100 * res['python_decode_cpu_at_100hz']:.2f} %")
    print(f"Link at {baud} baud 8N1 ({capacity:,.0f} B/s):")
    print(f"  device -> host  {down:>5} B/s ({100 * res['device_to_host_load']:.1f} %): "
          f"SENSOR {len(sensor_wire)} B x 100/s + heartbeat echo {hb} B x 10/s")
    print(f"  host -> device  {up:>5} B/s ({100 * res['host_to_device_load']:.1f} %): "
          f"PWM {len(pwm_wire)} B x 100/s + HEARTBEAT {hb} B x 10/s")
    print(f"  one SENSOR frame on the line: {res['sensor_frame_line_time_ms']:.2f} ms; "
          f"at 115200 baud the downlink would be {100 * res['load_at_115200_device_to_host']:.1f} %")
    try:
        from iajr_hw_bridge.firmware_core import FirmwareCore
        core = FirmwareCore()
        s = p.HostSession()
        core.feed(s.start(0))
        core.advance(1000, 1000)
        t0 = time.perf_counter()
        sim_s = 0.0
        while time.perf_counter() - t0 < args.seconds:
            core.feed(s.command(10.0) + s.poll(int(sim_s * 1e6)))
            core.advance(10_000, 1000)          # 10 ms of loop() at 1 kHz
            s.receive(core.read(), int(sim_s * 1e6))
            sim_s += 0.01
        res["firmware_core_realtime_factor"] = sim_s / (time.perf_counter() - t0)
        print(f"Firmware core, host build via ctypes, loop() at 1 kHz with 100 Hz traffic: "
              f"{res['firmware_core_realtime_factor']:,.0f} x real time")
    except Exception as e:  # the library needs make + g++
        print(f"(firmware core speed not measured: {e})")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
