"""Closed-form results of thesis chapter 2 as functions of the parameters.

Basketball robot, springs always engaged, spinner at constant speed ``omega`` (thesis 2.2.2,
eq 2.17 with ``xi = y_m - y_m(0)``, ``M = m_m + m_p``)::

    M xi'' + b xi' + k xi = -m_p l_p omega^2 cos(omega t)     (our signs, theta from hanging down)

* ``steady_amplitude``  -- eq 2.24, ``xi_m = m_p l_p w^2 / sqrt(b^2 w^2 + (k - M w^2)^2)``;
* ``steady_phase``      -- eq 2.25, ``phi = atan((k - M w^2)/(b w))`` for the thesis's form
  ``xi_s = xi_m sin(w t + phi)`` with forcing ``+m_p l_p w^2 cos(w t)`` (eq 2.17 as printed).
  With ``theta`` measured from hanging down the forcing is ``-m_p l_p w^2 cos(w t)`` (the
  erratum on eq 2.17): the response is ``xi_m sin(w t + phi + pi)``; ``steady_response`` gives it;
* ``resonant_speed``    -- eq 2.28, ``w_r = k / sqrt(k M - b^2/2)``;
* ``max_response``      -- eq 2.30, ``xi_m(w_r) = 2 k m_p l_p / (b sqrt(4 k M - b^2))``;
* ``jump_onset_speed``  -- eq 2.31 (closed form) and ``jump_onset_speed_solve``: the speed at
  which ``xi_m`` reaches the static compression ``g M / k`` (the spring foot just unloads).

Tapping robot (thesis 2.3): the linearisation about the static equilibrium,
``tapping_linearization(cfg, variant)`` -> ``LinearOscillator`` with ``J psi'' + B psi' + K psi =
F0(w) cos(w t)``, its resonant speed (eq 2.28 with ``J, B, K``) and its transition speed (the
``psi`` amplitude reaches the tilt margin to spring lift-off):

* ``variant='thesis'`` -- eq 2.33 as printed: ``J = I_m + ((h_p + h_m)^2 + l_m^2)(m_m + m_p)``,
  ``K = k (l_m + l_s)^2 - g (h_p + h_m)(m_m + m_p)``, ``B = b (l_m + l_s)^2``, forcing amplitude
  ``l_m l_p m_p w^2``, equilibrium and lift-off from the linearised deflection
  ``(l_m + l_s) psi + h_m - S_f``.  Eq 2.33 drops the ``(h_p + h_m) l_p m_p w^2 sin(w t)`` part of
  eq 2.32's spinner forcing (``forcing='full'`` restores it: amplitude
  ``sqrt(l_m^2 + (h_p + h_m)^2) l_p m_p w^2``);
* ``variant='model'`` -- the linearisation of ``tapping.TappingModel`` (stuck, springs engaged,
  spinner at constant relative speed, spinner inertia averaged over a turn) about its exact static
  equilibrium, full forcing.

With the Appendix A.2 values eq 2.33 gives 34.3 rad/s for the transition, not the thesis's 35.3;
the ``thesis_ch2`` parameter variant (``params.VARIANTS``, ``h_m``/``h_p`` swapped, as eq 3.39's
constant ``0.0560`` shows the author used) gives 35.25.  The resonance, 49.0 rad/s, is the same
in both (it depends on ``h_p + h_m`` only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from .params import RobotConfig

__all__ = ['steady_amplitude', 'steady_phase', 'steady_response', 'resonant_speed',
           'max_response', 'jump_onset_speed', 'jump_onset_speed_solve', 'static_compression',
           'LinearOscillator', 'tapping_linearization', 'basketball_summary', 'tapping_summary']


def _bb(cfg: RobotConfig):
    if cfg.robot != 'basketball':
        raise ValueError(f'needs a basketball config, got {cfg.robot!r}')
    b = cfg.body
    return b.m_m + cfg.spinner.m_p, b.k, b.b, cfg.spinner.m_p * cfg.spinner.l_p


def steady_amplitude(cfg: RobotConfig, omega: float) -> float:
    """[m] eq 2.24: steady amplitude of ``xi = y_m - y_m(0)`` at spinner speed ``omega``."""
    M, k, b, mlp = _bb(cfg)
    w2 = omega * omega
    return math.sqrt(mlp ** 2 * w2 * w2 / (b * b * w2 + (k - M * w2) ** 2))


def steady_phase(cfg: RobotConfig, omega: float) -> float:
    """[rad] eq 2.25 (thesis form, forcing ``+m_p l_p w^2 cos(w t)``)."""
    M, k, b, mlp = _bb(cfg)
    return math.atan((k - M * omega * omega) / (b * omega))


def steady_response(cfg: RobotConfig, omega: float, t, theta0: float = 0.0):
    """[m] steady ``xi(t)`` for ``theta = theta0 + omega t`` with our sign convention:
    ``xi_m sin(omega t + theta0 + phi + pi)``."""
    import numpy as np
    return steady_amplitude(cfg, omega) * np.sin(
        omega * np.asarray(t) + theta0 + steady_phase(cfg, omega) + math.pi)


def resonant_speed(cfg: RobotConfig) -> float:
    """[rad/s] eq 2.28."""
    M, k, b, mlp = _bb(cfg)
    return k / math.sqrt(k * M - b * b / 2.0)


def max_response(cfg: RobotConfig) -> float:
    """[m] eq 2.30 (= eq 2.24 at the resonant speed)."""
    M, k, b, mlp = _bb(cfg)
    return 2.0 * math.sqrt(-(k * k * mlp ** 2) / (b ** 4 - 4.0 * b * b * k * M))


def static_compression(cfg: RobotConfig) -> float:
    """[m] ``S_f - y_m(0) = g M / k`` (eq 2.12)."""
    M, k, b, mlp = _bb(cfg)
    return cfg.g * M / k


def jump_onset_speed(cfg: RobotConfig) -> float:
    """[rad/s] eq 2.31: the speed above which the robot leaves the ground."""
    M, k, b, mlp = _bb(cfg)
    g = cfg.g
    B1 = 4.0 * k ** 4 * mlp ** 2
    B2 = b ** 4 * g * g * M * M
    B3 = -4.0 * b * b * g * g * k * M ** 3
    return math.sqrt(2.0 * g * k * k * M / (g * M * (-b * b + 2.0 * k * M)
                                           + math.sqrt(B1 + B2 + B3)))


def jump_onset_speed_solve(cfg: RobotConfig) -> float:
    """[rad/s] the lowest speed where eq 2.24's amplitude equals the static compression."""
    target = static_compression(cfg)
    wr = resonant_speed(cfg)
    if steady_amplitude(cfg, wr) < target:
        return math.inf
    return brentq(lambda w: steady_amplitude(cfg, w) - target, 1e-6, wr, xtol=1e-13)


