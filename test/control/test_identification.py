"""Off-line spinner identification (thesis 3.2): convergence with the Lemma-1 sign in the time
the averaged analysis predicts, divergence with the printed sign (eq 3.14), the faster RLS
estimator, and the identification file."""
import math

import numpy as np
import pytest

from iajr_control.continuous import GradientIdentificationCT
from iajr_control.controller import Controller, ControllerSettings
from iajr_control.identification import (THESIS_INITIAL_ESTIMATES, GradientEstimator,
                                         Identification, gradient_time_constants,
                                         load_identification, predict_convergence,
                                         save_identification)
from iajr_control.loops import run_continuous, run_sampled
from iajr_control.plant import spinner_plant

# thesis 4.1
WD, LAM, G1, G2 = 5.0, 10.0, 0.02, 0.2


def _settle(t, rel, tol=0.02):
    bad = np.nonzero(np.abs(rel) > tol)[0]
    return t[0] if bad.size == 0 else (math.inf if bad[-1] + 1 >= len(t) else t[bad[-1] + 1])


def test_plant_coefficients(fixed_cfg):
    """eq 3.4 with R_g for g: a2 = 1.165 %/(rad/s) at 12 V is the Maxon speed constant that
    thesis 6.1 quotes; a3, a4 absorb the encoder offset (eq 3.2)."""
    p12 = spinner_plant(fixed_cfg.replace(**{'motor.V_b': 12.0}))
    assert p12.a2 == pytest.approx(1.165, rel=2e-3)
    p = spinner_plant(fixed_cfg)
    s, m = fixed_cfg.spinner, fixed_cfg.motor
    assert p.delta_theta == pytest.approx(s.delta_theta)
    assert p.gravity_amplitude == pytest.approx(s.m_p * 9.81 * s.l_p / (m.C1 * m.C2))


def test_time_constants_of_the_thesis_gains(fixed_cfg):
    """tau2 = lambda/(gamma1 omega_d^2) = 20 s and tau34 ~ 2 lambda/gamma2 = 100 s: a 2 %
    band from a zero estimate takes ln(50) tau34 ~ 390 s, not the ~90-100 s of thesis 4.1."""
    a1 = spinner_plant(fixed_cfg).a1
    tc = gradient_time_constants(a1, LAM, G1, G2, WD)
    assert tc['tau2'] == pytest.approx(20.0)
    assert tc['tau34'] == pytest.approx(2.0 * (LAM ** 2 + (a1 * WD) ** 2) / (G2 * LAM))
    assert tc['tau34'] > 2.0 * LAM / G2
    assert math.log(50.0) * tc['tau34'] > 350.0


@pytest.fixture(scope='module')
def gradient_runs(fixed_cfg):
    """Continuous-time runs from the three initial conditions of thesis 6.1 (700 s each,
    ~3 s of wall time each: the convergence takes several hundred seconds)."""
    out = {}
    for color, phi0 in THESIS_INITIAL_ESTIMATES.items():
        law = GradientIdentificationCT(fixed_cfg, WD, LAM, G1, G2, phi0)
        out[color] = run_continuous(fixed_cfg, law, 700.0, dt=0.5, max_step=0.02)
    return out


@pytest.mark.parametrize('color', list(THESIS_INITIAL_ESTIMATES))
def test_gradient_converges_in_the_predicted_time(fixed_cfg, gradient_runs, color):
    p = spinner_plant(fixed_cfg)
    true = np.array([p.a2, p.a3, p.a4])
    r = gradient_runs[color]
    rel = (r.extra['z'] - true) / np.abs(true)
    t_sim = max(_settle(r.t, rel[:, i]) for i in range(3))
    pred = predict_convergence(p, THESIS_INITIAL_ESTIMATES[color], LAM, G1, G2, WD)
    assert np.all(np.abs(rel[-1]) < 0.02)                      # converged to the true values
    assert 0.85 * pred['t_all'] <= t_sim <= 1.1 * pred['t_all']   # ... when predicted
    assert pred['t_all'] > 250.0                                 # not in ~100 s (thesis 4.1)


