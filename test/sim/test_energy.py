"""Energy conservation with damping and motor removed (issue 3, 'Done when'): relative drift
below 1e-6 over 10 s, across mode switches where the model is conservative.

Relative drift = (max E - min E) / E(0), with E measured from the static equilibrium (so E(0)
is the excitation energy, not an arbitrary potential offset)."""
from collections import Counter

import numpy as np

from iajr_sim.params import default_config
from iajr_sim.simulator import Simulator

T_END = 10.0
MAX_STEP = 1e-3


def _run(sim, T=T_END, dt=0.01):
    E = [sim.energy()]
    for _ in range(int(round(T / dt))):
        sim.step(dt, 0.0)
        E.append(sim.energy())
    E = np.array(E)
    return E, (E.max() - E.min()) / E[0]


def test_fixed_pivot_energy():
    sim = Simulator(default_config('fixed_pivot'), x0=[0.3, 25.0], motor='off', max_step=MAX_STEP)
    E, drift = _run(sim)
    assert E[0] > 0.1
    assert drift < 1e-6


def test_basketball_energy_across_touch_down_and_lift_off():
    cfg = default_config('basketball').replace(**{'body.b': 0.0})
    sim = Simulator(cfg, x0=[0.2, 1.0, 0.0, 15.0], motor='off', max_step=MAX_STEP)
    E, drift = _run(sim)
    kinds = Counter(e.kind for e in sim.events)
    assert kinds['touch_down'] >= 20 and kinds['lift_off'] >= 20
    assert drift < 1e-6


def test_basketball_energy_decays_with_damping():
    """The same run with the thesis damping loses energy: the check above can fail."""
    sim = Simulator(default_config('basketball'), x0=[0.2, 1.0, 0.0, 15.0], motor='off',
                    max_step=MAX_STEP)
    E, drift = _run(sim, T=2.0)
    assert E[-1] < 0.9 * E[0] and drift > 1e-3


def test_tapping_energy_stuck_across_spring_switches():
    cfg = default_config('tapping').replace(**{'body.b': 0.0})
    sim = Simulator(cfg, motor='off', max_step=MAX_STEP, back_pivot='pinned')
    x = sim.x
    x[4], x[5] = -1.0, 40.0
    sim.set_state(x)
    E, drift = _run(sim)
    kinds = Counter(e.kind for e in sim.events)
    assert kinds['touch_down'] >= 20 and kinds['lift_off'] >= 20
    assert not kinds['slip']
    assert drift < 1e-6


def test_tapping_energy_and_momentum_frictionless_sliding():
    """mu = 0: sliding, frictionless: energy and horizontal momentum are conserved (the centre
    of mass moves at constant horizontal speed) across spring contact and slide reversals."""
    cfg = default_config('tapping').replace(**{'body.b': 0.0, 'body.mu_s': 0.0,
                                               'body.mu_k': 0.0})
    sim = Simulator(cfg, motor='off', max_step=MAX_STEP)
    x = sim.x
    x[4], x[5] = -1.0, 40.0
    sim.set_state(x)
    m = sim.model
    xs, ts = [m.com_x(sim.x)], [0.0]
    E = [sim.energy()]
    for _ in range(1000):
        sim.step(0.01, 0.0)
        E.append(sim.energy())
        xs.append(m.com_x(sim.x))
        ts.append(sim.t)
    E = np.array(E)
    assert (E.max() - E.min()) / E[0] < 1e-6
    kinds = Counter(e.kind for e in sim.events)
    assert kinds['touch_down'] >= 20 and kinds['slip'] >= 5
    fit = np.polyfit(ts, xs, 1)
    assert np.max(np.abs(np.polyval(fit, ts) - xs)) < 1e-7
    assert abs(fit[0]) > 1e-3          # it does move


def test_tapping_friction_dissipates():
    cfg = default_config('tapping').replace(**{'body.b': 0.0})
    sim = Simulator(cfg, motor='off', max_step=MAX_STEP)
    x = sim.x
    x[3], x[4], x[5] = 0.5, -1.0, 40.0
    sim.set_state(x)
    E, _ = _run(sim, T=1.0)
    assert np.all(np.diff(E) <= 1e-9 * E[0])     # never gains energy
    assert E[-1] < E[0] * 0.99