@dataclass(frozen=True)
class LinearOscillator:
    """``J psi'' + B psi' + K (psi - psi_eq) = F(w) cos(w t)``, ``F(w) = forcing w^2``."""

    J: float            # [kg m^2]
    B: float            # [N m s/rad]
    K: float            # [N m/rad]
    forcing: float      # [kg m^2] forcing amplitude per w^2
    psi_eq: float       # [rad] static equilibrium tilt
    psi_liftoff: float  # [rad] tilt at which the springs unload
    variant: str

    @property
    def margin(self) -> float:
        """[rad] tilt amplitude at which the springs leave the ground."""
        return self.psi_liftoff - self.psi_eq

    def amplitude(self, omega: float) -> float:
        w2 = omega * omega
        return self.forcing * w2 / math.sqrt((self.K - self.J * w2) ** 2 + (self.B * omega) ** 2)

    def resonant_speed(self) -> float:
        """[rad/s] eq 2.28 with ``(J, B, K)`` for ``(M, b, k)``."""
        return self.K / math.sqrt(self.K * self.J - self.B ** 2 / 2.0)

    def natural_speed(self) -> float:
        return math.sqrt(self.K / self.J)

    def transition_speed(self) -> float:
        """[rad/s] lowest speed whose amplitude reaches the lift-off margin."""
        wr = self.resonant_speed()
        if self.amplitude(wr) < self.margin:
            return math.inf
        return brentq(lambda w: self.amplitude(w) - self.margin, 1e-6, wr, xtol=1e-13)


