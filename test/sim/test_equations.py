"""Runtime right-hand sides against an independent sympy Lagrange derivation, and sign tests
that a flipped gravity, spring or torque sign would fail."""
import math

import numpy as np
import pytest

from iajr_sim.backend import SCALAR, VECTOR
from iajr_sim.basketball import BasketballModel
from iajr_sim.derivation import numeric_solver
from iajr_sim.fixed_pivot import FixedPivotModel
from iajr_sim.params import default_config
from iajr_sim.simulator import Simulator
from iajr_sim.spinner import stack_runtime
from iajr_sim.tapping import TappingModel

RNG = np.random.default_rng(20261213)


def _par(p, *names):
    return {n: getattr(p, n) for n in names}


def test_fixed_pivot_matches_lagrange():
    m = FixedPivotModel(default_config('fixed_pivot'))
    sol = numeric_solver('fixed_pivot')
    K = m.kernel(SCALAR)
    for _ in range(20):
        x = tuple(RNG.normal(size=2) * [3.0, 20.0])
        u = RNG.uniform(-120, 120)
        dx, _ = K.deriv(0.0, x, (), max(min(u, 100.0), -100.0))
        tau = m.motor_torque(x, max(min(u, 100.0), -100.0))
        ref = sol(_par(m.p, 'g', 'm_p', 'l_p', 'I_p'), x, 0.0, tau)
        assert dx[0] == x[1]
        assert dx[1] == pytest.approx(ref[0], rel=1e-10, abs=1e-10)


@pytest.mark.parametrize('I_p', [0.0, 0.0007])
def test_basketball_matches_lagrange(I_p):
    cfg = default_config('basketball').replace(**{'spinner.I_p': I_p})
    m = BasketballModel(cfg)
    sol = numeric_solver('basketball')
    K = m.kernel(SCALAR)
    par = _par(m.p, 'g', 'm_p', 'l_p', 'I_p', 'm_m', 'k', 'b', 'S_f')
    for i in range(30):
        x = tuple(RNG.normal(size=4) * [0.1, 3.0, 1.0, 30.0] + [0.12, 0, 0, 0])
        u = RNG.uniform(-100, 100)
        c = float(i % 2)
        dx, g = K.deriv(0.0, x, (c,), u)
        ref = sol(par, x, c, m.p.C1 * (m.p.C2 * u - m.p.R_g * x[3]))
        assert dx[:2] == x[2:]
        np.testing.assert_allclose(dx[2:], ref, rtol=1e-9, atol=1e-8)
        # guard sign: positive while the mode is consistent with the geometry
        assert (g[0] > 0) == ((x[0] < m.p.S_f) == (c == 1.0))


@pytest.mark.parametrize('friction_load', ['pivot_and_spring', 'pivot'])
def test_tapping_matches_lagrange(friction_load):
    cfg = default_config('tapping').replace(**{'body.friction_load': friction_load})
    m = TappingModel(cfg)
    sol = numeric_solver('tapping')
    p = m.p
    par = _par(p, 'g', 'm_p', 'l_p', 'I_p', 'm_m', 'I_m', 'l_m', 'h', 'd', 'h_m', 'k', 'b', 'S_f')
    for i in range(24):
        x = tuple(RNG.normal(size=6) * [0.1, 0.1, 3.0, 0.3, 2.0, 40.0] + [0, 0.2, 0, 0, 0, 0])
        u = RNG.uniform(-100, 100)
        c = float(i % 2)
        tau = p.C1 * (p.C2 * u - p.R_g * x[5])
        f = m.forces(x, (1.0, 1.0, c, 0.0), u)
        z = sol(par, x, c, tau, ('stuck',))
        np.testing.assert_allclose(f['accel'], z[:3], rtol=1e-8, atol=1e-8)
        assert f['F_t'] == pytest.approx(z[3], rel=1e-8, abs=1e-8)
        assert f['N'] == pytest.approx(z[4], rel=1e-8, abs=1e-8)
        s = 1.0 if i % 4 < 2 else -1.0
        f = m.forces(x, (0.0, s, c, 0.0), u)
        mu = p.mu_k if f['N_load'] >= 0.0 else 0.0
        z = sol(par, x, c, tau, ('sliding', s, mu, p.lump))
        np.testing.assert_allclose(f['accel'], z[:3], rtol=1e-8, atol=1e-8)
        assert f['N'] == pytest.approx(z[4], rel=1e-8, abs=1e-8)
        assert f['F_t'] == pytest.approx(z[3], rel=1e-8, abs=1e-8)


