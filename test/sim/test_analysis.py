"""Chapter-2 closed forms against the thesis's numbers, and the simulated steady state against
eq 2.24 (issue 3, 'Done when')."""
import numpy as np
import pytest

from iajr_sim import analysis as A
from iajr_sim.params import default_config
from iajr_sim.simulator import Simulator

BB = default_config('basketball')


def test_basketball_thesis_numbers():
    assert A.resonant_speed(BB) == pytest.approx(25.7, rel=0.01)      # thesis 2.2.2.1
    assert A.max_response(BB) == pytest.approx(0.164, rel=0.01)       # thesis 2.2.2.1
    assert A.jump_onset_speed(BB) == pytest.approx(17.4, rel=0.01)    # thesis eq 2.31


def test_closed_forms_are_consistent():
    # eq 2.30 is eq 2.24 at eq 2.28's speed
    assert A.max_response(BB) == pytest.approx(A.steady_amplitude(BB, A.resonant_speed(BB)),
                                               rel=1e-12)
    # eq 2.28 is the maximum of eq 2.24
    wr = A.resonant_speed(BB)
    for dw in (-0.05, 0.05):
        assert A.steady_amplitude(BB, wr + dw) < A.steady_amplitude(BB, wr)
    # eq 2.31 solves xi_m = g M / k (the spring just unloads)
    assert A.jump_onset_speed(BB) == pytest.approx(A.jump_onset_speed_solve(BB), rel=1e-10)
    assert A.steady_amplitude(BB, A.jump_onset_speed(BB)) == pytest.approx(
        A.static_compression(BB), rel=1e-10)


def test_tapping_numbers_appendix_and_thesis_variant():
    """Resonance 49.0 rad/s follows from Appendix A.2; the transition 35.3 rad/s only from the
    thesis_ch2 variant (h_m and h_p swapped).  Both pinned."""
    app = A.tapping_linearization(default_config('tapping'), 'thesis')
    ch2 = A.tapping_linearization(default_config('tapping', 'thesis_ch2'), 'thesis')
    assert app.resonant_speed() == pytest.approx(49.0, rel=0.01)
    assert ch2.resonant_speed() == pytest.approx(49.0, rel=0.01)
    assert ch2.transition_speed() == pytest.approx(35.3, rel=0.01)
    assert app.transition_speed() == pytest.approx(34.33, abs=0.01)
    assert abs(app.transition_speed() / 35.3 - 1.0) > 0.02      # Appendix alone misses 35.3


def test_eq_3_39_constants_reveal_the_authors_values():
    """Eq 3.39 prints sp = -6250 (tan psi + 0.0560)(-2.76 sin + cos - 0.978)/(-2.76 sin + cos -
    132).  From eq 3.38 these constants are k d^2/(2 C1 K_v), (h_m - S_f)/d, l_m/h,
    I_p*/(l_p m_p h) and the inertia ratio; only (h_m - S_f)/d depends on which of h_m, h_p is
    which."""
    def constants(cfg):
        b, s, m = cfg.body, cfg.spinner, cfg.motor
        h, d = b.h_p + b.h_m, b.l_m + b.l_s
        mlph = s.l_p * s.m_p * h
        inertia = (b.m_m * (h * h + b.l_m ** 2) + s.m_p * (h * h + b.l_m ** 2 + s.l_p ** 2)
                   + b.I_m + s.I_p)
        return (b.k * d * d / (2 * m.C1 * m.K_v), (b.h_m - b.S_f) / d, b.l_m / h,
                s.I_star / mlph, inertia / (2 * mlph))
    app = constants(default_config('tapping'))
    ch2 = constants(default_config('tapping', 'thesis_ch2'))
    for c in (app, ch2):
        assert round(c[0], -1) == 6250.0
        assert round(c[2], 2) == 2.76
        assert round(c[3], 3) == 0.978
        assert round(c[4]) == 132
    assert round(ch2[1], 3) == pytest.approx(0.056, abs=1.5e-4)    # printed 0.0560
    assert app[1] == pytest.approx(-0.228, abs=1e-3)               # Appendix: far off


def test_model_linearisation_close_to_thesis_variant():
    lin = A.tapping_linearization(default_config('tapping', 'thesis_ch2'), 'model')
    assert lin.resonant_speed() == pytest.approx(49.0, rel=0.03)
    assert lin.transition_speed() == pytest.approx(35.3, rel=0.02)


@pytest.mark.parametrize('omega', [8.0, 15.0, 17.0])
def test_simulated_steady_amplitude_matches_eq_2_24(omega):
    """Spinner held at constant speed (the thesis's assumption, model option
    spinner='constant_speed'), below the jump onset: the springs stay engaged and the steady
    amplitude and phase of xi = y_m - y_m(0) follow eqs 2.24/2.25 (with theta from hanging
    down, the forcing is -m_p l_p w^2 cos(theta))."""
    assert omega < A.jump_onset_speed(BB)
    sim = Simulator(BB, x0=[BB.body.S_f - 9.81 * 1.8 / 1182.0, 0.0, 0.0, omega],
                    spinner='constant_speed', max_step=2e-3)
    sim.step(12.0, 0.0)                      # transient decays as exp(-b t / 2M): ~1e-7 left
    n_transient = len(sim.events)            # starting at full speed may hop once (fig 4.7)
    tr = sim.run(2.0, 0.0, dt=1e-3)
    assert len(sim.events) == n_transient    # the steady state stays on the springs
    xi = tr.x[:, 0] - sim.model.static_equilibrium()[0]
    amp = 0.5 * (xi.max() - xi.min())
    assert amp == pytest.approx(A.steady_amplitude(BB, omega), rel=0.01)
    ref = A.steady_response(BB, omega, tr.t, theta0=0.0)
    assert np.max(np.abs(xi - ref)) < 0.01 * amp


def test_above_onset_the_robot_jumps():
    omega = 1.05 * A.jump_onset_speed(BB)
    sim = Simulator(BB, x0=[BB.body.S_f - 9.81 * 1.8 / 1182.0, 0.0, 0.0, omega],
                    spinner='constant_speed')
    sim.step(15.0, 0.0)
    assert any(e.kind == 'lift_off' for e in sim.events)
