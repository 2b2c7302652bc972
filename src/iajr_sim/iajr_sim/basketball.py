"""Basketball robot: main mass on a vertical guide, on springs, carrying the spinner
(thesis 1.2.2, eqs 2.1, 2.4, 2.11-2.15, Appendix A.1).

Coordinates ``q = (y_m, theta)``, state ``x = (y_m, theta, y_m', theta')``:

* ``y_m`` [m] -- height of the main mass's spring attachment above the ground, up positive.  The
  springs (free length ``S_f``) touch the ground while ``y_m < S_f`` (``S_c = 1``, mode
  ``'contact'``) and the robot flies when ``y_m > S_f`` (mode ``'flight'``).  Static
  equilibrium ``y_m(0) = S_f - g (m_m + m_p)/k`` (eq 2.12).
* ``theta`` [rad] -- spinner angle from hanging down (see ``spinner.py``); the spinner pivot rides
  on the main mass, the spinner mass is at ``(l_p sin theta, y_m - l_p cos theta)``.

Lagrangian (``M = m_m + m_p``, ``I* = I_p + m_p l_p^2``)::

    T = 1/2 M y_m'^2 + m_p l_p sin(theta) y_m' theta' + 1/2 I* theta'^2
    V = M g y_m - m_p g l_p cos(theta) + S_c 1/2 k (S_f - y_m)^2
    Q = (-S_c b y_m', tau)

gives (derived symbolically in ``derivation.py``; a test checks this module against it)::

    M y_m''  + m_p l_p sin(theta) theta''
        = S_c (k (S_f - y_m) - b y_m') - M g - m_p l_p cos(theta) theta'^2
    m_p l_p sin(theta) y_m'' + I* theta'' = tau - m_p g l_p sin(theta)

Errata confirmed by this derivation: eq 2.4 writes the spring force ``k y_m`` (it is
``k (y_m - S_f)``: ``y_m`` is measured from the ground, eq 2.12); eq 2.1's pivot acceleration
enters as ``-(g + y'')`` (the printed ``(-g + y'')`` has the wrong sign); eqs 2.2-2.3's
``Sin[2 theta] x''`` / ``Cos[2 theta] y''`` are plain ``x''``, ``y''`` (Newton on the spinner mass).
The contact force is continuous at the switching surface for the spring, the damper term
``-b y_m'`` jumps (as in the thesis); ``body.spring_tension: clamp`` limits the force to >= 0.

Energy (zero at static equilibrium): ``T + V - V(eq)`` with the spring term ``1/2 k min(y_m -
S_f, 0)^2``; conserved when ``b = 0`` and the motor is off, across touch-down and lift-off.
"""

import math

import numpy as np

from .spinner import RobotModel

__all__ = ['BasketballModel']

CONTACT, FLIGHT = 1.0, 0.0


class _Kernel:
    """Right-hand side ``deriv(t, x, mode, u) -> (dx, guards)``, written once for both backends."""

    def __init__(self, xp, p, constant_speed):
        sin, cos = xp.sin, xp.cos
        g, Is, mlp = p.g, p.I_star, p.mlp
        M = p.m_m + p.m_p
        Mg = M * g
        mglp = mlp * g
        k, b, Sf = p.k, p.b, p.S_f
        C1, C2, Rg = p.C1, p.C2, p.R_g
        clamp = bool(np.any(p.clamp))
        maximum = xp.maximum

        if constant_speed:
            def deriv(t, x, mode, u):
                y, th, vy, w = x
                c = mode[0]
                Fs = c * (k * (Sf - y) - b * vy)
                if clamp:
                    Fs = maximum(Fs, 0.0)
                ay = (Fs - Mg - mlp * cos(th) * w * w) / M
                return (vy, w, ay, 0.0 * ay), ((1.0 - 2.0 * c) * (y - Sf),)
        else:
            def deriv(t, x, mode, u):
                y, th, vy, w = x
                c = mode[0]
                s = sin(th)
                Fs = c * (k * (Sf - y) - b * vy)
                if clamp:
                    Fs = maximum(Fs, 0.0)
                r1 = Fs - Mg - mlp * cos(th) * w * w
                a12 = mlp * s
                r2 = C1 * (C2 * u - Rg * w) - mglp * s
                idet = 1.0 / (M * Is - a12 * a12)
                # guard > 0 while the mode holds: contact needs y < S_f, flight y > S_f
                return ((vy, w, (Is * r1 - a12 * r2) * idet, (M * r2 - a12 * r1) * idet),
                        ((1.0 - 2.0 * c) * (y - Sf),))

        def state_guards(t, x, mode):
            """The guards depend on the state only (cheap event location)."""
            return ((1.0 - 2.0 * mode[0]) * (x[0] - Sf),)
        self.state_guards = state_guards
        self.state_guard_components = (0,)
        self.deriv = deriv


