"""Mechanical energy estimated from what the controller measures (thesis eqs 3.19-3.21, 3.29-3.31).

The thesis's energy (eq 3.20) has a "horizontal kinetic energy of the spinner" term
``l_p^2 m_p^2 cos^2(theta) theta'^2 / (m_m + m_p)^2`` that is not an energy (kg^2 m^2 s^-2 /
kg^2); ``1/2 m_p (l_p cos(theta) theta')^2`` is what it names, and eq 3.21 writes the spring
energy ``1/2 k y_m^2`` where the deflection is ``S_f - y_m``.  Even with those fixes
``1/2 M y_G'^2 + 1/2 m_p (l_p cos theta theta')^2 + 1/2 I_p theta'^2`` misses the kinetic energy
of the spinner's vertical motion relative to the centre of mass,
``1/2 (m_m m_p / M) (l_p sin theta theta')^2``.  ``form='model'`` (default) is the exact
energy of the model (iajr_sim's ``energy``: zero at the static equilibrium); ``form='thesis'``
is eqs 3.19-3.21/3.29-3.31 with the two fixes.

Inputs are the controller's estimates: spinner angle ``theta`` (``theta_hat + delta_theta^``),
speed ``omega`` (backward difference), body height ``y`` from the IR sensor and its rate ``vy``
(``HeldRate``: the IR output only changes at its 60 Hz refreshes), the contact switch.
"""

from __future__ import annotations

import math
from typing import Optional

from iajr_sim.params import RobotConfig

__all__ = ['EnergyEstimator', 'HeldRate']


class HeldRate:
    """Rate of a held (sample-and-hold) signal: the slope between its last two *changes*.

    Returns 0 before two changes, and after ``stale`` seconds without a change (a saturated or
    resting signal)."""

    def __init__(self, stale: float = 0.05):
        self.stale = float(stale)
        self._v: Optional[float] = None
        self._t: Optional[float] = None
        self.rate = 0.0

    def reset(self):
        self._v = self._t = None
        self.rate = 0.0

    def update(self, t: float, v: float) -> float:
        if not math.isfinite(v):
            self.reset()
            return 0.0
        if self._v is None:
            self._v, self._t = v, t
            return 0.0
        if v != self._v and t > self._t:
            self.rate = (v - self._v) / (t - self._t)
            self._v, self._t = v, t
        elif t - self._t > self.stale:
            self.rate = 0.0
        return self.rate


class EnergyEstimator:
    """``energy(theta, omega, y, vy, contact)`` [J] for one robot (see module docstring)."""

    FORMS = ('model', 'thesis')

    def __init__(self, cfg: RobotConfig, form: str = 'model'):
        if form not in self.FORMS:
            raise ValueError(f"energy form must be one of {', '.join(self.FORMS)}, got {form!r}")
        self.cfg = cfg
        self.form = form
        s = cfg.spinner
        self.g = cfg.g
        self.m, self.l, self.Ip, self.Is = s.m_p, s.l_p, s.I_p, s.I_star
        self.robot = cfg.robot
        if cfg.robot == 'basketball':
            b = cfg.body
            self.M = b.m_m + s.m_p
            self.k, self.Sf = b.k, b.S_f
            self.y_eq = b.S_f - cfg.g * self.M / b.k
            self.V_eq = self._V_bb(self.y_eq, 0.0)
        elif cfg.robot == 'tapping':
            b = cfg.body
            self.M = b.m_m + s.m_p
            self.k, self.Sf = b.k, b.S_f
            self.h = b.h_p + b.h_m
            self.d = b.l_m + b.l_s
            self.hm, self.lm, self.Im = b.h_m, b.l_m, b.I_m
            from iajr_sim.tapping import TappingModel
            eq = TappingModel(cfg).static_equilibrium()
            self.V_eq = self._V_tap(float(eq[1]), float(eq[2]))

    # ---- basketball -------------------------------------------------------------------------
    def _V_bb(self, y, theta):
        dl = min(y - self.Sf, 0.0)
        return (self.M * self.g * y - self.m * self.g * self.l * math.cos(theta)
                + 0.5 * self.k * dl * dl)

    def _T_bb(self, theta, omega, vy):
        m, l = self.m, self.l
        if self.form == 'model':
            return (0.5 * self.M * vy * vy + m * l * math.sin(theta) * vy * omega
                    + 0.5 * self.Is * omega * omega)
        vG = vy + m * l * math.sin(theta) * omega / self.M          # eq 2.13
        vx = l * math.cos(theta) * omega
        return 0.5 * self.M * vG * vG + 0.5 * m * vx * vx + 0.5 * self.Ip * omega * omega

    # ---- tapping (back pivot stuck, X' = 0: the controller cannot sense X') -----------------
    def _psi(self, L):
        return math.atan2(L - self.hm, self.d)

    def _V_tap(self, psi, theta):
        cz = self.lm * math.sin(psi) + self.h * math.cos(psi)
        yP = self.d * math.sin(psi) + self.hm * math.cos(psi)
        dl = min(yP - self.Sf, 0.0)
        return (self.M * self.g * cz - self.m * self.g * self.l * math.cos(psi + theta)
                + 0.5 * self.k * dl * dl)

    def _T_tap(self, psi, theta, vpsi, omega):
        A = self.lm * math.sin(theta) - self.h * math.cos(theta)
        Mpt = self.Is + self.m * self.l * A
        Mpp = self.Im + self.M * (self.lm ** 2 + self.h ** 2) + 2.0 * self.m * self.l * A + self.Is
        return 0.5 * (Mpp * vpsi * vpsi + 2.0 * Mpt * vpsi * omega + self.Is * omega * omega)

    def energy(self, theta: float, omega: float, y: float = math.nan, vy: float = 0.0) -> float:
        """[J]; ``y``/``vy``: basketball body height and rate, tapping spring length ``L`` and
        its rate.  NaN when an input needed is not finite."""
        if self.robot == 'fixed_pivot':
            return (0.5 * self.Is * omega * omega
                    + self.m * self.g * self.l * (1.0 - math.cos(theta)))
        if not (math.isfinite(y) and math.isfinite(vy)):
            return math.nan
        if self.robot == 'basketball':
            return self._T_bb(theta, omega, vy) + self._V_bb(y, theta) - self.V_eq
        psi = self._psi(y)
        vpsi = vy * self.d / ((y - self.hm) ** 2 + self.d ** 2)      # d/dt atan2(L - h_m, d)
        return self._T_tap(psi, theta, vpsi, omega) + self._V_tap(psi, theta) - self.V_eq
