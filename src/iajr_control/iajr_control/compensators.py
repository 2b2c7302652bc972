"""Spring compensators: the flight-phase term ``(1 - S_c) sp`` of thesis eqs 3.33-3.39.

Idea (thesis 3.3.2 and the design algorithm of 3.4): in flight the spring no longer acts, so the
spinner's dynamics change; add to the command, only while the contact switch is open, the term
that makes the spinner's acceleration in flight equal to what it would be if the spring were
still attached (a "virtual spring" that keeps acting, in tension, beyond its free length).

Basketball robot.  From the model (iajr_sim.basketball, thesis eq 2.15 -- both agree)::

    (I* - (m_p l_p sin theta)^2 / M) theta'' = tau + (m_p l_p)^2 sin(2 theta) theta'^2 / (2 M)
                                               - S_c m_p l_p sin(theta) F_s / M

with ``F_s = k (S_f - y_m) - b y_m'`` (eq 2.15's ``F_1 / (m_m + m_p)^2 = F_s / M``, checked in
docs/control.md).  Matching theta'' in flight to contact with the virtual spring
``F_v = k (S_f - y_m)`` (``b`` dropped, as the thesis does: no velocity sensor) gives the torque
``sp = -m_p l_p sin(theta) k (S_f - y_m) / M`` and, in duty units (``tau = C1 C2 u`` at the
margin), ``u_sp = sp / (C1 C2)``: variant ``'consistent'`` (default).

Eq 3.36/3.37 print ``+k l_p m_p (S_f - y_m) sin(theta) / M`` added *as is* to the duty in percent:
the opposite sign, and a torque [N m] where a duty [%] belongs.  ``'printed'`` is eq 3.37
literally; ``'printed_sign'`` keeps its sign with consistent units.  The printed sign is what the
same derivation gives for eq 2.1 *as printed* (pivot acceleration entering the spinner equation
as ``+m_p l_p sin(theta) y''``, the suspected erratum): ``studies.thesis_model`` simulates that
model so the study can show which combination the thesis's figures match.

Tapping robot (section 3.4, eq 3.38).  Back pivot stuck, spinner relative angle ``theta``; the
``(psi, theta)`` rows of the mass matrix are ``[[Mpp, Mpt], [Mpt, I*]]`` with
``Mpt = I* + m_p l_p (l_m sin theta - h cos theta)``, ``Mpp = I_m + M (l_m^2 + h^2) + 2 m_p l_p
(l_m sin theta - h cos theta) + I*`` (``h = h_p + h_m``; these are exactly eq 3.38's numerator and
denominator).  The spring's torque on the body ``F_s x_P`` enters the ``psi`` row, so
``theta''`` changes by ``-Mpt x_P F_s / det``; a torque ``sp`` on the spinner changes it by
``Mpp sp / det``.  Matching: ``sp = -(Mpt / Mpp) x_P F_v`` with ``F_v = k (S_f - y_P)``.  The
controller gets the spring length ``L`` from the IR sensor (it reads ``d tan(psi) + h_m``,
``d = l_m + l_s``), so ``tan psi = (L - h_m)/d``, ``y_P = L cos psi``, ``x_P = d cos psi - h_m
sin psi``.  To first order this is eq 3.38's ``+k d Delta_s Mpt / Mpp`` with
``Delta_s = L - S_f``; eq 3.38 prints the opposite sign and divides by ``C1 K_v`` (volts: a
factor ``V_b / 100`` smaller than a duty).  Variants as for the basketball robot.

Both compensators use the spinner angle ``theta = theta_hat + delta_theta`` with the offset from
the identified estimates, ``delta_theta = atan2(a4^, a3^)`` (eq 3.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iajr_sim.params import RobotConfig

__all__ = ['COMPENSATORS', 'BasketballCompensator', 'TappingCompensator', 'make_compensator',
           'eq_3_39_constants']

COMPENSATORS = ('none', 'consistent', 'printed', 'printed_sign')


def _check_variant(variant: str) -> str:
    if variant not in COMPENSATORS:
        raise ValueError(f"compensator must be one of {', '.join(COMPENSATORS)}, got {variant!r}")
    return variant


@dataclass(frozen=True)
class BasketballCompensator:
    """``u_sp(theta, y_m, contact)`` [%] for the basketball robot (eqs 3.33-3.37)."""

    variant: str
    mlp_over_M: float     # [kg m / kg] m_p l_p / (m_m + m_p)
    k: float              # [N/m]
    S_f: float            # [m]
    C1C2: float           # [N m / %]

    @classmethod
    def from_config(cls, cfg: RobotConfig, variant: str = 'consistent'):
        s, b, m = cfg.spinner, cfg.body, cfg.motor
        return cls(_check_variant(variant), s.m_p * s.l_p / (b.m_m + s.m_p), b.k, b.S_f,
                   m.C1 * m.C2)

    def torque(self, theta, y_m):
        """[N m] the consistent virtual-spring torque ``-m_p l_p sin(theta) k (S_f - y_m)/M``."""
        return -self.mlp_over_M * np.sin(theta) * self.k * (self.S_f - y_m)

    def __call__(self, theta, y_m, contact):
        """[%] the compensator term including ``(1 - S_c)``."""
        v = self.variant
        free = 1.0 - np.asarray(contact, dtype=float)
        if v == 'none':
            out = 0.0 * free
        elif v == 'consistent':
            out = free * self.torque(theta, y_m) / self.C1C2
        elif v == 'printed':          # eq 3.37 literally: torque number added to percent
            out = -free * self.torque(theta, y_m)
        else:                         # 'printed_sign': eq 3.36's sign, duty units
            out = -free * self.torque(theta, y_m) / self.C1C2
        return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class TappingCompensator:
    """``u_sp(theta, L, contact)`` [%] for the tapping robot (section 3.4, eqs 3.38-3.39);
    ``L`` [m] is the spring length the IR sensor reads (``d tan psi + h_m``)."""

    variant: str
    k: float
    S_f: float
    d: float              # [m] l_m + l_s
    h_m: float
    h: float              # [m] h_p + h_m
    l_m: float
    mlp: float
    I_star: float
    J0: float             # [kg m^2] I_m + M (l_m^2 + h^2) + I*
    C1C2: float
    C1Kv: float           # eq 3.38's C1 K_v (volts)

    @classmethod
    def from_config(cls, cfg: RobotConfig, variant: str = 'consistent'):
        s, b, m = cfg.spinner, cfg.body, cfg.motor
        h = b.h_p + b.h_m
        M = b.m_m + s.m_p
        return cls(_check_variant(variant), b.k, b.S_f, b.l_m + b.l_s, b.h_m, h, b.l_m,
                   s.m_p * s.l_p, s.I_star, b.I_m + M * (b.l_m ** 2 + h * h) + s.I_star,
                   m.C1 * m.C2, m.C1 * m.K_v)

    def inertia_ratio(self, theta):
        """``Mpt / Mpp`` (eq 3.38's numerator over its denominator)."""
        A = self.l_m * np.sin(theta) - self.h * np.cos(theta)
        return (self.I_star + self.mlp * A) / (self.J0 + 2.0 * self.mlp * A)

    def torque(self, theta, L):
        """[N m] consistent virtual-spring torque ``-(Mpt/Mpp) x_P k (S_f - y_P)``."""
        psi = np.arctan2(L - self.h_m, self.d)
        cp, sp = np.cos(psi), np.sin(psi)
        yP = L * cp
        xP = self.d * cp - self.h_m * sp
        return -self.inertia_ratio(theta) * xP * self.k * (self.S_f - yP)

    def printed_torque(self, theta, L):
        """Eq 3.38 without its division: ``-k d Delta_s Mpt/Mpp`` [N m], ``Delta_s = L - S_f``."""
        return -self.k * self.d * (L - self.S_f) * self.inertia_ratio(theta)

    def __call__(self, theta, L, contact):
        v = self.variant
        free = 1.0 - np.asarray(contact, dtype=float)
        if v == 'none':
            out = 0.0 * free
        elif v == 'consistent':
            out = free * self.torque(theta, L) / self.C1C2
        elif v == 'printed':          # eq 3.38 literally (divides by C1 K_v: volts)
            out = free * self.printed_torque(theta, L) / self.C1Kv
        else:                         # 'printed_sign': eq 3.38's sign, duty units
            out = free * self.printed_torque(theta, L) / self.C1C2
        return float(out) if np.ndim(out) == 0 else out


def make_compensator(cfg: RobotConfig, variant: str = 'consistent'):
    """The compensator of ``cfg``'s robot (``None`` for the fixed pivot)."""
    _check_variant(variant)
    if cfg.robot == 'basketball':
        return BasketballCompensator.from_config(cfg, variant)
    if cfg.robot == 'tapping':
        return TappingCompensator.from_config(cfg, variant)
    return None


def eq_3_39_constants(cfg: RobotConfig) -> dict:
    """The numeric constants of eq 3.39 recomputed from ``cfg`` (6250, 0.0560, 2.76, 0.978, 132)."""
    s, b, m = cfg.spinner, cfg.body, cfg.motor
    h, d = b.h_p + b.h_m, b.l_m + b.l_s
    mlph = s.l_p * s.m_p * h
    inertia = (b.m_m * (h * h + b.l_m ** 2) + s.m_p * (h * h + b.l_m ** 2 + s.l_p ** 2)
               + b.I_m + s.I_p)
    return {'gain_volts': b.k * d * d / (2.0 * m.C1 * m.K_v),
            'gain_duty': b.k * d * d / (2.0 * m.C1 * m.C2),
            'offset': (b.h_m - b.S_f) / d, 'lm_over_h': b.l_m / h,
            'inertia_over_mlph': s.I_star / mlph, 'J_over_2mlph': inertia / (2.0 * mlph)}

