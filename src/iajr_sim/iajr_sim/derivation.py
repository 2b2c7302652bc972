"""Symbolic derivation of the equations of motion by Lagrange (sympy).

Independent of the hand-written runtime kernels: positions of the masses are written down, the
Lagrangian ``L = T - V`` is formed and the Euler-Lagrange equations

    d/dt dL/dq' - dL/dq = Q

are expanded into ``M(q) q'' = F(q, q', inputs)``.  Used by the tests (runtime right-hand sides
against this derivation) and by docs/physics.md.  Not imported at run time (sympy is slow to
import).
"""

from __future__ import annotations

import functools
from typing import List, Tuple

import sympy as sp

__all__ = ['lagrange', 'fixed_pivot_equations', 'basketball_equations', 'tapping_equations',
           'numeric_solver']


def lagrange(T, V, q: List[sp.Symbol], qd: List[sp.Symbol], Q: List[sp.Expr]
             ) -> Tuple[sp.Matrix, sp.Matrix]:
    """Return ``(M, F)`` with ``M q'' = F`` from kinetic energy ``T``, potential ``V`` and
    generalised non-conservative forces ``Q`` (symbols ``q``, ``qd``)."""
    L = T - V
    n = len(q)
    M = sp.zeros(n, n)
    F = sp.zeros(n, 1)
    for i in range(n):
        p_i = sp.diff(L, qd[i])
        for j in range(n):
            M[i, j] = sp.diff(p_i, qd[j])
        dtp_wo_acc = sum(sp.diff(p_i, q[j]) * qd[j] for j in range(n))
        F[i] = Q[i] + sp.diff(L, q[i]) - dtp_wo_acc
    return sp.simplify(M), F


S = sp.symbols
g, m_p, l_p, I_p, tau = S('g m_p l_p I_p tau', real=True)


@functools.lru_cache(maxsize=None)
def fixed_pivot_equations():
    th, w = S('theta theta_dot', real=True)
    T = sp.Rational(1, 2) * (I_p + m_p * l_p ** 2) * w ** 2
    V = -m_p * g * l_p * sp.cos(th)
    M, F = lagrange(T, V, [th], [w], [tau])
    return dict(q=[th], qd=[w], M=M, F=F, T=T, V=V)


@functools.lru_cache(maxsize=None)
def basketball_equations():
    """Main mass on a vertical guide at height ``y`` (spring attachment), spinner angle ``theta``
    from hanging down; spring-damper in contact (``c`` = 1 or 0)."""
    y, th, vy, w = S('y theta y_dot theta_dot', real=True)
    m_m, k, b, S_f, c = S('m_m k b S_f c', real=True)
    # positions: main mass (0, y); spinner mass (l_p sin th, y - l_p cos th)
    xs, ys = l_p * sp.sin(th), y - l_p * sp.cos(th)
    vxs = sp.diff(xs, th) * w
    vys = sp.diff(ys, y) * vy + sp.diff(ys, th) * w
    T = (sp.Rational(1, 2) * m_m * vy ** 2 + sp.Rational(1, 2) * m_p * (vxs ** 2 + vys ** 2)
         + sp.Rational(1, 2) * I_p * w ** 2)
    V = m_m * g * y + m_p * g * ys + c * sp.Rational(1, 2) * k * (S_f - y) ** 2
    Q = [-c * b * vy, tau]
    M, F = lagrange(T, V, [y, th], [vy, w], Q)
    return dict(q=[y, th], qd=[vy, w], M=M, F=F, T=T, V=V)


@functools.lru_cache(maxsize=None)
def tapping_equations():
    """Body pivoting about its back pivot ``(X, Y)`` with tilt ``psi``; body centre of mass and
    spinner pivot at body-frame ``(l_m, h)``; spinner angle ``theta`` relative to the body;
    vertical spring at body point ``(d, h_m)``.  Generalised forces include the ground forces
    ``F_t`` (horizontal) and ``N`` (vertical) at the back pivot."""
    X, Y, psi, th = S('X Y psi theta', real=True)
    vX, vY, vp, w = S('X_dot Y_dot psi_dot theta_dot', real=True)
    m_m, I_m, l_m, h, d, h_m, k, b, S_f, c, F_t, N = S(
        'm_m I_m l_m h d h_m k b S_f c F_t N', real=True)
    q = [X, Y, psi, th]
    qd = [vX, vY, vp, w]

    def body_point(ax, az):
        return (X + ax * sp.cos(psi) - az * sp.sin(psi), Y + ax * sp.sin(psi) + az * sp.cos(psi))

    def vel(pt):
        return tuple(sum(sp.diff(cmp, q[i]) * qd[i] for i in range(4)) for cmp in pt)

    G = body_point(l_m, h)
    Sm = (G[0] + l_p * sp.sin(psi + th), G[1] - l_p * sp.cos(psi + th))
    P = body_point(d, h_m)
    vG, vS, vP = vel(G), vel(Sm), vel(P)
    T = (sp.Rational(1, 2) * m_m * (vG[0] ** 2 + vG[1] ** 2) + sp.Rational(1, 2) * I_m * vp ** 2
         + sp.Rational(1, 2) * m_p * (vS[0] ** 2 + vS[1] ** 2)
         + sp.Rational(1, 2) * I_p * (vp + w) ** 2)
    V = m_m * g * G[1] + m_p * g * Sm[1] + c * sp.Rational(1, 2) * k * (P[1] - S_f) ** 2
    damp = -c * b * vP[1]                         # vertical damper force at P
    Q = [F_t + damp * sp.diff(P[1], X), N + damp * sp.diff(P[1], Y),
         damp * sp.diff(P[1], psi), tau]
    M, F = lagrange(T, V, q, qd, Q)
    return dict(q=q, qd=qd, M=M, F=F, T=T, V=V, P=P, G=G, S=Sm)


