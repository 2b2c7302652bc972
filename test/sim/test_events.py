"""Hybrid mode switching: located accurately (not at step boundaries), no chattering
(issue 3, 'Done when': touch-down/lift-off times within 1e-5 s of a much finer reference)."""
from collections import Counter

import numpy as np
import pytest

from iajr_sim.params import default_config
from iajr_sim.simulator import BatchSimulator, Simulator, SimulationError

REF_STEP = 5e-5       # 50x finer than the default 2.5 ms


def _run(cfg, T, u, **kw):
    sim = Simulator(cfg, **kw)
    for i in range(int(round(T / 0.01))):
        sim.step(0.01, u(i * 0.01))
    return sim


def _compare(sim, ref, kinds=None):
    a = [e for e in sim.events if kinds is None or e.kind in kinds]
    b = [e for e in ref.events if kinds is None or e.kind in kinds]
    assert [e.kind for e in a] == [e.kind for e in b]
    return max(abs(x.t - y.t) for x, y in zip(a, b))


def test_basketball_event_times_match_fine_reference():
    cfg = default_config('basketball')
    u = lambda t: 70.0 if t < 2.0 else 45.0
    sim = _run(cfg, 4.0, u)
    ref = _run(cfg, 4.0, u, max_step=REF_STEP)
    kinds = Counter(e.kind for e in ref.events)
    assert kinds['touch_down'] >= 8 and kinds['lift_off'] >= 8
    assert _compare(sim, ref) < 1e-5
    # located between steps, not on the 2.5 ms grid
    frac = [abs(e.t / 2.5e-3 - round(e.t / 2.5e-3)) for e in sim.events]
    assert np.median(frac) > 0.05


def test_tapping_event_times_match_fine_reference():
    """Touch-down, lift-off, slip, stick and pivot events of the tapping robot over its first
    half second of hopping (the stick-slip motion is sensitive; over longer runs differences
    grow as for any chaotic trajectory)."""
    cfg = default_config('tapping')
    u = lambda t: 100.0 if t >= 0.1 else 0.0
    sim = _run(cfg, 0.6, u)
    ref = _run(cfg, 0.6, u, max_step=REF_STEP)
    kinds = Counter(e.kind for e in ref.events)
    assert kinds['slip'] >= 3 and kinds['touch_down'] >= 2 and kinds['lift_off'] >= 2
    assert _compare(sim, ref) < 1e-5


def test_switch_state_is_on_the_surface():
    cfg = default_config('basketball')
    sim = Simulator(cfg, x0=[0.2, 0.0, 0.0, 0.0])
    sim.step(0.5, 0.0)
    td = [e for e in sim.events if e.kind == 'touch_down']
    assert td
    # re-run to the event time and look at the height there
    s2 = Simulator(cfg, x0=[0.2, 0.0, 0.0, 0.0])
    s2.step(td[0].t, 0.0)
    assert s2.x[0] == pytest.approx(cfg.body.S_f, abs=1e-9)
    # free fall from 0.2 m to 0.125 m
    assert td[0].t == pytest.approx(np.sqrt(2 * 0.075 / 9.81), rel=1e-9)


def test_no_events_at_rest_and_no_chattering_on_stick_slip():
    cfg = default_config('tapping')
    sim = Simulator(cfg)
    sim.step(2.0, 0.0)
    assert sim.events == []
    # stick-slip: a run with slips and sticks, never two switches of the friction guard at the
    # same instant except a stick->slip reversal decided at once
    cfg = cfg.replace(**{'body.mu_s': 0.5, 'body.mu_k': 0.3})
    sim = _run(cfg, 3.0, lambda t: 60.0 + 40.0 * np.sin(2.0 * t))
    fr = [e for e in sim.events if e.kind in ('stick', 'slip')]
    assert Counter(e.kind for e in fr)['stick'] >= 1 and len(fr) >= 10
    same = [(a, b) for a, b in zip(fr, fr[1:]) if b.t == a.t]
    assert len(same) <= len(fr) // 10
    for a, b in zip(fr, fr[1:]):
        assert not (a.kind == 'stick' and b.kind == 'stick')


def test_modes_follow_events():
    sim = _run(default_config('basketball'), 2.0, lambda t: 70.0)
    for a, b in zip(sim.events, sim.events[1:]):
        assert a.mode_to == b.mode_from
        assert a.t < b.t
    assert sim.events[-1].mode_to == sim.mode


def test_batch_matches_scalar_and_sweeps_parameters():
    base = default_config('basketball')
    cfgs = [base.replace(**{'body.k': k}) for k in (900.0, 1182.0, 1500.0)]
    duties = np.array([70.0, 70.0, 55.0])
    b = BatchSimulator(cfgs)
    for _ in range(150):
        b.step(0.01, duties)
    for i, c in enumerate(cfgs):
        s = Simulator(c)
        for _ in range(150):
            s.step(0.01, float(duties[i]))
        np.testing.assert_allclose(b.x[i], s.x, rtol=0, atol=1e-12)
        ev = [e for e in b.events if e.robot == i]
        assert [(e.kind, e.t) for e in ev] == [(e.kind, e.t) for e in s.events]
    # parameters matter: different springs, different trajectories
    assert len({round(v, 6) for v in b.x[:, 0]}) == 3


