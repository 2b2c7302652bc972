"""Closed loops on the physics core: FL tracking in contact, jumping limit cycles with the spring
compensator, the response curve (Fig 4.19), and the vectorised sampled loop against the real
simulated hardware.  Continuous-time runs use the thesis's unlimited duty
(``unlimited_config``); durations are the shortest the assertions allow (noted per test)."""
import math

import numpy as np
import pytest

from iajr_control import metrics as M
from iajr_control.batch import run_batch
from iajr_control.continuous import ContinuousLaw, unlimited_config
from iajr_control.controller import Controller, ControllerSettings
from iajr_control.loops import run_continuous, run_sampled
from iajr_control.plant import spinner_plant
from iajr_control.studies.thesis_model import make_thesis_model

S = 20.0


def _bb(cfg, wd, lam, comp, duration, spring='unilateral'):
    model = make_thesis_model(unlimited_config(cfg, S), 'correct', spring)
    law = ContinuousLaw(cfg, wd, lam, comp, duty_limit=math.inf, duty_scale=S)
    return run_continuous(model, law, duration, duty_scale=S)


def test_fl_tracks_in_contact_at_jump_onset_speed(bb_cfg):
    """Thesis Fig 4.6 set-up: omega_d = 17.4 rad/s, lambda = 280, springs in contact (4 s:
    lambda* = 1.3e4 1/s needs 0.15 ms steps; the spinner settles within ms)."""
    r = _bb(bb_cfg, 17.4, 280.0, 'none', 4.0, spring='attached')
    se = M.speed_error(r.t, r.x[:, 3], 17.4, window=1.0)
    assert se['max_abs_rel'] < 0.01
    assert r.contact.all()
    # the plain P-loop without the feed-forward is far worse (gravity, back-EMF)
    model = make_thesis_model(unlimited_config(bb_cfg, S), 'correct', 'attached')
    law = ContinuousLaw(bb_cfg, 17.4, 280.0, 'none', duty_limit=math.inf, duty_scale=S,
                        feedforward=False)
    r2 = run_continuous(model, law, 2.0, duty_scale=S)
    assert M.speed_error(r2.t, r2.x[:, 3], 17.4, 1.0)['max_abs'] > 5.0 * se['max_abs']


@pytest.mark.parametrize('lam', [0.1, 10.0])
def test_compensated_jumping_settles_on_a_limit_cycle(bb_cfg, lam):
    """omega_d = 25.7 with the (consistent) compensator: the apex sequence repeats within 1 %
    every k jumps (k = 1 here) after a measured settling time (30 s runs)."""
    r = _bb(bb_cfg, 25.7, lam, 'consistent', 30.0)
    ap = M.apex_sequence(r.t, r.x[:, 0], r.contact)
    lc = M.limit_cycle(ap['y_apex'] - bb_cfg.body.S_f, ap['t_apex'], rel_tol=0.01)
    assert lc['k'] == 1, lc                           # period-1 limit cycle
    assert lc['settle_time'] < 25.0
    tail = ap['y_apex'][-lc['k'] * 4:] - bb_cfg.body.S_f
    assert np.all(tail > 1e-3)                         # really jumping (> 1 mm clearance)
    print(f"lambda={lam}: k={lc['k']}, settled at {lc['settle_time']:.1f} s, "
          f"clearance {tail.max():.4f} m")


def test_compensator_changes_the_weak_gain_limit_cycle(bb_cfg):
    """Its effect is measured, not assumed: at lambda = 0.1 the compensated cycle differs."""
    with_c = M.summarize_basketball(_bb(bb_cfg, 25.7, 0.1, 'consistent', 20.0), bb_cfg)
    without = M.summarize_basketball(_bb(bb_cfg, 25.7, 0.1, 'none', 20.0), bb_cfg)
    assert abs(with_c['clearance_max'] - without['clearance_max']) > 0.1 * max(
        with_c['clearance_max'], without['clearance_max'])


def test_response_curve_increases_with_lambda(bb_cfg):
    """Fig 4.19 (continuous): the CoM rise grows with lambda over the jumping part of
    [0, 0.126] (8 points, 20 s each, one BatchSimulator run)."""
    lams = np.linspace(0.02, 0.126, 8)
    br = run_batch([unlimited_config(bb_cfg, S)] * len(lams), 25.7, lams, 20.0,
                   law_cfg=bb_cfg, duty_limit=math.inf, duty_scale=S, max_step=5e-3)
    rows = [M.summarize_basketball(br.robot(i), bb_cfg) for i in range(len(lams))]
    com = np.array([r['com_rise_max'] for r in rows])
    assert all(r['flying'] for r in rows)
    assert np.all(np.diff(com) > 0.0)


