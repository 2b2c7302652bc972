"""Tapping robot: a body resting on its back legs and two front springs, hopping forward by its
spinner (thesis 1.2.3, eqs 2.5-2.10, 2.32, Appendix A.2).

Geometry and coordinates (docs/physics.md has a figure-like description):

* World: x forward, z up, ground at z = 0.  The back pivot (back legs' contact point) is at
  ``(X_m, 0)``; the body rotates about it by the tilt ``psi`` (positive nose up,
  counter-clockwise seen from the robot's right side, the motor side).
* Body frame (origin at the back pivot, x along the frame, z up): centre of mass of the body and
  spinner pivot at ``(l_m, h)`` with ``h = h_p + h_m`` (thesis eqs 2.7/2.32: the body's inertia
  about the pivot is ``I_m + (h^2 + l_m^2) m_m`` and gravity acts at that point); the springs hang
  from ``P = (d, h_m)``, ``d = l_m + l_s``.
* ``theta`` -- spinner angle relative to the body, from the body's down axis (what the encoder
  sees); the spinner mass is at ``pivot + l_p (sin(psi + theta), -cos(psi + theta))``.
* State ``x = (X_m, psi, theta, X_m', psi', theta')``.  The back pivot stays on the ground
  (``Y = 0``, the thesis's assumption) -- see "Normal force" below.

Springs: vertical, massless, attached at ``P``, frictionless feet (so the model is conservative
when ``b = 0``).  Their length is the height of ``P``, ``y_P = d sin(psi) + h_m cos(psi)``;
they touch while ``y_P < S_f`` and push with ``F_s = k (S_f - y_P) - b y_P'`` (vertical force at
``P``; torque about the pivot ``F_s x_P``, ``x_P = d cos(psi) - h_m sin(psi)``).  The thesis writes
the deflection ``(l_m + l_s) tan(psi) + h_m - S_f`` with the torque ``(l_m + l_s) F_s``: a spring
perpendicular to the frame whose foot slides on the ground, which is not conservative (the
ground reaction does work on the sliding foot); both agree to first order in ``psi`` (so the
linearisation of eq 2.33 is the same) and the IR sensor, looking along the body's down axis,
reads exactly the thesis's spring length ``d tan(psi) + h_m``.

Equations of motion: Lagrange with coordinates ``(X, Y, psi, theta)``, the constraint ``Y = 0``
and its multiplier ``N`` (normal force at the back pivot), and the horizontal ground force
``F_t`` at the pivot (``derivation.py`` derives them; a test checks this module against it)::

    M(q) q'' + c(q, q') = Q_gravity + Q_spring + (F_t, N, 0, tau)

Modes: ``stuck`` (``X' = 0``: unknowns ``psi'', theta'', F_t, N``) or ``sliding`` in direction
``s = +/-1`` (``F_t = -s mu_k N_load``: unknowns ``X'', psi'', theta'', N``), each with the
springs in contact or free: ``stuck_contact``, ``stuck_free``, ``sliding_contact``,
``sliding_free``.  ``N_load = N + F_s`` with ``body.friction_load: pivot_and_spring`` (the thesis,
eq 2.10: ``F_f = -(F_N + F_s cos psi) mu_k sgn X'``; our spring is vertical) or ``N_load = N``
with ``pivot``.  Switches (all located as events):

* stuck -> sliding when ``|F_t| > mu_s N_load`` (``slip``), in the direction the other forces
  push, ``s = -sgn F_t``;
* sliding -> when ``s X'`` reaches 0: ``X' := 0``, then stuck if ``|F_t| <= mu_s N_load``
  (``stick``), else sliding in the direction the forces push (``slip``) -- provided that slide
  really accelerates that way, else stuck.  The friction cone carries a rounding-level
  tolerance (1e-9 relative) so that at its boundary (``mu_k = mu_s``) the choice does not flip
  on the last bits.  No chattering: the guard of the new mode starts on its admissible side.
* spring ``touch_down`` / ``lift_off`` at ``y_P = S_f``.

Option ``back_pivot='pinned'`` keeps the back pivot stuck whatever the friction (the thesis's
case 1, the basis of eq 2.33).  With a very large ``mu`` the sliding mode can become
inconsistent (Painleve's paradox: sliding one way accelerates the other way); the simulator then
stops with ``SimulationError`` naming the friction guard rather than chattering.

Normal force: the thesis assumes the back never leaves the ground; thesis ch. 8 says the real
robot's back does.  This model keeps the back pivot on the ground (a bilateral constraint) and
**detects and reports** every interval where the constraint would have to pull (``N < 0``):
``pivot_lift`` / ``pivot_reload`` events, ``ground_truth()['pivot_lifted']``, and the
simulator's ``pivot_lift_count`` / ``pivot_lift_time``.  While ``N_load < 0`` sliding friction is
zero (Coulomb friction cannot push along the motion).  A free-flying back is an open point
(docs/physics.md).
"""