def tapping_linearization(cfg: RobotConfig, variant: str = 'thesis',
                          forcing: str = 'thesis') -> LinearOscillator:
    """Linearised tapping-robot tilt dynamics (thesis eq 2.33, or our model's, see module doc).

    ``forcing``: ``'thesis'`` (eq 2.33's ``l_m l_p m_p w^2``) or ``'full'`` (eq 2.32's
    ``sqrt(l_m^2 + h^2) l_p m_p w^2``); ``variant='model'`` always uses the full forcing."""
    if cfg.robot != 'tapping':
        raise ValueError(f'needs a tapping config, got {cfg.robot!r}')
    if variant not in ('thesis', 'model'):
        raise ValueError(f"variant must be 'thesis' or 'model', got {variant!r}")
    if forcing not in ('thesis', 'full'):
        raise ValueError(f"forcing must be 'thesis' or 'full', got {forcing!r}")
    bp, sp = cfg.body, cfg.spinner
    g = cfg.g
    M = bp.m_m + sp.m_p
    h = bp.h_p + bp.h_m
    d = bp.l_m + bp.l_s
    r = math.hypot(bp.l_m, h)
    mlp = sp.m_p * sp.l_p
    if variant == 'thesis':
        J = bp.I_m + (h * h + bp.l_m ** 2) * M
        K = bp.k * d * d - g * h * M
        B = bp.b * d * d
        F = (bp.l_m if forcing == 'thesis' else r) * mlp
        psi_eq = (bp.S_f * bp.k * d - bp.h_m * bp.k * d - g * bp.l_m * M) / K
        psi_lo = (bp.S_f - bp.h_m) / d
        return LinearOscillator(J, B, K, F, psi_eq, psi_lo, 'thesis')
    from .tapping import TappingModel
    model = TappingModel(cfg)
    psi = float(model.static_equilibrium()[1])
    xP = d * math.cos(psi) - bp.h_m * math.sin(psi)
    yP = d * math.sin(psi) + bp.h_m * math.cos(psi)
    cz = bp.l_m * math.sin(psi) + h * math.cos(psi)
    Fs = bp.k * (bp.S_f - yP)
    J = bp.I_m + M * r * r + sp.m_p * sp.l_p ** 2 + sp.I_p
    K = bp.k * xP * xP + Fs * yP - M * g * cz
    B = bp.b * xP * xP
    R = math.hypot(d, bp.h_m)
    psi_lo = math.asin(bp.S_f / R) - math.atan2(bp.h_m, d)
    return LinearOscillator(J, B, K, r * mlp, psi, psi_lo, 'model')


def basketball_summary(cfg: RobotConfig) -> dict:
    return {'resonant_speed': resonant_speed(cfg), 'max_response': max_response(cfg),
            'jump_onset_speed': jump_onset_speed(cfg),
            'jump_onset_speed_solve': jump_onset_speed_solve(cfg),
            'static_compression': static_compression(cfg)}


def tapping_summary(cfg: RobotConfig) -> dict:
    out = {}
    for var, frc in (('thesis', 'thesis'), ('thesis', 'full'), ('model', 'full')):
        lin = tapping_linearization(cfg, var, frc)
        key = var if var == 'model' else f'{var}_{frc}_forcing'
        out[key] = {'transition_speed': lin.transition_speed(),
                    'resonant_speed': lin.resonant_speed(), 'psi_eq': lin.psi_eq,
                    'margin': lin.margin}
    return out
