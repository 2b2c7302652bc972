"""Closed loops of one robot: the sampled loop through the simulated hardware (what the node and
the firmware do) and the continuous-time loop (what the thesis simulated).

``run_sampled(cfg, controller, duration)``: every period ``SimulatedHardware.step()`` returns
the ``RawSensorFrame`` (encoder counts, IR ADC counts with its 60 Hz hold, contact switch), the
physics core's ``SensorDecoder`` turns it into SI units, ``Controller.update`` computes the duty
and it is commanded -- at once (``latency = 0``) or at the next frame (``latency`` = one
period: what the controller assumes by default).

``run_continuous(cfg, law, duration)``: ``Simulator.run`` with a callable law or a
``ContinuousController``.

Both return a ``Run`` with the ground truth sampled every period (and the controller's status
for the sampled loop).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from iajr_sim.hardware import SimulatedHardware
from iajr_sim.params import RobotConfig
from iajr_sim.sensor_frame import SensorDecoder
from iajr_sim.simulator import Simulator

from .controller import Controller

__all__ = ['Run', 'run_sampled', 'run_continuous']


@dataclass
class Run:
    """Recorded closed-loop run (arrays over the samples)."""

    robot: str
    t: np.ndarray
    x: np.ndarray                  # (K, n) true state
    contact: np.ndarray            # (K,) bool, true mode
    duty: np.ndarray               # (K,) duty applied [%] (as the thesis counts it)
    extra: Dict[str, np.ndarray] = field(default_factory=dict)
    events: List[Any] = field(default_factory=list)
    info: Dict[str, Any] = field(default_factory=dict)


def run_sampled(cfg: RobotConfig, controller: Controller, duration: float,
                latency: Optional[float] = None, x0=None, seed: Optional[int] = None,
                progress=None, **hw_options) -> Run:
    """Sampled loop at the controller's rate through ``SimulatedHardware``.

    ``latency`` (default: the controller's own ``latency_s``) must be 0 or one period."""
    s = controller.settings
    h = s.period
    lat = s.latency_s if latency is None else float(latency)
    if not (abs(lat) < 1e-12 or abs(lat - h) < 1e-12):
        raise ValueError(f'run_sampled supports latency 0 or one period ({h} s), got {lat}')
    delayed = lat > 0.5 * h
    hw = SimulatedHardware(cfg, rate_hz=s.rate_hz, x0=x0, seed=seed, **hw_options)
    dec = SensorDecoder.from_config(cfg)
    n = int(round(duration / h))
    K = n + 1
    T = np.empty(K)
    X = np.empty((K, hw.model.n))
    C = np.empty(K, dtype=bool)
    D = np.empty(K)
    cols = ('u_unsaturated', 'u_spring_compensator', 'spinner_velocity', 'a2', 'a3', 'a4',
            'mechanical_energy', 'saturated', 'sensors_ok')
    ex = {c: np.empty(K) for c in cols}
    ex['true_energy'] = np.empty(K)
    pending = 0.0

    def rec(i, st):
        T[i] = hw.t
        X[i] = hw.sim.x
        C[i] = hw.sim.mode.endswith('contact')
        D[i] = hw.applied_duty()
        for c in cols:
            ex[c][i] = float(getattr(st, c)) if st is not None else 0.0
        ex['true_energy'][i] = hw.sim.energy()

    def sample(frame):
        nonlocal pending
        if delayed:
            hw.command(pending)       # the command of the previous sample takes effect now
        duty, st = controller.update(dec.decode(frame))
        if delayed:
            pending = duty
        else:
            hw.command(duty)
        return st

    rec(0, sample(hw.frame()))        # first frame at t0 (the controller outputs 0 % on it)
    for i in range(1, K):
        rec(i, sample(hw.step()))
        if progress is not None and i % 100 == 0:
            progress(i / (K - 1))
    return Run(cfg.robot, T, X, C, D, ex, list(hw.sim.events),
               info=dict(form='sampled', rate_hz=s.rate_hz, latency=lat,
                         n_saturated=controller.n_saturated))


def run_continuous(cfg_or_model, law, duration: float, dt: float = 0.01, x0=None,
                   duty_scale: float = 1.0, max_step: float = 5e-3) -> Run:
    """Continuous-time loop: ``Simulator.run`` with ``law`` (callable or ContinuousController),
    recorded every ``dt``.  ``duty_scale`` undoes ``unlimited_config``'s scaling in the record."""
    sim = Simulator(cfg_or_model, x0=x0, max_step=max_step)
    n = int(round(duration / dt))
    K = n + 1
    T = np.empty(K)
    X = np.empty((K, sim.model.n))
    C = np.empty(K, dtype=bool)
    D = np.empty(K)
    E = np.empty(K)
    Z = None
    is_ctl = all(hasattr(law, a) for a in ('n_states', 'initial_state', 'output', 'rate'))
    if is_ctl:
        Z = np.empty((K, int(law.n_states)))
        Z[0] = law.initial_state()

    def rec(i):
        T[i] = sim.t
        X[i] = sim.x
        C[i] = sim.mode.endswith('contact')
        D[i] = sim.duty * duty_scale
        E[i] = sim.energy()
        if Z is not None and i > 0:
            Z[i] = sim.controller_state

    rec(0)
    for i in range(1, K):
        sim.step(dt, law)
        rec(i)
    ex = {'true_energy': E}
    if Z is not None:
        ex['z'] = Z
    return Run(sim.model.robot, T, X, C, D, ex, list(sim.events),
               info=dict(form='continuous', dt=dt))

