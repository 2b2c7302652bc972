#!/usr/bin/env python3
"""Benchmark of the iajr_sim physics core (issue 3).  Prints numbers; asserts nothing.

Targets on the 2-core reference machine:
  * one basketball robot, 20 s simulated, PWM updated at 100 Hz: >= 200x real time (<= 0.1 s);
  * BatchSimulator, 128 basketball robots x 20 s (PWM at 100 Hz): < 5 s.

Usage:  PYTHONPATH=src/iajr_sim python bench/bench_sim.py [--extras]
The PWM comes from a sampled speed controller (thesis eq 3.16 form, lambda = 10, omega_d
sweeping 14 -> 26 rad/s) evaluated on the true state every 10 ms and held in between, so the
robot hops and the event logic is exercised.
"""
import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'src', 'iajr_sim'))

from iajr_sim.params import default_config            # noqa: E402
from iajr_sim.sensors import SimulatedHardware        # noqa: E402
from iajr_sim.simulator import BatchSimulator, Simulator   # noqa: E402

T_SIM = 20.0
DT = 0.01


def _gains(cfg):
    a2 = cfg.motor.a2
    a3 = cfg.spinner.m_p * cfg.spinner.l_p * cfg.g / (cfg.motor.C1 * cfg.motor.C2)
    return a2, a3


def omega_d(t):
    return 14.0 + 12.0 * min(t / T_SIM, 1.0)


def single(cfg, repeats=3):
    a2, a3 = _gains(cfg)
    i_th, i_w = {'basketball': (1, 3), 'tapping': (2, 5), 'fixed_pivot': (0, 1)}[cfg.robot]
    best = math.inf
    for _ in range(repeats):
        sim = Simulator(cfg)
        n = int(round(T_SIM / DT))
        t0 = time.perf_counter()
        for k in range(n):
            x = sim.x
            wd = omega_d(k * DT)
            u = a2 * wd + a3 * math.sin(x[i_th]) + 10.0 * (wd - x[i_w])
            sim.step(DT, u)
        best = min(best, time.perf_counter() - t0)
    return best, sim


def batch(cfg, n_robots=128):
    ks = np.linspace(900.0, 1500.0, n_robots)
    cfgs = [cfg.replace(**{'body.k': float(k)}) for k in ks]
    a2, a3 = _gains(cfg)
    b = BatchSimulator(cfgs)
    n = int(round(T_SIM / DT))
    t0 = time.perf_counter()
    for k in range(n):
        X = b.x
        wd = omega_d(k * DT)
        u = a2 * wd + a3 * np.sin(X[:, 1]) + 10.0 * (wd - X[:, 3])
        b.step(DT, u)
    return time.perf_counter() - t0, b


def stiff_continuous(cfg, T=2.0):
    a2, a3 = _gains(cfg)

    def u(t, x, mode):
        return a2 * 17.4 + a3 * math.sin(x[1]) + 280.0 * (17.4 - x[3])
    sim = Simulator(cfg)
    t0 = time.perf_counter()
    sim.step(T, u)
    return time.perf_counter() - t0, sim


def hardware(cfg):
    hw = SimulatedHardware(cfg)
    a2, a3 = _gains(cfg)
    t0 = time.perf_counter()
    hw.run(T_SIM, controller=lambda f: a2 * 20.0)
    return time.perf_counter() - t0, hw


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--extras', action='store_true',
                    help='also time the tapping robot, SimulatedHardware and a stiff '
                         'continuous-time loop')
    args = ap.parse_args()
    bb = default_config('basketball')
    wall, sim = single(bb)
    print(f'single basketball, {T_SIM:.0f} s at 100 Hz PWM: {wall * 1e3:.1f} ms wall '
          f'(best of 3) = {T_SIM / wall:.0f}x real time; {len(sim.events)} events, '
          f'max_step {sim.max_step * 1e3:.1f} ms   [target >= 200x]')
    wall, b = batch(bb)
    print(f'batch 128 basketball x {T_SIM:.0f} s at 100 Hz PWM: {wall:.2f} s wall; '
          f'{len(b.events)} events   [target < 5 s]')
    if args.extras:
        wall, sim = single(default_config('tapping'), repeats=1)
        print(f'single tapping, {T_SIM:.0f} s: {wall:.2f} s wall = {T_SIM / wall:.0f}x real time; '
              f'{len(sim.events)} events (max_step {sim.max_step * 1e3:.1f} ms)')
        wall, hw = hardware(bb)
        print(f'SimulatedHardware basketball, {T_SIM:.0f} s of 100 Hz frames: {wall:.2f} s wall '
              f'= {T_SIM / wall:.0f}x real time')
        wall, sim = stiff_continuous(bb)
        print(f'continuous lambda=280 loop (lambda* ~ 1.3e4 1/s), 2 s: {wall:.2f} s wall; '
              f'{sim.n_rhs} rhs evaluations')


if __name__ == '__main__':
    main()
