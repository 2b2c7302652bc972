"""The spinner plant in duty units: the linear-in-parameters form of thesis eqs 3.1-3.6.

Fixed pivot (thesis eq 3.1 with the motor of eq 2.1, ``theta = theta_hat + delta_theta``)::

    I* theta'' = C1 (C2 u - R_g theta') - m_p g l_p sin(theta)

divided by ``C1 C2`` (eq 3.3) gives ``u = phi^T f`` with (eqs 3.4, 3.5)::

    f   = [theta'', theta', sin(theta_hat), cos(theta_hat)]
    phi = [a1, a2, a3, a4]
    a1 = I* / (C1 C2)                       [% s^2/rad]
    a2 = R_g / C2                           [%/(rad/s)]   (eq 3.4 prints g R / C2: erratum)
    a3 = m_p g l_p cos(delta_theta)/(C1 C2) [%]
    a4 = m_p g l_p sin(delta_theta)/(C1 C2) [%]

``a3``/``a4`` absorb the encoder offset (eq 3.2): ``a3 sin(theta_hat) + a4 cos(theta_hat) =
A sin(theta_hat + delta_theta)`` with ``A = m_p g l_p / (C1 C2)`` (the "magnitude" of thesis 6.1),
so ``delta_theta = atan2(a4, a3)``.

On a moving body the spinner's effective inertia is lower than ``I*`` (the body gives way):
``effective_a1_range`` returns the range over the spinner angle, used by the sampled-data
stability bound (``sampled.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from iajr_sim.params import RobotConfig

__all__ = ['SpinnerPlant', 'spinner_plant', 'effective_a1_range']


@dataclass(frozen=True)
class SpinnerPlant:
    """True spinner coefficients of ``u = a1 theta'' + a2 theta' + a3 sin + a4 cos`` [% units]."""

    a1: float            # [% s^2/rad]  I*/(C1 C2)
    a2: float            # [%/(rad/s)]  R_g/C2
    a3: float            # [%]          m g l cos(delta_theta)/(C1 C2)
    a4: float            # [%]          m g l sin(delta_theta)/(C1 C2)
    C1: float            # [N m s/rad]
    C2: float            # [rad/(s %)]
    I_star: float        # [kg m^2]

    @property
    def C1C2(self) -> float:
        """[N m / %] spinner torque per percent duty at zero speed."""
        return self.C1 * self.C2

    @property
    def gravity_amplitude(self) -> float:
        """[%] ``A = sqrt(a3^2 + a4^2) = m_p g l_p / (C1 C2)``."""
        return math.hypot(self.a3, self.a4)

    @property
    def delta_theta(self) -> float:
        return math.atan2(self.a4, self.a3)

    def as_dict(self) -> dict:
        return dict(a1=self.a1, a2=self.a2, a3=self.a3, a4=self.a4, C1=self.C1, C2=self.C2,
                    I_star=self.I_star)


def spinner_plant(cfg: RobotConfig) -> SpinnerPlant:
    """The coefficients of thesis eq 3.4 (corrected) from a robot configuration."""
    s, m = cfg.spinner, cfg.motor
    C1C2 = m.C1 * m.C2
    A = s.m_p * cfg.g * s.l_p / C1C2
    return SpinnerPlant(a1=s.I_star / C1C2, a2=m.R_g / m.C2, a3=A * math.cos(s.delta_theta),
                        a4=A * math.sin(s.delta_theta), C1=m.C1, C2=m.C2, I_star=s.I_star)


def effective_a1_range(cfg: RobotConfig, n: int = 361):
    """``(a1_min, a1_max)``: the spinner's effective inertia in duty units over the spinner angle.

    The spinner row of the mass matrix after eliminating the body's accelerations (a free body at
    the frequencies that matter for sampling; springs and gravity do not enter the inertia):

    * fixed pivot: ``I*`` (exact);
    * basketball: ``I* - (m_p l_p sin theta)^2 / M`` (from ``M y'' + m_p l_p sin(theta) theta''
      = ...`` and ``m_p l_p sin(theta) y'' + I* theta'' = ...``, see iajr_sim.basketball);
    * tapping, back pivot stuck: ``I* - Mpt^2 / Mpp`` with ``Mpt = I* + m_p l_p (l_m sin theta -
      h cos theta)``, ``Mpp = I_m + M (l_m^2 + h^2) + 2 m_p l_p (l_m sin theta - h cos theta) + I*``
      (``h = h_p + h_m``; the rows of eq 3.38's numerator/denominator; iajr_sim.tapping).
    """
    s = cfg.spinner
    C1C2 = cfg.motor.C1 * cfg.motor.C2
    Is = s.I_star
    if cfg.robot == 'fixed_pivot':
        return Is / C1C2, Is / C1C2
    mlp = s.m_p * s.l_p
    vals = []
    for i in range(n):
        th = 2.0 * math.pi * i / (n - 1)
        if cfg.robot == 'basketball':
            M = cfg.body.m_m + s.m_p
            vals.append(Is - (mlp * math.sin(th)) ** 2 / M)
        else:
            b = cfg.body
            h = b.h_p + b.h_m
            M = b.m_m + s.m_p
            A = b.l_m * math.sin(th) - h * math.cos(th)
            Mpt = Is + mlp * A
            Mpp = b.I_m + M * (b.l_m ** 2 + h * h) + 2.0 * mlp * A + Is
            vals.append(Is - Mpt * Mpt / Mpp)
    return min(vals) / C1C2, max(vals) / C1C2