@pytest.mark.parametrize('robot', ['basketball', 'tapping'])
def test_vector_backend_equals_scalar(robot):
    cfgs = [default_config(robot).replace(**{'body.k': 1000.0 + 500.0 * i}) for i in range(5)]
    models = [BasketballModel(c) if robot == 'basketball' else TappingModel(c) for c in cfgs]
    p = stack_runtime([mm.p for mm in models])
    Kv = models[0].kernel(VECTOR, p)
    n = models[0].n
    X = RNG.normal(size=(5, n)) * 0.3 + models[0].static_equilibrium()
    modes = [(1.0,), (0.0,), (1.0,), (0.0,), (1.0,)] if robot == 'basketball' else \
        [(1.0, 1.0, 1.0, 0.0), (0.0, 1.0, 1.0, 0.0), (0.0, -1.0, 0.0, 0.0),
         (1.0, 1.0, 0.0, 1.0), (0.0, 1.0, 1.0, 1.0)]
    mv = tuple(np.array([mm[j] for mm in modes]) for j in range(len(modes[0])))
    u = np.array([10.0, -50.0, 100.0, 0.0, 70.0])
    dxv, gv = Kv.deriv(0.0, tuple(X[:, j] for j in range(n)), mv, u)
    for i, mdl in enumerate(models):
        dx, g = mdl.kernel(SCALAR).deriv(0.0, tuple(X[i]), modes[i], u[i])
        np.testing.assert_allclose([a[i] for a in dxv], dx, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose([a[i] for a in gv], g, rtol=1e-12, atol=1e-12)


# ---- sign tests ------------------------------------------------------------------------------

@pytest.mark.parametrize('robot', ['fixed_pivot', 'basketball', 'tapping'])
def test_static_equilibrium_is_an_equilibrium(robot):
    """Flipping gravity or the spring force moves the equilibrium: the derivative is no longer
    zero there."""
    sim = Simulator(default_config(robot))
    dx = sim.model.deriv(sim.x, sim.mode_state, 0.0)
    np.testing.assert_allclose(dx, 0.0, atol=1e-9)
    sim.step(2.0, 0.0)
    np.testing.assert_allclose(sim.x, sim.model.static_equilibrium(), atol=1e-9)


def test_basketball_equilibrium_height_eq_2_12():
    cfg = default_config('basketball')
    y0 = BasketballModel(cfg).static_equilibrium()[0]
    assert y0 == pytest.approx(0.125 - 9.81 * 1.8 / 1182.0)


def test_basketball_signs():
    cfg = default_config('basketball')
    m = BasketballModel(cfg)
    eq = m.static_equilibrium()
    # flight, spinner hanging at rest: free fall at exactly -g
    d = m.deriv([0.3, 0.0, 0.0, 0.0], (0.0,), 0.0)
    assert d[2] == pytest.approx(-9.81)
    # compressed below equilibrium: the spring pushes up
    assert m.deriv([eq[0] - 0.01, 0, 0, 0], (1.0,), 0.0)[2] > 0.0
    # spinner at the top spinning fast: centrifugal force lifts the body (M y'' = -Mg + m l w^2)
    d = m.deriv([0.3, math.pi, 0.0, 30.0], (0.0,), 0.0)
    assert d[2] == pytest.approx(-9.81 + 0.4 * 0.08 * 900.0 / 1.8, rel=1e-9)
    # in flight body and spinner fall together: no restoring torque on a spinner at rest.  With
    # eq 2.1's printed pivot term (-g + y'') instead of -(g + y'') it would feel -2 g.
    assert m.deriv([0.3, 0.5, 0.0, 0.0], (0.0,), 0.0)[3] == pytest.approx(0.0, abs=1e-12)
    # on the springs, gravity pulls a displaced spinner back down
    assert m.deriv([eq[0], 0.5, 0.0, 0.0], (1.0,), 0.0)[3] < 0.0
    # positive duty accelerates theta positive
    assert m.deriv(eq, (1.0,), 50.0)[3] > 0.0
    assert m.deriv(eq, (1.0,), -50.0)[3] < 0.0


def test_basketball_spring_frequency():
    """Small oscillation with the spinner held still: period 2 pi sqrt(M/k)."""
    cfg = default_config('basketball').replace(**{'body.b': 0.0})
    sim = Simulator(cfg, spinner='constant_speed', max_step=1e-3)
    x = sim.x
    x[0] -= 0.005
    sim.set_state(x)
    tr = sim.run(2.0, 0.0, dt=1e-3)
    y = tr.x[:, 0] - BasketballModel(cfg).static_equilibrium()[0]
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    period = np.mean(np.diff(tr.t[up]))
    assert period == pytest.approx(2 * math.pi * math.sqrt(1.8 / 1182.0), rel=2e-3)


def test_tapping_signs():
    cfg = default_config('tapping')
    m = TappingModel(cfg)
    eq = m.static_equilibrium()
    stuck_free = (1.0, 1.0, 0.0, 0.0)
    stuck_contact = (1.0, 1.0, 1.0, 0.0)
    # springs off the ground: gravity tips the nose down
    x = eq.copy()
    x[1] += 0.05
    x[2] -= 0.05
    assert m.deriv(x, stuck_free, 0.0)[4] < 0.0
    # pressed further onto the springs: they push the nose up
    x = eq.copy()
    x[1] -= 0.02
    x[2] += 0.02
    assert m.deriv(x, stuck_contact, 0.0)[4] > 0.0
    # motor torque: spinner forward
    d = m.deriv(eq, stuck_contact, 80.0)
    assert d[5] > 0.0
    # a flywheel-like spinner (inertia, hardly any arm): the body feels the reaction -tau
    fly = TappingModel(cfg.replace(**{'spinner.l_p': 1e-4, 'spinner.I_p': 0.01}))
    d = fly.deriv(fly.static_equilibrium(), stuck_contact, 80.0)
    assert d[5] > 0.0 and d[4] < 0.0
    # at rest the back pivot carries part of the weight, the springs the rest
    f = m.forces(eq, stuck_contact)
    W = (cfg.body.m_m + cfg.spinner.m_p) * 9.81
    assert f['N'] > 0.0 and f['F_s'] > 0.0
    assert f['N'] + f['F_s'] == pytest.approx(W, rel=1e-12)
    assert f['F_t'] == pytest.approx(0.0, abs=1e-12)


def test_tapping_equilibrium_torque_balance():
    """At rest: weight x lever = spring force x lever, spinner hanging vertically."""
    cfg = default_config('tapping')
    m = TappingModel(cfg)
    X, psi, th = m.static_equilibrium()[:3]
    assert th == pytest.approx(-psi)
    b = cfg.body
    h = b.h_m + b.h_p
    d = b.l_m + b.l_s
    W = (b.m_m + cfg.spinner.m_p) * cfg.g
    a = b.l_m * math.cos(psi) - h * math.sin(psi)
    xP = d * math.cos(psi) - b.h_m * math.sin(psi)
    yP = d * math.sin(psi) + b.h_m * math.cos(psi)
    assert W * a == pytest.approx(b.k * (b.S_f - yP) * xP, rel=1e-10)
    assert 0.2 < psi < 0.23   # nose up on 8.7 cm springs with a 3 mm frame height (Appendix)


def test_eq_2_15_change_of_variables_holds():
    """Thesis eq 2.15 (centre-of-mass form, used by the spring compensator of eqs 3.33-3.37)
    agrees with the model: y_g'' = -g + S_c F1 / M^2 and its theta'' expression."""
    cfg = default_config('basketball').replace(**{'spinner.I_p': 0.0004})
    m = BasketballModel(cfg)
    p = m.p
    M = p.m_m + p.m_p
    y0 = p.S_f - p.g * M / p.k
    for i in range(20):
        y, th, vy, w = RNG.normal(size=4) * [0.02, 2.0, 0.5, 20.0] + [0.11, 0, 0, 0]
        c = float(i % 2)
        u = RNG.uniform(-100, 100)
        tau = p.C1 * (p.C2 * u - p.R_g * w)
        ay, ath = m.deriv([y, th, vy, w], (c,), u)[2:]
        yg = y - y0 - p.mlp * math.cos(th) / M                    # eq 2.11
        vg = p.mlp * math.sin(th) * w / M + vy                     # eq 2.13
        ag = p.mlp * (math.cos(th) * w * w + math.sin(th) * ath) / M + ay   # eq 2.14
        F1 = M * (p.g * M - p.k * yg - p.b * vg) + p.mlp * (-p.k * math.cos(th)
                                                            + p.b * math.sin(th) * w)
        I2 = 2 * M / (2 * p.m_m * (p.I_p + p.l_p ** 2 * p.m_p)
                      + p.m_p * (2 * p.I_p + p.l_p ** 2 * p.m_p)
                      + p.l_p ** 2 * p.m_p ** 2 * math.cos(2 * th))
        assert ag == pytest.approx(-p.g + c * F1 / M ** 2, rel=1e-9, abs=1e-9)
        assert ath == pytest.approx(I2 * (tau + p.l_p ** 2 * p.m_p ** 2 * math.sin(2 * th) * w * w
                                          / (2 * M) - c * p.mlp * F1 * math.sin(th) / M ** 2),
                                    rel=1e-9, abs=1e-7)


def test_eq_2_2_reaction_force_corrected():
    """The spinner's vertical pull on the body, from the model's main-mass equation, is
    R_y = -m_p (g + y'' + l_p (cos th th'^2 + sin th th'')) (plain y'', ERRATA on eq 2.2), not
    the printed ... + Cos[2 th] y'' ..."""
    cfg = default_config('basketball')
    m = BasketballModel(cfg)
    p = m.p
    worst_printed = 0.0
    for _ in range(20):
        x = RNG.normal(size=4) * [0.02, 2.0, 0.5, 20.0] + [0.11, 0, 0, 0]
        y, th, vy, w = x
        ay, ath = m.deriv(x, (1.0,), 30.0)[2:]
        Fs = p.k * (p.S_f - y) - p.b * vy
        Ry_model = p.m_m * ay - Fs + p.m_m * p.g          # main mass: m_m y'' = F_s - m_m g + R_y
        Ry = -p.m_p * (p.g + ay + p.l_p * (math.cos(th) * w * w + math.sin(th) * ath))
        Ry_printed = -p.m_p * (p.g + p.l_p * math.cos(th) * w * w + math.cos(2 * th) * ay
                               + p.l_p * math.sin(th) * ath)
        assert Ry_model == pytest.approx(Ry, rel=1e-9, abs=1e-9)
        worst_printed = max(worst_printed, abs(Ry_model - Ry_printed))
    assert worst_printed > 1.0          # the printed form is off by newtons
