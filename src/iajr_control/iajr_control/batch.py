"""Many closed loops at once (parameter sweeps) on ``iajr_sim.simulator.BatchSimulator``.

``run_batch(models, omega_d, lam, duration, form=...)`` runs N robots (same robot type; the
models may differ in parameters or be study variants) with per-robot ``omega_d``/``lam``:

* ``form='continuous'`` -- ``ContinuousLaw.batch`` on the true state (the thesis's set-up);
* ``form='sampled'`` -- the sampled controller at ``rate_hz`` with the duty held in between,
  vectorised: the same law functions as ``controller.Controller`` (feed-forward at the interval's
  mid angle, backward-difference speed, compensator while the switch is open, +/-100 % clip),
  on emulated sensors: ``sensors='hardware'`` quantises the encoder (``counts_per_rev``), holds
  the IR range at its ``refresh_hz`` refreshes (the simulator is stepped to each refresh
  instant), saturates it to ``[min_range, max_range]`` and rounds it through the ADC and eq 5.1
  (noise-free); ``sensors='ideal'`` reads the exact angle and height at the sample instants (to
  isolate the effect of sampling itself).  The contact switch is ``y < S_f`` at the sample.
  ``latency`` is 0 or one period, as ``loops.run_sampled``.

A single robot through ``loops.run_sampled`` (the real ``SimulatedHardware``) and ``run_batch``
with ``sensors='hardware'`` agree (test_control_loops.py), so sweeps can use the batch form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Sequence

import numpy as np

from iajr_sim.params import RobotConfig
from iajr_sim.simulator import BatchSimulator, Simulator, make_model

from . import laws
from .compensators import make_compensator
from .continuous import ContinuousLaw, sensed_height, state_index
from .plant import spinner_plant

__all__ = ['BatchRun', 'run_batch']


@dataclass
class BatchRun:
    t: np.ndarray              # (K,)
    x: np.ndarray              # (K, N, n)
    contact: np.ndarray        # (K, N)
    duty: np.ndarray           # (K, N) duty applied [%] (unscaled)
    saturated: np.ndarray      # (K, N) the command was clipped
    info: Dict[str, Any] = field(default_factory=dict)

    def robot(self, i: int):
        """One robot's record in the shape of ``loops.Run``."""
        from .loops import Run
        return Run(self.info.get('robot', ''), self.t, self.x[:, i, :], self.contact[:, i],
                   self.duty[:, i], {'saturated': self.saturated[:, i]}, [],
                   dict(self.info))


class _Single:
    """``BatchSimulator``'s interface over one ``Simulator`` (much less overhead per step for a
    single robot, e.g. the high-rate sampled loops of the rate search)."""

    def __init__(self, model, **kw):
        self.sim = Simulator(model, **kw)
        self.models = [self.sim.model]
        self.n = self.sim.model.n

    @property
    def t(self):
        return self.sim.t

    @property
    def x(self):
        return self.sim.x[None, :]

    @property
    def modes(self):
        return [self.sim.mode]

    def step(self, dt, u):
        if callable(u):
            f = u
            self.sim.step(dt, lambda t, x, mode: float(np.asarray(
                f(np.array([t]), np.asarray(x)[None, :], np.array([mode])))[0]))
        else:
            self.sim.step(dt, float(np.asarray(u).reshape(-1)[0]))


def _contact_of(model, X):
    """True contact from the state (spring compressed) -- what the switch reads."""
    cfg = model.cfg
    if cfg.robot == 'basketball':
        if getattr(model, 'attached', False):
            return np.ones(X.shape[0], dtype=bool)
        return X[:, 0] < cfg.body.S_f
    if cfg.robot == 'tapping':
        b = cfg.body
        d = b.l_m + b.l_s
        yP = d * np.sin(X[:, 1]) + b.h_m * np.cos(X[:, 1])
        return yP < b.S_f
    return np.zeros(X.shape[0], dtype=bool)