def numeric_solver(robot: str):
    """``f(params: dict, x, c, tau, mode)`` -> accelerations (and contact forces) from the
    symbolic equations, solved numerically.  ``mode`` for the tapping robot:
    ``('stuck',)`` or ``('sliding', s, mu, lump)``."""
    import numpy as np
    if robot == 'fixed_pivot':
        eq = fixed_pivot_equations()
        syms = eq['q'] + eq['qd'] + [g, m_p, l_p, I_p, tau]
        fM = sp.lambdify(syms, eq['M'], 'numpy')
        fF = sp.lambdify(syms, eq['F'], 'numpy')

        def solve(par, x, c, tq, mode=None):
            args = list(x) + [par['g'], par['m_p'], par['l_p'], par['I_p'], tq]
            return np.linalg.solve(np.array(fM(*args), float), np.array(fF(*args), float).ravel())
        return solve
    if robot == 'basketball':
        eq = basketball_equations()
        extra = S('m_m k b S_f c', real=True)
        syms = eq['q'] + eq['qd'] + [g, m_p, l_p, I_p, tau] + list(extra)
        fM = sp.lambdify(syms, eq['M'], 'numpy')
        fF = sp.lambdify(syms, eq['F'], 'numpy')

        def solve(par, x, c, tq, mode=None):
            args = list(x) + [par['g'], par['m_p'], par['l_p'], par['I_p'], tq,
                              par['m_m'], par['k'], par['b'], par['S_f'], c]
            return np.linalg.solve(np.array(fM(*args), float), np.array(fF(*args), float).ravel())
        return solve
    if robot == 'tapping':
        eq = tapping_equations()
        names = 'm_m I_m l_m h d h_m k b S_f c F_t N'
        extra = S(names, real=True)
        syms = eq['q'] + eq['qd'] + [g, m_p, l_p, I_p, tau] + list(extra)
        Fsym = eq['F']
        F0 = Fsym.subs({extra[-2]: 0, extra[-1]: 0})     # without ground forces
        fM = sp.lambdify(syms, eq['M'], 'numpy')
        fF = sp.lambdify(syms, F0, 'numpy')
        P_y = eq['P'][1]
        vPy = sum(sp.diff(P_y, qi) * qdi for qi, qdi in zip(eq['q'], eq['qd']))
        fyP = sp.lambdify(syms, P_y, 'numpy')
        fvP = sp.lambdify(syms, vPy, 'numpy')

        def solve(par, x, c, tq, mode=('stuck',)):
            X, psi, th, vX, vp, w = x
            state = [X, 0.0, psi, th, vX, 0.0, vp, w]
            args = state + [par['g'], par['m_p'], par['l_p'], par['I_p'], tq,
                            par['m_m'], par['I_m'], par['l_m'], par['h'], par['d'], par['h_m'],
                            par['k'], par['b'], par['S_f'], c, 0.0, 0.0]
            Mm = np.array(fM(*args), float)
            F = np.array(fF(*args), float).ravel()
            Fs = c * (-par['k'] * (fyP(*args) - par['S_f']) - par['b'] * fvP(*args))
            # unknown vector z = (X'', psi'', theta'', F_t, N); Y'' = 0
            A = np.zeros((5, 5))
            rhs = np.zeros(5)
            cols = [0, 2, 3]
            for r in range(4):
                A[r, :3] = Mm[r, cols]
                rhs[r] = F[r]
            A[0, 3] = -1.0      # ... = F + F_t  ->  M a - F_t = F
            A[1, 4] = -1.0
            if mode[0] == 'stuck':
                A[4, 0] = 1.0   # X'' = 0
            else:
                s, mu, lump = mode[1], mode[2], mode[3]
                # F_t + s mu (N + lump Fs) = 0
                A[4, 3] = 1.0
                A[4, 4] = s * mu
                rhs[4] = -s * mu * lump * Fs
            z = np.linalg.solve(A, rhs)
            return z
        return solve
    raise ValueError(robot)