import math

import numpy as np
from scipy.optimize import brentq

from .spinner import RobotModel

__all__ = ['TappingModel']

# mode tuple: (stuck, direction, contact, lifted)
STUCK, SLIDING = 1.0, 0.0


class _Kernel:
    """Right-hand side ``deriv(t, x, mode, u) -> (dx, guards)`` for both backends.

    Guards (> 0 while the mode holds): spring (contact/free), friction (stuck: friction cone
    margin ``mu_s N_load - |F_t|``; sliding: ``s X'``), pivot (``N`` / ``-N``).
    """

    def __init__(self, xp, p, constant_speed):
        sin, cos, absf, where = xp.sin, xp.cos, xp.abs, xp.where
        scalar = xp.scalar
        g = p.g
        mm, mp, lp, Is = p.m_m, p.m_p, p.l_p, p.I_star
        M = mm + mp
        mlp = p.mlp
        Im, lm, h, d, hm = p.I_m, p.l_m, p.h, p.d, p.h_m
        r2 = lm * lm + h * h
        k, b, Sf = p.k, p.b, p.S_f
        mus, muk, lump = p.mu_s, p.mu_k, p.lump
        C1, C2, Rg = p.C1, p.C2, p.R_g
        clamp = bool(np.any(p.clamp))
        pinned = bool(np.any(p.pinned))
        maximum = xp.maximum
        fr = 0.0 if constant_speed else 1.0
        Mg = M * g

        def terms(x, c, u):
            X, psi, th, vX, vp, w = x
            sp, cp = sin(psi), cos(psi)
            st, ct = sin(th), cos(th)
            sphi = sp * ct + cp * st
            cphi = cp * ct - sp * st
            a = lm * cp - h * sp          # horizontal offset pivot -> centre of mass
            cz = lm * sp + h * cp         # vertical offset
            xP = d * cp - hm * sp
            yP = d * sp + hm * cp
            Fs = c * (k * (Sf - yP) - b * xP * vp)
            if clamp:
                Fs = maximum(Fs, 0.0)
            tau = C1 * (C2 * u - Rg * w)
            vphi = vp + w
            A = lm * st - h * ct
            B = lm * ct + h * st
            MXp = -M * cz + mlp * cphi
            MXt = mlp * cphi
            MYp = M * a + mlp * sphi
            MYt = mlp * sphi
            Mpt = mlp * A + Is
            Mpp = Im + M * r2 + 2.0 * mlp * A + Is
            vp2 = vp * vp
            vphi2 = vphi * vphi
            fX = M * a * vp2 + mlp * vphi2 * sphi
            fY = -Mg + Fs + M * cz * vp2 - mlp * vphi2 * cphi
            fp = -Mg * a - mlp * g * sphi + Fs * xP - mlp * B * (vphi2 - vp2)
            ft = -mlp * g * sphi + tau + mlp * B * vp2
            return (MXp, MXt, MYp, MYt, Mpt, Mpp, fX, fY, fp, ft, Fs, yP)

        def stuck(T):
            MXp, MXt, MYp, MYt, Mpt, Mpp, fX, fY, fp, ft, Fs, yP = T
            a21 = fr * Mpt
            a22 = fr * Is + (1.0 - fr)
            r2_ = fr * ft
            det = Mpp * a22 - Mpt * a21
            ap = (a22 * fp - Mpt * r2_) / det
            at = (Mpp * r2_ - a21 * fp) / det
            Ft = MXp * ap + MXt * at - fX
            N = MYp * ap + MYt * at - fY
            return ap, at, Ft, N, N + lump * Fs

        def slide(T, smu):
            MXp, MXt, MYp, MYt, Mpt, Mpp, fX, fY, fp, ft, Fs, yP = T
            L = lump * Fs
            P = MXp + smu * MYp
            Q = MXt + smu * MYt
            rX = fX + smu * (fY - L)
            b11 = Mpp - MXp * P / M
            b12 = Mpt - MXp * Q / M
            c1 = fp - MXp * rX / M
            b21 = fr * (Mpt - MXt * P / M)
            b22 = fr * (Is - MXt * Q / M) + (1.0 - fr)
            c2 = fr * (ft - MXt * rX / M)
            det = b11 * b22 - b12 * b21
            ap = (b22 * c1 - b12 * c2) / det
            at = (b11 * c2 - b21 * c1) / det
            aX = (rX - P * ap - Q * at) / M
            N = MYp * ap + MYt * at - fY
            return aX, ap, at, N, N + L

        def cone_tol(Ft, NL):
            # rounding-level tolerance on the friction cone: at its boundary (mu_k = mu_s) the
            # stick/slide choice must not flip on the last bits
            return 1e-9 * (absf(Ft) + mus * absf(NL)) + 1e-12

        def deriv(t, x, mode, u):
            st_, s, c, lf = mode
            T = terms(x, c, u)
            yP = T[11]
            vX, vp, w = x[3], x[4], x[5]
            if scalar:
                if st_ > 0.5:
                    ap, at, Ft, N, NL = stuck(T)
                    aX = 0.0
                    gf = mus * NL - absf(Ft) + cone_tol(Ft, NL)
                else:
                    aX, ap, at, N, NL = slide(T, s * muk)
                    if NL < 0.0:          # Coulomb friction cannot push along the motion
                        aX, ap, at, N, NL = slide(T, 0.0)
                    gf = s * vX
            else:
                ap1, at1, Ft, N1, NL1 = stuck(T)
                aX2, ap2, at2, N2, NL2 = slide(T, s * muk)
                aX3, ap3, at3, N3, NL3 = slide(T, 0.0 * s)
                neg = NL2 < 0.0
                aX2 = where(neg, aX3, aX2)
                ap2 = where(neg, ap3, ap2)
                at2 = where(neg, at3, at2)
                N2 = where(neg, N3, N2)
                isst = st_ > 0.5
                aX = where(isst, 0.0, aX2)
                ap = where(isst, ap1, ap2)
                at = where(isst, at1, at2)
                N = where(isst, N1, N2)
                gf = where(isst, mus * NL1 - absf(Ft) + cone_tol(Ft, NL1), s * vX)
            gs = (1.0 - 2.0 * c) * (yP - Sf)
            gp = (1.0 - 2.0 * lf) * N
            if pinned:                    # the back pivot never slides (thesis case 1)
                gf = 1.0 + 0.0 * gs
            return (vX, vp, w, aX, ap, at), (gs, gf, gp)

        def stuck_forces(t, x, c, u):
            """``(F_t, N, N_load)`` the stuck mode needs at ``x`` (any mode)."""
            ap, at, Ft, N, NL = stuck(terms(x, c, u))
            return Ft, N, NL

        def slide_accel(t, x, c, s, u):
            """``X''`` when sliding in direction ``s`` at ``x`` (kinetic friction, or none while
            the normal load is negative)."""
            T = terms(x, c, u)
            aX, ap, at, N, NL = slide(T, s * muk)
            aX0 = slide(T, 0.0 * s)[0]
            return where(NL < 0.0, aX0, aX)

        def forces(t, x, mode, u):
            """Contact forces and accelerations of the current mode (ground truth)."""
            st_, s, c, lf = mode
            T = terms(x, c, u)
            if st_ > 0.5:
                ap, at, Ft, N, NL = stuck(T)
                aX = 0.0
                mu = 0.0
            else:
                mu = muk
                aX, ap, at, N, NL = slide(T, s * muk)
                if NL < 0.0:
                    mu = 0.0
                    aX, ap, at, N, NL = slide(T, 0.0)
                Ft = -s * mu * NL
            return dict(F_t=Ft, N=N, N_load=NL, F_s=T[10], y_P=T[11], accel=(aX, ap, at),
                        terms=T)

        self.deriv = deriv
        self.stuck_forces = stuck_forces
        self.slide_accel = slide_accel
        self.cone_tol = cone_tol
        self.forces = forces
        self.mu_s = mus