def test_sampled_approaches_continuous_at_high_rate(bb_cfg):
    """The sampled loop (ideal sensors) converges to the continuous one as the rate grows:
    at lambda = 0.126 it is within 5 % at 6.4 kHz but not at 100 Hz."""
    cu = unlimited_config(bb_cfg, S)
    kw = dict(law_cfg=bb_cfg, duty_limit=math.inf, duty_scale=S)
    ref = M.summarize_basketball(run_batch([cu], 25.7, [0.126], 20.0, **kw).robot(0), bb_cfg)
    diffs = {}
    for rate in (100.0, 6400.0):
        br = run_batch([cu], 25.7, [0.126], 20.0, form='sampled', rate_hz=rate, latency=0.0,
                       sensors='ideal', **kw)
        s = M.summarize_basketball(br.robot(0), bb_cfg)
        diffs[rate] = abs(s['com_rise_max'] / ref['com_rise_max'] - 1.0)
    assert diffs[6400.0] < 0.05 < diffs[100.0]


def test_batch_sampled_matches_the_simulated_hardware(bb_cfg):
    """The vectorised sampled loop with emulated sensors reproduces the real sampled loop
    (SimulatedHardware frames -> SensorDecoder -> Controller), noise off, 5 s jumping."""
    cfg = bb_cfg.replace(**{'sensors.ir.noise_std': 0.0, 'sensors.ir.adc_noise_std': 0.0})
    p = spinner_plant(cfg)
    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=25.7, lam=2.0,
                                             compensator='consistent',
                                             phi0=(p.a2, p.a3, p.a4)))
    r = run_sampled(cfg, ctl, 5.0)
    br = run_batch([cfg], 25.7, [2.0], 5.0, form='sampled', latency=0.01, sensors='hardware',
                   compensator='consistent')
    assert not r.contact.all()                           # it does fly
    assert np.max(np.abs(br.x[:, 0, 0] - r.x[:, 0])) < 1e-4          # 0.1 mm
    assert np.max(np.abs(br.duty[:, 0] - r.duty)) < 0.1              # %


def test_tapping_loops_run(tap_cfg):
    """Tapping robot: the continuous law with the compensator and the sampled controller through
    the simulated hardware run without faults (2 s each)."""
    law = ContinuousLaw(tap_cfg, 35.3, 0.5625, 'consistent')
    r = run_continuous(tap_cfg, law, 2.0, max_step=2.5e-3)
    assert np.all(np.isfinite(r.x))
    p = spinner_plant(tap_cfg)
    ctl = Controller(tap_cfg, ControllerSettings(mode='control', omega_d=35.3, lam=0.5625,
                                                 phi0=(p.a2, p.a3, p.a4)))
    rs = run_sampled(tap_cfg, ctl, 2.0)
    assert np.all(np.isfinite(rs.duty)) and np.all(np.abs(rs.duty) <= 100.0)
    assert rs.extra['spinner_velocity'][-1] > 10.0


def test_tapping_robot_hops_and_the_spin_direction_steers_it():
    """Beyond the thesis: the sampled 100 Hz controller within +/-100 % duty (Appendix A.2
    robot, lambda 10) makes the tapping robot hop at 49 rad/s (its resonance), and spinning the
    other way reverses the direction of travel (10 s from rest; 2 s report window)."""
    from iajr_sim.params import default_config
    from iajr_control.studies.tapping import hop_run
    cfg = default_config('tapping')
    v = {}
    for wd in (49.0, -49.0):
        r, _, m = hop_run(cfg, wd, 10.0, 'consistent', duration=10.0)
        assert np.all(np.abs(r.duty) <= 100.0)
        assert abs(m['mean_spinner_speed'] - wd) < 0.05 * abs(wd)
        assert m['n_lift_offs_window'] >= 10                   # ~7 hops per second
        assert m['clearance_max'] > 0.005                       # the front springs leave the ground
        v[wd] = m['avg_forward_velocity']
    assert v[49.0] < -0.05 and v[-49.0] > 0.03, v
