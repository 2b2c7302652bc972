"""Fixed pivot: the spinner alone on a clamped frame (thesis 1.2.1, eq 2.1 with x'' = y'' = 0,
eq 3.1).

Coordinates ``q = (theta,)``, state ``x = (theta, theta')``: ``theta`` [rad] from hanging straight
down, positive counter-clockwise seen from the motor side.  Equation of motion (Lagrange with
``T = 1/2 I_p* theta'^2``, ``V = -m_p g l_p cos(theta)``)::

    I_p* theta'' = tau - m_p g l_p sin(theta),      I_p* = I_p + m_p l_p^2     (eq 3.1)

with the motor torque ``tau`` of ``motor.py``.  One mode, ``'fixed'``, no events.  Energy is
``1/2 I_p* theta'^2 + m_p g l_p (1 - cos theta)`` (zero hanging at rest).
"""

import math

import numpy as np

from .spinner import RobotModel

__all__ = ['FixedPivotModel']


class _Kernel:
    def __init__(self, xp, p, constant_speed):
        sin = xp.sin
        C1, C2, Rg = p.C1, p.C2, p.R_g
        mglp = p.mlp * p.g
        inv_I = 1.0 / p.I_star
        cs = 0.0 if constant_speed else 1.0

        def deriv(t, x, mode, u):
            th, w = x
            tau = C1 * (C2 * u - Rg * w)
            return (w, cs * (tau - mglp * sin(th)) * inv_I), ()
        self.deriv = deriv


class FixedPivotModel(RobotModel):
    robot = 'fixed_pivot'
    coordinate_names = ('theta',)
    mode_fields = ()
    guard_names = ()
    event_kinds = ()

    def mode_name(self, mode) -> str:
        return 'fixed'

    def mode_names(self, mode, N: int) -> np.ndarray:
        return np.full(N, 'fixed')

    def initial_mode(self, x=None) -> tuple:
        return ()

    def kernel(self, xp, p=None):
        return _Kernel(xp, self.p if p is None else p, self.constant_speed)

    def transition(self, xp, p, t, x, mode, u, fired):   # pragma: no cover - no guards
        return x, mode, ()

    def static_equilibrium(self) -> np.ndarray:
        return np.zeros(2)

    def energy(self, x) -> float:
        p = self.p
        th, w = float(x[0]), float(x[1])
        return 0.5 * p.I_star * w * w + p.mlp * p.g * (1.0 - math.cos(th))

    def _required_torque(self, x, mode):
        return self.p.mlp * self.p.g * math.sin(float(x[0]))

    def sensor_truth(self, x) -> dict:
        """True quantities the sensors see: spinner angle, IR beam length [m] (a fixed
        ``mount_dz`` on the bench), spring compression [m] (none: the switch stays open)."""
        ir = self.cfg.sensors.ir
        return {'theta': float(x[0]), 'ir_distance': ir.mount_dz, 'spring_compression': -math.inf}

    def observables(self, x, mode=(), duty=0.0):
        out = self._base_observables(x, mode, duty)
        th = float(x[0])
        nan = float('nan')
        out.update(body_height=nan, foot_clearance=nan,
                   com_height=self.p.l_p * (1.0 - math.cos(th)),   # spinner's own centre of mass
                   body_x=0.0, body_tilt=0.0, in_contact=False)
        return out