class TappingModel(RobotModel):
    robot = 'tapping'
    coordinate_names = ('X_m', 'psi', 'theta')
    spinner_index = 2
    # faster dynamics (springs 49 rad/s, spinner up to 80 rad/s) and ill-conditioned slide stops
    default_max_step = 1e-3
    mode_fields = ('stuck', 'direction', 'contact', 'pivot_lifted')
    guard_names = ('spring', 'friction', 'pivot')
    event_kinds = ('touch_down', 'lift_off', 'stick', 'slip', 'pivot_lift', 'pivot_reload')

    def __init__(self, cfg, spinner='free', motor='on', back_pivot='coulomb'):
        if back_pivot not in ('coulomb', 'pinned'):
            raise ValueError(f"back_pivot must be 'coulomb' or 'pinned', got {back_pivot!r}")
        self.back_pivot = back_pivot
        super().__init__(cfg, spinner, motor)
        from .backend import SCALAR
        self._k = _Kernel(SCALAR, self.p, self.constant_speed)
        self._eq = self._solve_equilibrium()

    def runtime_params(self, cfg):
        p = super().runtime_params(cfg)
        bp = cfg.body
        p.m_m, p.I_m, p.l_m, p.h_m = bp.m_m, bp.I_m, bp.l_m, bp.h_m
        p.h = bp.h_p + bp.h_m
        p.d = bp.l_m + bp.l_s
        p.k, p.b, p.S_f, p.mu_s, p.mu_k = bp.k, bp.b, bp.S_f, bp.mu_s, bp.mu_k
        p.lump = 1.0 if bp.friction_load == 'pivot_and_spring' else 0.0
        p.clamp = 1.0 if bp.spring_tension == 'clamp' else 0.0
        p.pinned = 1.0 if self.back_pivot == 'pinned' else 0.0
        return p

    def kernel(self, xp, p=None):
        return _Kernel(xp, self.p if p is None else p, self.constant_speed)

    # ---- modes ------------------------------------------------------------------------------
    def mode_name(self, mode) -> str:
        st = 'stuck' if mode[0] > 0.5 else 'sliding'
        return st + ('_contact' if mode[2] > 0.5 else '_free')

    def mode_names(self, mode, N: int) -> np.ndarray:
        st = np.broadcast_to(mode[0], (N,)) > 0.5
        c = np.broadcast_to(mode[2], (N,)) > 0.5
        return np.where(st, np.where(c, 'stuck_contact', 'stuck_free'),
                        np.where(c, 'sliding_contact', 'sliding_free'))

    def initial_mode(self, x, duty: float = 0.0) -> tuple:
        x = tuple(float(v) for v in x)
        yP = self.spring_attachment_height(x)
        vyP = self._xP(x[1]) * x[4]
        c = 1.0 if (yP < self.p.S_f or (yP == self.p.S_f and vyP <= 0.0)) else 0.0
        Ft, N, NL = self._k.stuck_forces(0.0, x, c, duty)
        if x[3] != 0.0 and self.back_pivot == 'pinned':
            raise ValueError('back_pivot=pinned needs X_m_dot = 0, got %r' % x[3])
        if x[3] != 0.0:
            mode = (SLIDING, math.copysign(1.0, x[3]), c, 0.0)
        elif self.back_pivot == 'pinned' or self.p.mu_s * NL - abs(Ft) >= 0.0:
            mode = (STUCK, 1.0, c, 0.0)
        else:
            mode = (SLIDING, -1.0 if Ft > 0.0 else 1.0, c, 0.0)
        N = self._k.forces(0.0, x, mode, duty)['N']
        return mode[:3] + (1.0 if N < 0.0 else 0.0,)

    def transition(self, xp, p, t, x, mode, u, fired, kernel):
        st, s, c, lf = mode
        f_s, f_f, f_p = fired
        where = xp.where
        # springs
        c_new = where(f_s, 1.0 - c, c)
        k_s = where(f_s, where(c > 0.5, 1, 0), -1)
        # friction
        was_stuck = st > 0.5
        stop = f_f & ~was_stuck if not xp.scalar else (f_f and not was_stuck)
        vX = where(stop, 0.0, x[3])
        x = (x[0], x[1], x[2], vX, x[4], x[5])
        Ft, N, NL = kernel.stuck_forces(t, x, c_new, u)
        feasible = p.mu_s * NL - xp.abs(Ft) + kernel.cone_tol(Ft, NL) >= 0.0
        push = where(Ft > 0.0, -1.0, where(Ft < 0.0, 1.0, -s))
        # a slide must really accelerate the way it is meant to go; if it would not, sticking
        # is the consistent choice at a slide stop (friction-cone boundary, Painleve-like cases)
        consistent = push * kernel.slide_accel(t, x, c_new, push, u) > 0.0
        if xp.scalar:
            to_stick = stop and (feasible or not consistent)
        else:
            to_stick = stop & (feasible | ~consistent)
        st_new = where(f_f, where(to_stick, 1.0, 0.0), st)
        s_new = where(f_f, where(to_stick, s, push), s)
        k_f = where(f_f, where(to_stick, 2, 3), -1)
        # pivot normal force (report only: the dynamics keep the pivot on the ground)
        lf_new = where(f_p, 1.0 - lf, lf)
        k_p = where(f_p, where(lf > 0.5, 5, 4), -1)
        return x, (st_new, s_new, c_new, lf_new), (k_s, k_f, k_p)

    # ---- geometry ---------------------------------------------------------------------------
    def _xP(self, psi):
        p = self.p
        return p.d * math.cos(psi) - p.h_m * math.sin(psi)

    def spring_attachment_height(self, x) -> float:
        """[m] height ``y_P`` of the spring attachment point above the ground."""
        p = self.p
        psi = float(x[1])
        return p.d * math.sin(psi) + p.h_m * math.cos(psi)

    def spring_length_thesis(self, x) -> float:
        """[m] the thesis's spring length ``(l_m + l_s) tan(psi) + h_m`` (eq 2.10's
        ``Delta_s + S_f``): the distance from ``P`` to the ground along the body's down axis."""
        p = self.p
        return p.d * math.tan(float(x[1])) + p.h_m

    def com_height(self, x) -> float:
        p = self.p
        psi, th = float(x[1]), float(x[2])
        cz = p.l_m * math.sin(psi) + p.h * math.cos(psi)
        return cz - p.mlp / (p.m_m + p.m_p) * math.cos(psi + th)

    def com_x(self, x) -> float:
        p = self.p
        X, psi, th = float(x[0]), float(x[1]), float(x[2])
        a = p.l_m * math.cos(psi) - p.h * math.sin(psi)
        return X + a + p.mlp / (p.m_m + p.m_p) * math.sin(psi + th)

    # ---- physics ----------------------------------------------------------------------------
    def _solve_equilibrium(self):
        p = self.p
        M = p.m_m + p.m_p
        # touch-down tilt: d sin(psi) + h_m cos(psi) = S_f
        R = math.hypot(p.d, p.h_m)
        if p.S_f >= R:
            raise ValueError('tapping geometry: the springs (S_f) are longer than the frame can '
                             'reach (hypot(l_m + l_s, h_m)); no resting position on the springs')
        psi_td = math.asin(p.S_f / R) - math.atan2(p.h_m, p.d)

        def torque(psi):
            a = p.l_m * math.cos(psi) - p.h * math.sin(psi)
            yP = p.d * math.sin(psi) + p.h_m * math.cos(psi)
            Fs = p.k * max(p.S_f - yP, 0.0)
            return -M * p.g * a + Fs * self._xP(psi)

        lo = psi_td - 0.5
        if not (torque(lo) > 0.0 and torque(psi_td) <= 0.0):
            raise ValueError('tapping geometry: no static equilibrium on the springs between '
                             f'psi={lo:.3f} and {psi_td:.3f} rad (centre of mass beyond the '
                             'springs, or springs too weak)')
        psi = brentq(torque, lo, psi_td, xtol=1e-15, rtol=1e-15, maxiter=200)
        x = np.array([0.0, psi, -psi, 0.0, 0.0, 0.0])
        mode = (STUCK, 1.0, 1.0, 0.0)
        f = self._k.forces(0.0, tuple(x), mode, 0.0)
        if f['N'] < 0.0:
            raise ValueError(f"tapping geometry: at rest the back pivot would have to pull "
                             f"(N = {f['N']:.3f} N): centre of mass ahead of the springs")
        return x

    def static_equilibrium(self) -> np.ndarray:
        """At rest on back pivot and springs, spinner hanging vertically: ``theta = -psi``."""
        return self._eq.copy()

    def _mass3(self, x):
        p = self.p
        M = p.m_m + p.m_p
        psi, th = float(x[1]), float(x[2])
        phi = psi + th
        cz = p.l_m * math.sin(psi) + p.h * math.cos(psi)
        A = p.l_m * math.sin(th) - p.h * math.cos(th)
        MXp = -M * cz + p.mlp * math.cos(phi)
        MXt = p.mlp * math.cos(phi)
        Mpt = p.mlp * A + p.I_star
        Mpp = p.I_m + M * (p.l_m ** 2 + p.h ** 2) + 2.0 * p.mlp * A + p.I_star
        return np.array([[M, MXp, MXt], [MXp, Mpp, Mpt], [MXt, Mpt, p.I_star]])

    def _potential(self, x):
        p = self.p
        M = p.m_m + p.m_p
        psi, th = float(x[1]), float(x[2])
        cz = p.l_m * math.sin(psi) + p.h * math.cos(psi)
        dlt = min(self.spring_attachment_height(x) - p.S_f, 0.0)
        return M * p.g * cz - p.mlp * p.g * math.cos(psi + th) + 0.5 * p.k * dlt * dlt

    def energy(self, x) -> float:
        v = np.asarray(x, dtype=float)[3:]
        return float(0.5 * v @ self._mass3(x) @ v + self._potential(x) - self._potential(self._eq))

    def forces(self, x, mode, duty=0.0):
        """Contact forces at state ``x`` in ``mode``: dict with ``F_t`` (horizontal ground force
        on the back pivot, forward positive), ``N`` (normal force at the back pivot),
        ``N_load`` (Coulomb normal load), ``F_s`` (spring force), ``y_P``, ``accel``."""
        return self._k.forces(0.0, tuple(float(v) for v in x), mode, float(duty))

    def _required_torque(self, x, mode):
        p = self.p
        f = self.forces(x, mode, 0.0)
        aX, ap, at = f['accel']
        T = f['terms']
        MXt, Mpt, ft_wo = T[1], T[4], T[9] - p.C1 * (p.C2 * 0.0 - p.R_g * float(x[5]))
        return MXt * aX + Mpt * ap - ft_wo

    def sensor_truth(self, x) -> dict:
        """True quantities the sensors see: spinner angle (relative to the body), IR beam length
        [m] along the body's down axis from ``(d + mount_dx, h_m + mount_dz)`` in the body frame
        (``mount_dx = mount_dz = 0``: the thesis's spring length ``d tan(psi) + h_m``), spring
        compression ``S_f - y_P`` [m]."""
        ir = self.cfg.sensors.ir
        psi = float(x[1])
        yP = self.spring_attachment_height(x)
        cp = math.cos(psi)
        h_mount = yP + ir.mount_dz * cp + ir.mount_dx * math.sin(psi)
        return {'theta': float(x[2]), 'ir_distance': h_mount / cp if cp > 1e-9 else math.inf,
                'spring_compression': self.p.S_f - yP}

    def observables(self, x, mode=None, duty=0.0):
        mode = self.initial_mode(x, duty) if mode is None else mode
        out = self._base_observables(x, mode, duty)
        p = self.p
        f = self.forces(x, mode, duty)
        yP = f['y_P']
        out.update(
            body_height=yP, foot_clearance=yP - p.S_f,
            com_height=self.com_height(x) - self.com_height(self._eq),
            body_x=float(x[0]), body_tilt=float(x[1]), in_contact=bool(mode[2] > 0.5),
            normal_force=float(f['N']), friction_force=float(f['F_t']),
            normal_load=float(f['N_load']), spring_force=float(f['F_s']),
            stuck=bool(mode[0] > 0.5), slide_direction=0 if mode[0] > 0.5 else int(mode[1]),
            pivot_lifted=bool(f['N'] < 0.0),
            spring_length=self.spring_length_thesis(x),
            com_x=self.com_x(x),
        )
        return out
