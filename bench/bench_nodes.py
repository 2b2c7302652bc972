#!/usr/bin/env python3
"""Benchmark of the node graph (issue 5).  Prints numbers; asserts nothing.

Two processes in real time, started with ``ros2 run`` exactly as users do: ``sim_node``
(basketball, real time: its sensor-clock thread publishes at 100 Hz) and ``control_node`` (identify mode on the clamped frame,
so it computes and publishes a real command every frame), plus an observer process (this
script) subscribing to ``iajr/encoder`` and ``iajr/pwm_cmd``.  Measured, per executor
(``IAJR_EXECUTOR=events`` -- rclpy's EventsExecutor -- and ``single`` --
SingleThreadedExecutor):

* **sensor-to-command latency**, encoder published -> PWM published, two ways:
  (a) at the observer: receipt of the PWM command minus receipt of the encoder message it
  answers (matched by stamp; the two hops to the observer cancel to first order);
  (b) at the sim node (its /diagnostics): encoder publish -> answering command received back,
  a full round trip, an upper bound of (a);
  p50 / p99 over >= 1000 cycles;
* **period jitter** of the 100 Hz sensor topics: |interval - 10 ms|, p99, at the publisher
  (sim /diagnostics) and at the observer;
* **CPU** of each node process (utime + stime from /proc over the measurement window), in %
  of one core.  The nodes build ground truth, raw frames and controller state only while
  someone subscribes; the third column (``+watched``) subscribes to those too.


Targets: p99 latency <= 2 ms, p99 period error <= 0.5 ms, each node <= 15 % of one core.
A third table gives the in-process lock-step speed on simulated time (frames per second of
wall time, sim + control on one executor) for both executors.

Usage:  source env.sh && python bench/bench_nodes.py [--seconds 15] [--executors events,single]
Writes out/bench/bench_nodes.json.  Run on a quiet machine: other load shows up directly in
the jitter and latency tails.  The bench also measures the timer floor before and after (how late
a plain ``time.sleep`` to 10 ms deadlines wakes up): on a noisy virtual machine it alone can
exceed the 0.5 ms target, and no node can be steadier than it.
"""
import argparse
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from benchlib import pct, sleep_lateness

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
CONFIG = os.path.join(ROOT, 'config', 'basketball.yaml')
TICK = os.sysconf('SC_CLK_TCK')


def _children(pid):
    out = []
    try:
        for tid in os.listdir(f'/proc/{pid}/task'):
            with open(f'/proc/{pid}/task/{tid}/children') as fh:
                out += [int(x) for x in fh.read().split()]
    except OSError:
        pass
    return out


def _cpu_ticks(pid):
    with open(f'/proc/{pid}/stat') as fh:
        f = fh.read().rsplit(')', 1)[1].split()
    return int(f[11]) + int(f[12])          # utime, stime (fields 14, 15)