class BasketballModel(RobotModel):
    robot = 'basketball'
    coordinate_names = ('y_m', 'theta')
    spinner_index = 1
    mode_fields = ('contact',)
    guard_names = ('spring',)
    event_kinds = ('touch_down', 'lift_off')

    def runtime_params(self, cfg):
        p = super().runtime_params(cfg)
        bp = cfg.body
        p.m_m, p.k, p.b, p.S_f = bp.m_m, bp.k, bp.b, bp.S_f
        p.clamp = 1.0 if bp.spring_tension == 'clamp' else 0.0
        return p

    # ---- modes ------------------------------------------------------------------------------
    def mode_name(self, mode) -> str:
        return 'contact' if mode[0] > 0.5 else 'flight'

    def mode_names(self, mode, N: int) -> np.ndarray:
        return np.where(np.broadcast_to(mode[0], (N,)) > 0.5, 'contact', 'flight')

    def initial_mode(self, x) -> tuple:
        y, vy = float(x[0]), float(x[2])
        Sf = self.p.S_f
        return (CONTACT,) if (y < Sf or (y == Sf and vy <= 0.0)) else (FLIGHT,)

    def kernel(self, xp, p=None):
        return _Kernel(xp, self.p if p is None else p, self.constant_speed)

    def transition(self, xp, p, t, x, mode, u, fired):
        """Switch at a located guard crossing.  ``fired`` holds one flag (array) per guard.
        Returns ``(x, mode, kinds)`` with one kind index per guard (-1: none)."""
        c = mode[0]
        f = fired[0]
        new_c = xp.where(f, 1.0 - c, c)
        kind = xp.where(f, xp.where(c > 0.5, 1, 0), -1)
        return x, (new_c,), (kind,)

    # ---- physics ----------------------------------------------------------------------------
    @property
    def total_mass(self):
        return self.p.m_m + self.p.m_p

    def static_equilibrium(self) -> np.ndarray:
        p = self.p
        return np.array([p.S_f - p.g * self.total_mass / p.k, 0.0, 0.0, 0.0])

    def _potential(self, y, th):
        p = self.p
        d = min(y - p.S_f, 0.0)
        return self.total_mass * p.g * y - p.mlp * p.g * math.cos(th) + 0.5 * p.k * d * d

    def energy(self, x) -> float:
        p = self.p
        y, th, vy, w = (float(v) for v in x)
        T = 0.5 * self.total_mass * vy * vy + p.mlp * math.sin(th) * vy * w + 0.5 * p.I_star * w * w
        eq = self.static_equilibrium()
        return T + self._potential(y, th) - self._potential(eq[0], eq[1])

    def com_height(self, x) -> float:
        """[m] height of the centre of mass ``y_m - m_p l_p cos(theta)/M`` (eq 2.11)."""
        return float(x[0]) - self.p.mlp * math.cos(float(x[1])) / self.total_mass

    def spring_force(self, x, mode) -> float:
        p = self.p
        y, vy = float(x[0]), float(x[2])
        F = mode[0] * (p.k * (p.S_f - y) - p.b * vy)
        return max(F, 0.0) if p.clamp else F

    def _required_torque(self, x, mode):
        p = self.p
        y, th, vy, w = (float(v) for v in x)
        M = self.total_mass
        ay = (self.spring_force(x, mode) - M * p.g - p.mlp * math.cos(th) * w * w) / M
        return p.mlp * math.sin(th) * (ay + p.g)

    def sensor_truth(self, x) -> dict:
        """True quantities the sensors see: spinner angle, IR beam length [m] (straight down from
        ``mount_dz`` above ``y_m``), spring compression ``S_f - y_m`` [m]."""
        ir = self.cfg.sensors.ir
        y = float(x[0])
        return {'theta': float(x[1]), 'ir_distance': y + ir.mount_dz,
                'spring_compression': self.p.S_f - y}

    def observables(self, x, mode=None, duty=0.0):
        mode = self.initial_mode(x) if mode is None else mode
        out = self._base_observables(x, mode, duty)
        p = self.p
        y = float(x[0])
        eq = self.static_equilibrium()
        out.update(
            body_height=y, foot_clearance=y - p.S_f,
            com_height=self.com_height(x) - self.com_height(eq),
            body_x=0.0, body_tilt=0.0, in_contact=bool(mode[0] > 0.5),
            spring_force=self.spring_force(x, mode),
            xi=y - eq[0],                                         # eq 2.16
            y_g=self.com_height(x) - eq[0],                       # eq 2.11 (thesis's offset)
        )
        return out