def test_batch_callable_gets_arrays():
    cfgs = [default_config('fixed_pivot')] * 4
    b = BatchSimulator(cfgs, x0=np.zeros((4, 2)))
    seen = {}

    def u(t, X, modes):
        seen['shapes'] = (np.shape(t), X.shape, len(modes))
        return np.array([0.0, 20.0, 40.0, np.nan])
    b.step(0.5, u)
    assert seen['shapes'] == ((4,), (4, 2), 4)
    w = b.x[:, 1]
    assert w[0] == pytest.approx(0.0, abs=1e-12) and 0 < w[1] < w[2]
    assert b.input_faults[3] > 0 and np.isfinite(b.x).all()


def test_chattering_raises_instead_of_looping():
    """A guard that can never be satisfied (an inconsistent forced mode) is reported."""
    cfg = default_config('basketball')
    sim = Simulator(cfg, x0=[cfg.body.S_f, 0.0, 0.0, 0.0], mode=(0.0,))
    sim.step(0.01, 0.0)          # flight at y = S_f with y' = 0 falls into contact: fine
    assert sim.mode == 'contact'
    m = sim.model
    orig = m.transition

    def broken(xp, p, t, x, mode, u, fired):      # a model bug: never switches
        return x, mode, (0,)
    m.transition = broken
    sim2 = Simulator(m, x0=[0.2, 0.0, 0.0, 0.0])
    with pytest.raises(SimulationError, match='chattering'):
        sim2.step(1.0, 0.0)
    m.transition = orig
    assert sim2.t == 0.0       # state restored


def test_inconsistent_friction_raises_instead_of_hanging():
    """Regression: mu = 100 makes sliding inconsistent (Painleve-like) at this state; the
    simulator used to flip stick/slip forever.  Now it reports the situation."""
    cfg = default_config('tapping', 'thesis_ch2').replace(**{'body.mu_s': 100.0,
                                                             'body.mu_k': 100.0})
    sim = Simulator(cfg, spinner='constant_speed')
    x = sim.x
    x[5] = 36.5
    sim.set_state(x)
    with pytest.raises(SimulationError, match='friction'):
        for _ in range(20):
            sim.step(0.05, 0.0)
    assert np.all(np.isfinite(sim.x)) and sim.t < 1.0


def test_pinned_back_pivot_never_slides():
    sim = Simulator(default_config('tapping'), back_pivot='pinned')
    sim.step(2.0, 100.0)
    assert sim.x[0] == 0.0 and sim.x[3] == 0.0
    assert not [e for e in sim.events if e.kind in ('slip', 'stick')]
    assert [e for e in sim.events if e.kind == 'lift_off']
    with pytest.raises(ValueError, match='pinned'):
        Simulator(default_config('tapping'), x0=[0, 0.2, -0.2, 0.1, 0, 0], back_pivot='pinned')


def test_micro_slip_restart_is_resolved():
    """Regression: a slide that restarts and reverses within a fraction of a step (mu_s = mu_k,
    friction at the back pivot only) used to be taken for an immediate stop, over and over."""
    cfg = default_config('tapping', 'thesis_ch2').replace(**{
        'body.friction_load': 'pivot', 'body.mu_s': 0.3, 'body.mu_k': 0.3})
    sim = Simulator(cfg)
    for i in range(400):
        sim.step(0.01, 100.0 * (0.6 + 0.4 * np.sin(0.7 * i * 0.01)))
    assert sim.t == pytest.approx(4.0)
    assert Counter(e.kind for e in sim.events)['slip'] >= 10


def test_tapping_batch_matches_scalar():
    cfgs = [default_config('tapping').replace(**{'body.mu_s': ms, 'body.mu_k': mk})
            for ms, mk in ((0.3, 0.25), (0.3, 0.3), (0.8, 0.6))]
    duty = np.array([100.0, 70.0, 90.0])
    b = BatchSimulator(cfgs)
    for _ in range(60):
        b.step(0.01, duty)
    for i, c in enumerate(cfgs):
        s = Simulator(c)
        for _ in range(60):
            s.step(0.01, float(duty[i]))
        np.testing.assert_allclose(b.x[i], s.x, rtol=0, atol=1e-12)
        assert [(e.kind, e.t) for e in b.events if e.robot == i] == \
            [(e.kind, e.t) for e in s.events]
    assert {e.kind for e in b.events} >= {'slip', 'lift_off', 'touch_down'}
