"""Spring compensators (eqs 3.33-3.39): the consistent form makes the spinner's flight dynamics
those of contact (checked against the physics core's equations of motion), the printed forms
have the opposite sign and the wrong units; the study's thesis-model variants."""
import math

import numpy as np
import pytest

from iajr_control.compensators import (BasketballCompensator, TappingCompensator,
                                       eq_3_39_constants, make_compensator)
from iajr_control.continuous import sensed_height
from iajr_control.studies.thesis_model import ThesisBasketball
from iajr_sim.basketball import BasketballModel
from iajr_sim.tapping import TappingModel

RNG = np.random.default_rng(7)


def test_basketball_flight_matches_contact(bb_cfg):
    """theta'' in flight with u + u_sp equals theta'' in contact with u (b = 0: the
    compensator has no velocity term), at random states -- from iajr_sim's kernel."""
    cfg = bb_cfg.replace(**{'body.b': 0.0})
    model = BasketballModel(cfg)
    comp = BasketballCompensator.from_config(cfg, 'consistent')
    for _ in range(50):
        y = RNG.uniform(0.08, 0.4)
        x = np.array([y, RNG.uniform(-10, 10), RNG.uniform(-2, 2), RNG.uniform(-30, 30)])
        u = RNG.uniform(-50, 50)
        a_c = model.deriv(x, (1.0,), u)[3]
        a_f = model.deriv(x, (0.0,), u + comp(x[1], y, False))[3]
        assert a_f == pytest.approx(a_c, rel=1e-9, abs=1e-9)
        assert comp(x[1], y, True) == 0.0              # off while the switch is closed


def test_basketball_printed_forms(bb_cfg):
    comp = {v: BasketballCompensator.from_config(bb_cfg, v)
            for v in ('consistent', 'printed', 'printed_sign', 'none')}
    C1C2 = bb_cfg.motor.C1 * bb_cfg.motor.C2
    th, y = 0.7, 0.2                                    # flying: y > S_f
    c = comp['consistent'](th, y, False)
    # eq 3.36 with b = 0: +k l_p m_p (S_f - y) sin(theta) / M, added to the duty as is
    s, b = bb_cfg.spinner, bb_cfg.body
    printed = b.k * s.l_p * s.m_p * (b.S_f - y) * math.sin(th) / (b.m_m + s.m_p)
    assert comp['printed'](th, y, False) == pytest.approx(printed)
    assert comp['printed'](th, y, False) == pytest.approx(-C1C2 * c)
    assert comp['printed_sign'](th, y, False) == pytest.approx(-c)
    assert comp['none'](th, y, False) == 0.0
    # vectorised (the batch form)
    v = comp['consistent'](np.array([th, th]), np.array([y, y]), np.array([False, True]))
    assert v[0] == pytest.approx(c) and v[1] == 0.0


def test_tapping_flight_matches_contact(tap_cfg):
    """Back pivot stuck: theta'' with the springs free and u + u_sp equals theta'' in contact
    (b = 0), reading the spring length as the IR does -- from iajr_sim's tapping kernel."""
    cfg = tap_cfg.replace(**{'body.b': 0.0})
    model = TappingModel(cfg)
    comp = TappingCompensator.from_config(cfg, 'consistent')
    eq = model.static_equilibrium()
    for _ in range(50):
        x = eq.copy()
        x[1] += RNG.uniform(-0.05, 0.05)
        x[2] = RNG.uniform(-10, 10)
        x[4], x[5] = RNG.uniform(-1, 1), RNG.uniform(-40, 40)
        u = RNG.uniform(-50, 50)
        L = float(sensed_height(cfg, x))
        a_c = model.deriv(x, (1.0, 1.0, 1.0, 0.0), u)[5]
        a_f = model.deriv(x, (1.0, 1.0, 0.0, 0.0), u + comp(x[2], L, False))[5]
        assert a_f == pytest.approx(a_c, rel=1e-9, abs=1e-9)


def test_tapping_printed_form_is_eq_3_38(tap_cfg):
    """'printed' is eq 3.38 (volts: divided by C1 K_v), whose constants are eq 3.39's; the
    consistent form has the opposite sign and, in duty units, a factor 100 / V_b more."""
    comp = {v: TappingCompensator.from_config(tap_cfg, v)
            for v in ('consistent', 'printed', 'printed_sign')}
    k = eq_3_39_constants(tap_cfg)
    b = tap_cfg.body
    d = b.l_m + b.l_s
    th = 0.4
    for tan_psi in (-0.05, -0.04):                   # springs free (L > S_f)
        L = d * tan_psi + b.h_m
        X = -k['lm_over_h'] * math.sin(th) + math.cos(th)
        eq339 = -k['gain_volts'] * (tan_psi + k['offset']) * (X - k['inertia_over_mlph']) / (
            X - k['J_over_2mlph'])
        assert comp['printed'](th, L, False) == pytest.approx(eq339, rel=1e-9)
        assert comp['printed_sign'](th, L, False) == pytest.approx(
            eq339 * 100.0 / tap_cfg.motor.V_b, rel=1e-9)
    # at psi = 0 (spring attachment straight above the foot) both geometries coincide: the
    # consistent form is exactly the printed one with the opposite sign, in duty units
    cfg0 = tap_cfg.replace(**{'body.S_f': b.h_m - 1e-3})
    c0 = TappingCompensator.from_config(cfg0, 'consistent')
    p0 = TappingCompensator.from_config(cfg0, 'printed_sign')
    assert c0(th, b.h_m, False) == pytest.approx(-p0(th, b.h_m, False), rel=1e-12)
    assert c0(th, b.h_m, False) != 0.0
    assert make_compensator(tap_cfg, 'none')(th, b.h_m, False) == 0.0


def test_thesis_model_variants(bb_cfg):
    """The study's variants: 'correct' reproduces iajr_sim's basketball kernel; 'printed'
    flips only the pivot-acceleration term of the spinner equation; 'attached' never lifts
    off."""
    ref = BasketballModel(bb_cfg)
    same = ThesisBasketball(bb_cfg, pivot='correct', spring='attached')
    flip = ThesisBasketball(bb_cfg, pivot='printed')
    s, b = bb_cfg.spinner, bb_cfg.body
    M = b.m_m + s.m_p
    for _ in range(20):
        x = np.array([RNG.uniform(0.09, 0.12), RNG.uniform(-4, 4), RNG.uniform(-1, 1),
                      RNG.uniform(-20, 20)])
        u = RNG.uniform(-60, 60)
        assert same.deriv(x, (1.0,), u) == pytest.approx(ref.deriv(x, (1.0,), u), rel=1e-12)
        dx = flip.deriv(x, (1.0,), u)
        ay, aw = dx[2], dx[3]
        mls = s.m_p * s.l_p * math.sin(x[1])
        tau = bb_cfg.motor.C1 * (bb_cfg.motor.C2 * u - bb_cfg.motor.R_g * x[3])
        Fs = b.k * (b.S_f - x[0]) - b.b * x[2]
        # body: M y'' + m l s theta'' = F_s - M g - m l c theta'^2 (unchanged)
        assert M * ay + mls * aw == pytest.approx(
            Fs - M * 9.81 - s.m_p * s.l_p * math.cos(x[1]) * x[3] ** 2, rel=1e-9)
        # spinner, eq 2.1 as printed: I* theta'' = tau + (-g + y'') l m sin(theta)
        assert s.I_star * aw == pytest.approx(tau + (-9.81 + ay) * mls, rel=1e-9, abs=1e-9)
    assert same.guards(np.array([0.5, 0.0, 1.0, 0.0]), (1.0,))[0] > 0.0   # flying height