def _node_pid(ros2_run_pid, timeout=10.0):
    """The node process started by ``ros2 run`` (its child)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ch = _children(ros2_run_pid)
        if ch:
            return ch[0]
        time.sleep(0.05)
    return ros2_run_pid                      # ros2 run exec'd the node itself


def _start(cmd, env):
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env, start_new_session=True)


def _stop(p):
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGINT)
            p.wait(5)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def two_process(executor, seconds, warmup=3.0, watch=False):
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from iajr_msgs.msg import EncoderReading, PwmCommand
    from iajr_sim.ros_interface import command_qos, sensor_qos

    env = dict(os.environ, IAJR_EXECUTOR=executor)
    sim = _start(['ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file', CONFIG,
                  '-p', 'sim_node.clamp_frame:=true'], env)
    ctl = _start(['ros2', 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file',
                  CONFIG, '-p', 'control_node.mode:=identify', '-p',
                  'control_node.rc.required:=false'], env)
    try:
        rclpy.init()
        node = Node('bench_observer')
        enc_rx, pwm_rx, diag = {}, {}, {}
        lock = threading.Lock()

        def on_enc(m):
            t = time.perf_counter()
            with lock:
                enc_rx[(m.header.stamp.sec, m.header.stamp.nanosec)] = t

        def on_pwm(m):
            t = time.perf_counter()
            with lock:
                pwm_rx[(m.header.stamp.sec, m.header.stamp.nanosec)] = t

        def on_diag(m):
            for s in m.status:
                diag[s.name] = {kv.key: kv.value for kv in s.values}
        node.create_subscription(EncoderReading, 'iajr/encoder', on_enc, sensor_qos())
        node.create_subscription(PwmCommand, 'iajr/pwm_cmd', on_pwm, command_qos())
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        if watch:      # a user watching everything: the nodes build every message
            from iajr_msgs.msg import ControllerState, GroundTruth, RawSensors
            from iajr_sim.ros_interface import state_qos
            node.create_subscription(GroundTruth, 'iajr/ground_truth', lambda m: None,
                                     state_qos())
            node.create_subscription(ControllerState, 'iajr/controller_state',
                                     lambda m: None, state_qos())
            node.create_subscription(RawSensors, 'iajr/raw_sensors', lambda m: None,
                                     sensor_qos())
        from iajr_sim.ros_interface import make_executor
        ex = make_executor()
        ex.add_node(node)
        stop = threading.Event()
        th = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05)
                                              for _ in iter(stop.is_set, True)], daemon=True)
        th.start()
        t_end = time.monotonic() + 20.0
        while time.monotonic() < t_end and (len(enc_rx) < 50 or len(pwm_rx) < 50):
            time.sleep(0.05)
        sim_pid, ctl_pid = _node_pid(sim.pid), _node_pid(ctl.pid)
        time.sleep(warmup)
        with lock:
            enc_rx.clear()
            pwm_rx.clear()
        c0 = {k: _cpu_ticks(p) for k, p in (('sim_node', sim_pid), ('control_node', ctl_pid))}
        w0 = time.monotonic()
        time.sleep(seconds)
        w1 = time.monotonic()
        c1 = {k: _cpu_ticks(p) for k, p in (('sim_node', sim_pid), ('control_node', ctl_pid))}
        with lock:
            enc, pwm = dict(enc_rx), dict(pwm_rx)
        time.sleep(1.2)                        # one more diagnostics message
        stop.set()
        th.join(2)
        d_sim = next((v for k, v in diag.items() if k.startswith('sim_node')), {})
        d_ctl = next((v for k, v in diag.items() if k.startswith('control_node')), {})
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    finally:
        _stop(ctl)
        _stop(sim)
    keys = sorted(k for k in enc if k in pwm)
    lat = [(pwm[k] - enc[k]) * 1e3 for k in keys]
    order = sorted(enc.values())
    err = [abs(b - a - 0.01) * 1e3 for a, b in zip(order, order[1:])]
    span = w1 - w0
    return {
        'executor': executor + ('+watched' if watch else ''), 'seconds': span,
        'cycles': len(keys),
        'frames_observed': len(enc),
        'latency_observer_p50_ms': pct(lat, 50), 'latency_observer_p99_ms': pct(lat, 99),
        'latency_observer_max_ms': max(lat) if lat else float('nan'),
        'round_trip_sim_p50_ms': float(d_sim.get('round_trip_p50_ms', 'nan')),
        'round_trip_sim_p99_ms': float(d_sim.get('round_trip_p99_ms', 'nan')),
        'round_trip_samples': int(d_sim.get('round_trip_samples', 0) or 0),
        'control_compute_p50_ms': float(d_ctl.get('compute_p50_ms', 'nan')),
        'control_compute_p99_ms': float(d_ctl.get('compute_p99_ms', 'nan')),
        'period_error_publisher_p99_ms': float(d_sim.get('period_error_p99_ms', 'nan')),
        'period_error_observer_p50_ms': pct(err, 50),
        'period_error_observer_p99_ms': pct(err, 99),
        'rate_observer_hz': (len(order) - 1) / (order[-1] - order[0]) if len(order) > 2
        else float('nan'),
        'cpu_sim_pct': 100.0 * (c1['sim_node'] - c0['sim_node']) / TICK / span,
        'cpu_control_pct': 100.0 * (c1['control_node'] - c0['control_node']) / TICK / span,
    }


def lockstep_speed(executor, sim_seconds=10.0):
    """In-process sim + control on simulated time: frames per wall second."""
    import rclpy
    from rclpy.context import Context
    from iajr_control.control_node import ControlNode
    from iajr_sim.ros_interface import make_executor
    from iajr_sim.sim_node import SimNode
    ctx = Context()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    args = ['--ros-args', '--params-file', CONFIG]
    sim = SimNode(context=ctx, cli_args=args + ['-p', 'sim_node.sim_time:=true', '-p',
                                                'sim_node.wait_for_controller:=true'])
    ctl = ControlNode(context=ctx, cli_args=args + ['-p', 'use_sim_time:=true', '-p',
                                                    'control_node.mode:=control', '-p',
                                                    'control_node.rc.required:=false'])
    ex = make_executor(context=ctx, kind=executor)
    ex.add_node(sim)
    ex.add_node(ctl)
    while sim.hw.t < 0.5:
        ex.spin_once(timeout_sec=0.1)
    f0, w0 = sim.n_frames, time.perf_counter()
    while sim.hw.t < 0.5 + sim_seconds:
        ex.spin_once(timeout_sec=0.1)
    w = time.perf_counter() - w0
    n = sim.n_frames - f0
    ex.shutdown()
    sim.destroy_node()
    ctl.destroy_node()
    rclpy.shutdown(context=ctx)
    return {'executor': executor, 'frames': n, 'frames_per_s': n / w,
            'real_time_factor': sim_seconds / w}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=15.0,
                    help='measurement window per executor [s] (default 15: 1500 cycles)')
    ap.add_argument('--executors', default='events,single')
    ap.add_argument('--no-lockstep', action='store_true')
    ap.add_argument('--no-watched', action='store_true',
                    help='skip the run with ground truth, raw frames and controller state '
                         'subscribed too')
    a = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(101, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with open('/proc/loadavg') as fh:
        load0 = fh.read().split()[:3]
    base0 = sleep_lateness()
    print(f'[bench] timer floor: a plain sleep to 10 ms deadlines wakes late by p50 {base0[0]:.3f}'
          f' / p99 {base0[1]:.3f} / max {base0[2]:.3f} ms', flush=True)
    rows = []
    runs = [(exe, False) for exe in a.executors.split(',')]
    if not a.no_watched:
        runs.append((a.executors.split(',')[0], True))
    for exe, watch in runs:
        print(f'[bench] two processes, {exe} executor{", all topics watched" if watch else ""}'
              f', {a.seconds:g} s ...', flush=True)
        rows.append(two_process(exe, a.seconds, watch=watch))
    fmt = '{:<32}' + '{:>16}' * len(rows)
    print()
    print(fmt.format('two processes, real time', *[r['executor'] for r in rows]))
    for key, label in [
            ('cycles', 'cycles measured'),
            ('latency_observer_p50_ms', 'enc->PWM latency p50 [ms]'),
            ('latency_observer_p99_ms', 'enc->PWM latency p99 [ms]'),
            ('latency_observer_max_ms', 'enc->PWM latency max [ms]'),
            ('round_trip_sim_p50_ms', 'round trip at sim p50 [ms]'),
            ('round_trip_sim_p99_ms', 'round trip at sim p99 [ms]'),
            ('control_compute_p50_ms', 'control callback p50 [ms]'),
            ('control_compute_p99_ms', 'control callback p99 [ms]'),
            ('period_error_publisher_p99_ms', 'period error pub p99 [ms]'),
            ('period_error_observer_p50_ms', 'period error obs p50 [ms]'),
            ('period_error_observer_p99_ms', 'period error obs p99 [ms]'),
            ('rate_observer_hz', 'encoder rate [Hz]'),
            ('cpu_sim_pct', 'CPU sim_node [% core]'),
            ('cpu_control_pct', 'CPU control_node [% core]')]:
        print(fmt.format(label, *[f'{r[key]:.3f}' if isinstance(r[key], float) else
                                  str(r[key]) for r in rows]))
    ls = []
    if not a.no_lockstep:
        for exe in a.executors.split(','):
            ls.append(lockstep_speed(exe))
        f2 = '{:<32}' + '{:>16}' * len(ls)
        print()
        print(f2.format('in-process lock-step, sim time', *[r['executor'] for r in ls]))
        print(f2.format('frames per wall second', *[f'{r["frames_per_s"]:.0f}' for r in ls]))
        print(f2.format('x real time', *[f'{r["real_time_factor"]:.1f}' for r in ls]))
    with open('/proc/loadavg') as fh:
        load1 = fh.read().split()[:3]
    base1 = sleep_lateness()
    print(f'\nload average before {" ".join(load0)}, after {" ".join(load1)} '
          f'({os.cpu_count()} cores)')
    print(f'timer floor (plain sleep lateness p99) before {base0[1]:.3f} ms, after '
          f'{base1[1]:.3f} ms: period errors and latency tails cannot be better than this')
    os.makedirs(os.path.join(ROOT, 'out', 'bench'), exist_ok=True)
    path = os.path.join(ROOT, 'out', 'bench', 'bench_nodes.json')
    with open(path, 'w') as fh:
        json.dump({'two_process': rows, 'lockstep': ls, 'loadavg_before': load0,
                   'loadavg_after': load1, 'sleep_lateness_ms_before': base0,
                   'sleep_lateness_ms_after': base1}, fh, indent=1)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