def run_batch(models: Sequence, omega_d, lam, duration: float, form: str = 'continuous',
              compensator: str = 'consistent', law_cfg: Optional[RobotConfig] = None,
              rate_hz: float = 100.0, latency: float = 0.0, sensors: str = 'hardware',
              duty_limit: float = 100.0, duty_scale: float = 1.0, record_dt: float = 0.01,
              estimates=None, progress=None, max_step: Optional[float] = None) -> BatchRun:
    """Run the robots (``RobotConfig``s or models) for ``duration`` seconds (module docstring).

    ``law_cfg``: the configuration the controller is designed with (default: the first model's;
    with ``unlimited_config`` models pass the unscaled one and ``duty_scale``)."""
    models = [make_model(m) for m in models]
    N = len(models)
    m0 = models[0]
    cfg = law_cfg if law_cfg is not None else m0.cfg
    wd = np.broadcast_to(np.asarray(omega_d, dtype=float), (N,)).copy()
    lm = np.broadcast_to(np.asarray(lam, dtype=float), (N,)).copy()
    kw = {} if max_step is None else {'max_step': max_step}
    bs = _Single(models[0], **kw) if N == 1 else BatchSimulator(models, **kw)
    i_th, i_w = state_index(cfg.robot)
    info = dict(form=form, robot=cfg.robot, compensator=compensator, duration=duration,
                rate_hz=rate_hz if form == 'sampled' else math.inf, latency=latency,
                sensors=sensors if form == 'sampled' else 'state', duty_limit=duty_limit)
    if form == 'continuous':
        law = ContinuousLaw(cfg, wd, lm, compensator, estimates=estimates,
                            duty_limit=duty_limit, duty_scale=duty_scale)
        n = int(round(duration / record_dt))
        T = np.empty(n + 1)
        Xs = np.empty((n + 1, N, bs.n))
        Cs = np.empty((n + 1, N), dtype=bool)
        Ds = np.empty((n + 1, N))
        Ss = np.zeros((n + 1, N), dtype=bool)

        def rec(i):
            X = bs.x
            T[i] = bs.t
            Xs[i] = X
            Cs[i] = np.array([mm.endswith('contact') for mm in bs.modes])
            u = law._u(X, Cs[i], wd, lm)
            d, s = laws.saturate(u, duty_limit)
            Ds[i] = d
            Ss[i] = s
        rec(0)
        for i in range(1, n + 1):
            bs.step(record_dt, law.batch)
            rec(i)
            if progress is not None and i % 100 == 0:
                progress(i / n)
        return BatchRun(T, Xs, Cs, Ds, Ss, info)
    if form != 'sampled':
        raise ValueError(f"form must be continuous or sampled, got {form!r}")
    if sensors not in ('hardware', 'ideal'):
        raise ValueError(f"sensors must be hardware or ideal, got {sensors!r}")
    h = 1.0 / rate_hz
    if not (abs(latency) < 1e-12 or abs(latency - h) < 1e-12):
        raise ValueError(f'latency must be 0 or one period ({h} s), got {latency}')
    delayed = latency > 0.5 * h
    plant = spinner_plant(cfg)
    a2, a3, a4 = ((plant.a2, plant.a3, plant.a4) if estimates is None else estimates)
    dth_hat = math.atan2(a4, a3)
    comp = make_compensator(cfg, compensator)
    enc = cfg.sensors.encoder
    ir = cfg.sensors.ir
    cpr = enc.counts_per_rev
    dtheta = cfg.spinner.delta_theta
    ir_off = ir.mount_dz if cfg.robot == 'basketball' else 0.0
    n = int(round(duration / h))
    # time grid: control samples and (hardware sensors) IR refreshes
    t_ctl = np.arange(n + 1) * h
    if sensors == 'hardware':
        k_ir = np.arange(int(math.floor((duration - ir.refresh_phase) * ir.refresh_hz)) + 1)
        t_ir = ir.refresh_phase + k_ir / ir.refresh_hz
        t_ir = t_ir[t_ir <= duration + 1e-12]
    else:
        t_ir = np.array([])
    # merge (an IR refresh at a control instant is taken first)
    ev = sorted([(float(t), 0) for t in t_ir] + [(float(t), 1) for t in t_ctl])
    T = t_ctl.copy()
    Xs = np.empty((n + 1, N, bs.n))
    Cs = np.empty((n + 1, N), dtype=bool)
    Ds = np.zeros((n + 1, N))
    Ss = np.zeros((n + 1, N), dtype=bool)
    ir_held = np.full(N, np.nan)
    th_prev = None
    w_hat = np.zeros(N)
    u_now = np.zeros(N)          # duty applied now (unscaled, clipped)
    pending = np.zeros(N)
    k = 0
    t_now = 0.0

    def angle(X):
        th = X[:, i_th] - dtheta
        if sensors == 'hardware':
            return np.floor(th * cpr / (2.0 * math.pi)) * (2.0 * math.pi / cpr)
        return th

    def ir_read(X):
        dist = sensed_height(cfg, X) + ir_off
        if sensors == 'hardware':
            dist = np.clip(dist, ir.min_range, ir.max_range)
            full = (1 << ir.adc_bits) - 1
            adc = np.clip(np.round(ir.m / (dist - ir.b)), 0, full)
            return np.where(adc > 0, ir.b + ir.m / np.maximum(adc, 1), np.inf)
        return dist

    last_prog = 0
    for t_ev, kind in ev:
        if t_ev > t_now + 1e-12:
            bs.step(t_ev - t_now, u_now / duty_scale)
            t_now = t_ev
        X = bs.x
        if kind == 0:
            ir_held = ir_read(X)
            continue
        # control sample k
        th = angle(X)
        if th_prev is not None:
            w_hat = (th - th_prev) / h
        th_prev = th
        y = ir_held if sensors == 'hardware' else ir_read(X)
        y = y - ir_off
        contact = _contact_of(bs.models[0], X) if N else np.zeros(0, bool)
        if k == 0:
            u = np.zeros(N)            # no speed estimate yet: 0 %
            sat = np.zeros(N, dtype=bool)
        else:
            th_ff = th + w_hat * (latency + 0.5 * h)
            u = laws.feedforward(a2, a3, a4, th_ff, w_hat) + laws.feedback(lm, wd, w_hat)
            if comp is not None and compensator != 'none':
                ok = np.isfinite(y)
                u = u + np.where(ok, comp(th_ff + dth_hat, np.where(ok, y, 0.0), contact), 0.0)
            u, sat = laws.saturate(u, duty_limit)
        if delayed:
            u_now, pending = pending, u
        else:
            u_now = u
        Xs[k] = X
        Cs[k] = contact
        Ds[k] = u_now
        Ss[k] = sat
        k += 1
        if progress is not None and k - last_prog >= 100:
            last_prog = k
            progress(k / (n + 1))
    return BatchRun(T, Xs, Cs, Ds, Ss, info)
