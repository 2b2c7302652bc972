"""Continuous-time forms of the controller, for comparison with the thesis (whose simulations ran
"continuous" sensor feedback and control, thesis 4.1) -- they read the simulator's state.

* ``ContinuousLaw`` -- the FL law with the spring compensator (``laws.py``, ``compensators.py``)
  as a callable ``u(t, x, mode)`` for ``iajr_sim.simulator.Simulator`` and, through
  ``.batch``, ``u(t, X, modes)`` for ``BatchSimulator`` (per-robot ``lam``/``omega_d`` arrays).
* ``GradientIdentificationCT`` -- the identification law of thesis 3.2 as a
  ``ContinuousController`` (its estimates are integrated with the robot's state).

The encoder angle is ``theta_hat = theta - delta_theta`` (eq 3.2) with the robot's true offset
-- what an ideal encoder reads; the compensator's spinner angle is ``theta_hat + atan2(a4^,
a3^)`` as in the sampled controller.

Unlimited power (the thesis's simulations ran without the +/-100 % limit): the physics core
always clamps the duty, so ``unlimited_config(cfg, scale)`` multiplies the supply voltage by
``scale`` and the laws divide their command by ``scale`` (``duty_scale``): the motor torque
``C1 (C2 u - R_g w)`` is then exactly that of the unclamped duty up to +/-``100 scale`` %.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from iajr_sim.params import RobotConfig

from . import laws
from .compensators import make_compensator
from .plant import spinner_plant

__all__ = ['ContinuousLaw', 'GradientIdentificationCT', 'unlimited_config', 'state_index',
           'sensed_height']


def unlimited_config(cfg: RobotConfig, scale: float) -> RobotConfig:
    """``cfg`` with ``V_b`` multiplied by ``scale`` (see module docstring)."""
    if not (math.isfinite(scale) and scale >= 1.0):
        raise ValueError(f'scale must be >= 1, got {scale!r}')
    return cfg.replace(**{'motor.V_b': cfg.motor.V_b * scale})


def state_index(robot: str):
    """``(i_theta, i_omega)`` of the spinner in the robot's state vector."""
    return {'fixed_pivot': (0, 1), 'basketball': (1, 3), 'tapping': (2, 5)}[robot]


def sensed_height(cfg: RobotConfig, X):
    """What the compensator reads, from states ``X`` (``(n,)`` or ``(N, n)``): basketball body
    height ``y_m``; tapping spring length ``d tan(psi) + h_m`` (what the IR sensor sees)."""
    X = np.asarray(X, dtype=float)
    if cfg.robot == 'basketball':
        return X[..., 0]
    if cfg.robot == 'tapping':
        b = cfg.body
        return (b.l_m + b.l_s) * np.tan(X[..., 1]) + b.h_m
    return np.full(X.shape[:-1], np.nan)


class ContinuousLaw:
    """``u = a2^ w + a3^ sin + a4^ cos + lam (omega_d - w) + (1 - S_c) sp`` on the true state.

    ``estimates=None`` uses the true coefficients (perfect identification);
    ``duty_limit`` is applied before ``duty_scale`` (``inf`` with ``unlimited_config``: the
    thesis's unsaturated simulations).  ``last_unsaturated`` holds the latest command [%]."""

    def __init__(self, cfg: RobotConfig, omega_d, lam, compensator: str = 'consistent',
                 estimates: Optional[Sequence[float]] = None, duty_limit: float = 100.0,
                 duty_scale: float = 1.0, feedforward: bool = True):
        self.cfg = cfg
        plant = spinner_plant(cfg)
        a = (plant.a2, plant.a3, plant.a4) if estimates is None else tuple(estimates)
        self.a2, self.a3, self.a4 = (float(v) for v in a)
        self.dtheta_hat = math.atan2(self.a4, self.a3)
        self.delta_theta = cfg.spinner.delta_theta
        self.omega_d = omega_d
        self.lam = lam
        self.ff = 1.0 if feedforward else 0.0
        self.comp = make_compensator(cfg, compensator)
        self.compensator = compensator
        self.limit = float(duty_limit)
        self.scale = float(duty_scale)
        self.i_th, self.i_w = state_index(cfg.robot)
        self.last_unsaturated = 0.0

    def _u(self, x, contact, omega_d, lam):
        th_hat = x[..., self.i_th] - self.delta_theta
        w = x[..., self.i_w]
        u = self.ff * laws.feedforward(self.a2, self.a3, self.a4, th_hat, w) + laws.feedback(
            lam, omega_d, w)
        if self.comp is not None and self.compensator != 'none':
            u = u + self.comp(th_hat + self.dtheta_hat, sensed_height(self.cfg, x), contact)
        return u

    def __call__(self, t, x, mode):
        contact = mode.endswith('contact') if isinstance(mode, str) else bool(mode)
        u = float(self._u(np.asarray(x, dtype=float), contact, self.omega_d, self.lam))
        self.last_unsaturated = u
        d, _ = laws.saturate(u, self.limit)
        return d / self.scale

    def batch(self, t, X, modes):
        m = np.asarray(modes)
        contact = (m == 'contact') | (m == 'stuck_contact') | (m == 'sliding_contact')
        u = self._u(X, contact, np.asarray(self.omega_d), np.asarray(self.lam))
        if self.limit < math.inf:     # (non-finite values are refused by the simulator)
            u = np.clip(u, -self.limit, self.limit)
        return u / self.scale if self.scale != 1.0 else u


class GradientIdentificationCT:
    """Thesis 3.2 identification as a ``ContinuousController``: state ``z = (a2^, a3^, a4^)``,
    ``z' = sign Gamma e f`` (``law='lemma1'``: ``sign = -1``; ``'printed'``: eq 3.14)."""

    def __init__(self, cfg: RobotConfig, omega_d: float, lam: float, gamma1: float,
                 gamma2: float, phi0=(0.0, 0.0, 0.0), law: str = 'lemma1',
                 duty_limit: float = 100.0):
        if law not in ('lemma1', 'printed'):
            raise ValueError(f"law must be lemma1 or printed, got {law!r}")
        self.n_states = 3
        self.phi0 = tuple(float(v) for v in phi0)
        self.omega_d, self.lam = float(omega_d), float(lam)
        self.g1, self.g2 = float(gamma1), float(gamma2)
        self.sign = -1.0 if law == 'lemma1' else 1.0
        self.delta_theta = cfg.spinner.delta_theta
        self.i_th, self.i_w = state_index(cfg.robot)
        self.limit = float(duty_limit)

    def initial_state(self):
        return self.phi0

    def output(self, t, x, mode, z):
        th = x[self.i_th] - self.delta_theta
        w = x[self.i_w]
        u = z[0] * w + z[1] * math.sin(th) + z[2] * math.cos(th) - self.lam * (w - self.omega_d)
        return laws.saturate(u, self.limit)[0]

    def rate(self, t, x, mode, z, duty):
        th = x[self.i_th] - self.delta_theta
        w = x[self.i_w]
        e = w - self.omega_d
        s = self.sign
        return (s * self.g1 * e * w, s * self.g2 * e * math.sin(th), s * self.g2 * e * math.cos(th))
