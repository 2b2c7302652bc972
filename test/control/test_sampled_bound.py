"""Sampled-data stability bound of the spinner-speed loop (issue 4: refuse a lambda beyond it,
test at the bound +/- a margin, stable just inside in simulation)."""
import math

import numpy as np
import pytest

from iajr_control.controller import Controller, ControllerSettings, GainError
from iajr_control.loops import run_sampled
from iajr_control.plant import effective_a1_range, spinner_plant
from iajr_control.sampled import (closed_loop_matrix, exact_velocity_bound, sampled_bound,
                                  spectral_radius, stability_bound,
                                  stability_bound_closed_form)

MARGIN = 0.10


@pytest.mark.parametrize('a1,a2,h', [(0.021, 2.98, 0.01), (0.166, 1.206, 0.01),
                                     (0.05, 1.0, 0.002), (0.3, 3.0, 0.02)])
def test_closed_form_matches_eigenvalues(a1, a2, h):
    """The Jury closed form (zero latency) is where the spectral radius crosses 1."""
    b = stability_bound_closed_form(a1, a2, h)
    assert stability_bound(a1, a2, h) == pytest.approx(b, rel=1e-6)
    assert spectral_radius(a1, a2, 0.999 * b, h) < 1.0 < spectral_radius(a1, a2, 1.001 * b, h)


def test_matrix_is_the_zoh_discretisation():
    """One period of the matrix equals integrating a1 w' + a2 w = u with u held, and the
    backward difference of the integrated angle."""
    a1, a2, h, lam = 0.1, 1.5, 0.01, 3.0
    A = closed_loop_matrix(a1, a2, lam, h, latency=0.0)
    w0, what0 = 2.0, 1.0
    u = (a2 - lam) * what0
    n = 20000
    dt = h / n
    w, th = w0, 0.0
    for _ in range(n):          # midpoint rule, fine enough
        wm = w + 0.5 * dt * (u - a2 * w) / a1
        th += dt * wm
        w += dt * (u - a2 * wm) / a1
    z1 = A @ np.array([w0, what0, 0.0])
    assert z1[0] == pytest.approx(w, rel=1e-6)
    assert z1[1] == pytest.approx(th / h, rel=1e-6)


def test_exact_velocity_bound_formula():
    a1, a2, h = 0.021, 2.98, 0.01
    p = math.exp(-a2 * h / a1)
    lam = exact_velocity_bound(a1, a2, h)
    # first-order loop e_{k+1} = (p + (1 - p)(1 - lam/a2)) e_k: the pole reaches -1
    assert p + (1.0 - p) * (1.0 - lam / a2) == pytest.approx(-1.0, abs=1e-12)


def test_latency_lowers_the_bound(bb_cfg):
    b0 = sampled_bound(bb_cfg, 100.0, latency=0.0).bound
    b1 = sampled_bound(bb_cfg, 100.0, latency=0.01).bound
    assert b1 < b0
    assert sampled_bound(bb_cfg, 400.0).bound > b1       # faster control allows more gain


def test_thesis_basketball_gains_are_refused_at_100hz(bb_cfg):
    """lambda = 10 and 280 (thesis 4.2) lie beyond the bound with a one-period latency."""
    b = sampled_bound(bb_cfg, 100.0).bound
    assert b < 10.0
    for lam in (10.0, 280.0):
        with pytest.raises(GainError) as exc:
            Controller(bb_cfg, ControllerSettings(mode='control', omega_d=25.7, lam=lam))
        assert f'{b:.4g}' in str(exc.value)
        assert exc.value.bound == pytest.approx(b)


def test_effective_inertia_range(bb_cfg, fixed_cfg):
    lo, hi = effective_a1_range(bb_cfg)
    p = spinner_plant(bb_cfg)
    s, body = bb_cfg.spinner, bb_cfg.body
    assert hi == pytest.approx(p.a1)
    assert lo == pytest.approx(p.a1 * (1.0 - s.m_p / (body.m_m + s.m_p)), rel=1e-9)  # I_p = 0
    assert effective_a1_range(fixed_cfg) == (pytest.approx(spinner_plant(fixed_cfg).a1),) * 2


def _speed_loop(cfg, lam, latency, check=True, duration=3.0, omega_d=5.0):
    p = spinner_plant(cfg)
    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=omega_d, lam=lam,
                                             latency=latency, phi0=(p.a2, p.a3, p.a4),
                                             check_gain=check, compensator='none'))
    r = run_sampled(cfg, ctl, duration, x0=[0.0, omega_d])    # at speed: small initial error
    w = r.extra['spinner_velocity']
    return r.t, w, ctl


@pytest.mark.parametrize('latency', [0.0, 0.01])
def test_bound_plus_minus_margin_in_simulation(fixed_cfg, latency):
    """Fixed pivot through the simulated hardware (encoder counts, own speed estimate), started
    at speed: 10 % inside the bound the speed stays settled without saturating; 10 % outside
    the controller refuses the gain, and forced anyway the loop oscillates until the duty
    saturates, with a speed error several times larger."""
    b = sampled_bound(fixed_cfg, 100.0, latency=latency).bound
    t, w, ctl = _speed_loop(fixed_cfg, (1 - MARGIN) * b, latency)
    late = t > 1.0
    inside = np.max(np.abs(w[late] - 5.0))
    assert inside < 0.6                                    # encoder resolution: 0.15 rad/s
    assert ctl.n_saturated == 0
    with pytest.raises(GainError):
        Controller(fixed_cfg, ControllerSettings(mode='control', lam=(1 + MARGIN) * b,
                                                 latency=latency))
    t, w, ctl = _speed_loop(fixed_cfg, (1 + MARGIN) * b, latency, check=False)
    outside = np.max(np.abs(w[late] - 5.0))
    assert ctl.n_saturated > 50
    assert outside > 2.5 and outside > 5.0 * inside