def test_printed_sign_diverges(fixed_cfg):
    """Eq 3.14 as printed (phi~' = +gamma e f): the estimates run away from the true values."""
    p = spinner_plant(fixed_cfg)
    true = np.array([p.a2, p.a3, p.a4])
    law = GradientIdentificationCT(fixed_cfg, WD, LAM, G1, G2, (0, 0, 0), law='printed')
    r = run_continuous(fixed_cfg, law, 150.0, dt=0.5, max_step=0.02)
    err = np.abs(r.extra['z'] - true) / np.abs(true)
    assert np.max(err[-1]) > 2.0                                  # > 200 % off
    assert np.max(err[-1]) > 2.0 * np.max(err[0])                 # worse than the start
    good = GradientEstimator(G1, G2, law='lemma1')
    bad = GradientEstimator(G1, G2, law='printed')
    # spinner too slow (e < 0) at positive speed: the damping estimate must grow
    assert good.rate(-1.0, 5.0, 0.0)[0] > 0.0 > bad.rate(-1.0, 5.0, 0.0)[0]


@pytest.mark.parametrize('color', list(THESIS_INITIAL_ESTIMATES))
def test_rls_reaches_2_percent_within_30_s(fixed_cfg, color):
    """The faster estimator in the sampled loop (simulated hardware, 100 Hz, encoder counts)."""
    p = spinner_plant(fixed_cfg)
    true = np.array([p.a2, p.a3, p.a4])
    ctl = Controller(fixed_cfg, ControllerSettings(mode='identify', omega_d=WD, lam=LAM,
                                                   estimator='rls',
                                                   phi0=THESIS_INITIAL_ESTIMATES[color]))
    r = run_sampled(fixed_cfg, ctl, 30.0)
    Z = np.stack([r.extra[n] for n in ('a2', 'a3', 'a4')], axis=1)
    rel = (Z - true) / np.abs(true)
    assert max(_settle(r.t, rel[:, i]) for i in range(3)) < 30.0
    assert np.all(np.abs(rel[-1]) < 0.02)


def test_sampled_gradient_follows_the_continuous_law(fixed_cfg, gradient_runs):
    """The node's discrete gradient law (10 ms Euler steps, thesis 6.1) tracks the continuous
    one: after 150 s (the thesis run) a2^ is within 2 % and a3^, a4^ have
    come about as far (remaining error within 30 % of the continuous law's)."""
    ctl = Controller(fixed_cfg, ControllerSettings(mode='identify', omega_d=WD, lam=LAM))
    r = run_sampled(fixed_cfg, ctl, 150.0)
    p = spinner_plant(fixed_cfg)
    rc = gradient_runs['blue']
    i = int(np.searchsorted(rc.t, 150.0))
    zc = rc.extra['z'][i]
    zs = np.array([r.extra[n][-1] for n in ('a2', 'a3', 'a4')])
    assert zs[0] == pytest.approx(p.a2, rel=0.02)
    true = np.array([p.a3, p.a4])
    ratio = (true - zs[1:]) / (true - zc[1:])         # remaining error, sampled / continuous
    assert np.all((ratio > 0.7) & (ratio < 1.3))


def test_identification_file_roundtrip(tmp_path):
    ident = Identification(1.2, 13.6, 6.5, robot='fixed_pivot', estimator='rls', a1=0.17,
                           conditions={'omega_d': 5.0})
    path = tmp_path / 'id.yaml'
    save_identification(path, ident)
    back = load_identification(path)
    assert (back.a2, back.a3, back.a4, back.a1) == (1.2, 13.6, 6.5, 0.17)
    assert back.delta_theta == pytest.approx(math.atan2(6.5, 13.6))
    path.write_text('identification: {a2: 1.0, a3: .nan, a4: 1.0}\n')
    with pytest.raises(ValueError, match='identification.a3'):
        load_identification(path)
    with pytest.raises(ValueError, match='cannot read'):
        load_identification(tmp_path / 'missing.yaml')


def test_identification_save_is_atomic(tmp_path, monkeypatch):
    """An interrupted save leaves the previous file intact and no temporary file behind."""
    import os
    path = tmp_path / 'sub' / 'id.yaml'
    save_identification(path, Identification(1.0, 2.0, 3.0))

    def interrupted(src, dst):
        raise KeyboardInterrupt
    monkeypatch.setattr(os, 'replace', interrupted)
    with pytest.raises(KeyboardInterrupt):
        save_identification(path, Identification(9.0, 9.0, 9.0))
    monkeypatch.undo()
    assert load_identification(path).a2 == 1.0
    assert sorted(p.name for p in path.parent.iterdir()) == ['id.yaml']
    with pytest.raises(ValueError, match='a3'):
        save_identification(path, Identification(1.0, math.nan, 3.0))
    assert load_identification(path).a2 == 1.0
