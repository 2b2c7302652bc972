"""Basketball-robot model variants that reproduce the thesis's *simulation set-ups* (study use only;
the physics of record is ``iajr_sim.basketball``).

* ``spring='attached'`` -- the spring never leaves the ground (thesis 4.2.1: "while it is in
  contact with the springs, meaning it never jumps", Figs 4.5-4.10): the contact mode holds for
  every ``y_m``, the spring pulls in tension beyond ``S_f``.
* ``pivot='printed'`` -- eq 2.1 exactly as printed: the pivot acceleration enters the spinner
  equation as ``(-g + y'')``, i.e. ``I* theta'' = tau - m_p g l_p sin(theta) + m_p l_p sin(theta)
  y_m''``; the correct Lagrange form (iajr_sim) has ``-(g + y_m'')``.  The body equation is
  unchanged (eqs 2.2/2.4), so the coupled mass matrix is not symmetric and the model does not
  conserve energy: it exists to test which sign the thesis's own simulations used (docs/control.md,
  "sign verdict").

Both share the body equation ``M y'' + m_p l_p sin(theta) theta'' = S_c F_s - M g - m_p l_p
cos(theta) theta'^2`` with iajr_sim.basketball.
"""

from __future__ import annotations

import math

from iajr_sim.basketball import BasketballModel

__all__ = ['ThesisBasketball', 'make_thesis_model']


class _Kernel:
    def __init__(self, xp, p, pivot_sign: float, attached: bool):
        sin, cos = xp.sin, xp.cos
        g, Is, mlp = p.g, p.I_star, p.mlp
        M = p.m_m + p.m_p
        Mg = M * g
        mglp = mlp * g
        k, b, Sf = p.k, p.b, p.S_f
        C1, C2, Rg = p.C1, p.C2, p.R_g
        sg = float(pivot_sign)        # +1: correct (symmetric); -1: eq 2.1 as printed
        att = 1.0 if attached else 0.0

        def deriv(t, x, mode, u):
            y, th, vy, w = x
            c = mode[0]
            s = sin(th)
            Fs = c * (k * (Sf - y) - b * vy)
            r1 = Fs - Mg - mlp * cos(th) * w * w
            a12 = mlp * s
            r2 = C1 * (C2 * u - Rg * w) - mglp * s
            # [[M, a12], [sg a12, Is]] [y'', th''] = [r1, r2]
            idet = 1.0 / (M * Is - sg * a12 * a12)
            ay = (Is * r1 - a12 * r2) * idet
            aw = (M * r2 - sg * a12 * r1) * idet
            gd = (1.0 - att) * (1.0 - 2.0 * c) * (y - Sf) + att * (1.0 + 0.0 * y)
            return (vy, w, ay, aw), (gd,)

        def state_guards(t, x, mode):
            return ((1.0 - att) * (1.0 - 2.0 * mode[0]) * (x[0] - Sf) + att * (1.0 + 0.0 * x[0]),)
        self.deriv = deriv
        self.state_guards = state_guards
        self.state_guard_components = (0,)


class ThesisBasketball(BasketballModel):
    """``BasketballModel`` with the thesis's simulation set-up options (module docstring)."""

    def __init__(self, cfg, pivot: str = 'correct', spring: str = 'unilateral', **kw):
        if pivot not in ('correct', 'printed'):
            raise ValueError(f"pivot must be correct or printed, got {pivot!r}")
        if spring not in ('unilateral', 'attached'):
            raise ValueError(f"spring must be unilateral or attached, got {spring!r}")
        super().__init__(cfg, **kw)
        self.pivot = pivot
        self.attached = spring == 'attached'
        if self.constant_speed:
            raise ValueError('ThesisBasketball does not support spinner=constant_speed')

    def initial_mode(self, x):
        if self.attached:
            return (1.0,)
        return super().initial_mode(x)

    def kernel(self, xp, p=None):
        return _Kernel(xp, self.p if p is None else p, 1.0 if self.pivot == 'correct' else -1.0,
                       self.attached)

    def energy(self, x) -> float:
        if not self.attached:
            return super().energy(x)
        p = self.p
        y, th, vy, w = (float(v) for v in x)
        M = self.total_mass
        T = 0.5 * M * vy * vy + p.mlp * math.sin(th) * vy * w + 0.5 * p.I_star * w * w
        eq = self.static_equilibrium()

        def V(yy, tt):
            return M * p.g * yy - p.mlp * p.g * math.cos(tt) + 0.5 * p.k * (yy - p.S_f) ** 2
        return T + V(y, th) - V(eq[0], eq[1])


def make_thesis_model(cfg, pivot: str = 'correct', spring: str = 'unilateral'):
    """The physics model of record when both options are the defaults, else the variant."""
    if pivot == 'correct' and spring == 'unilateral':
        return BasketballModel(cfg)
    return ThesisBasketball(cfg, pivot=pivot, spring=spring)

