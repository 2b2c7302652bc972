"""Bench identification core: the thesis 6.1 stop rule, atomic saving, traces, comparison."""
import math
import os

import numpy as np
import pytest

import bringup_helpers  # noqa: F401
from iajr_bringup.identification_run import (THESIS_THRESHOLD, IdentificationTrace, StopRule,
                                             load_trace, parse_initial, plot_comparison,
                                             save_result)
from iajr_control.identification import load_identification


def run_rule(rule, phis, dt=0.01):
    for k, phi in enumerate(phis):
        r = rule.update(k * dt, phi)
        if r:
            return r, k * dt
    return None, None


def converging(n, rate=0.5, start=(0.0, 0.0, 0.0), final=(1.2, 35.0, 1.0)):
    """Estimates approaching ``final`` exponentially (time constant 1/rate s), 10 ms steps."""
    t = np.arange(n) * 0.01
    s, f = np.array(start), np.array(final)
    return f + (s - f) * np.exp(-rate * t)[:, None]


def test_stops_when_no_estimate_changes_more_than_the_threshold_per_step():
    phis = converging(6000)
    rule = StopRule(min_duration=0.0, hold=0.0, timeout=100.0)
    reason, t = run_rule(rule, phis)
    assert reason == 'converged'
    # a3 changes fastest: 35 * 0.5 * exp(-0.5 t) * 0.01 < 0.0013  <=>  t > 2 ln(35*0.5*0.01/0.0013)
    t_expected = 2.0 * math.log(35.0 * 0.5 * 0.01 / THESIS_THRESHOLD)
    assert t == pytest.approx(t_expected, abs=0.02)


def test_minimum_duration_and_hold_delay_the_stop():
    phis = converging(6000)
    reason, t = run_rule(StopRule(min_duration=12.0, hold=0.0, timeout=100.0), phis)
    assert reason == 'converged' and t == pytest.approx(12.0, abs=0.011)
    # a single quiet step (zero crossing) does not stop a run that is still moving
    wobble = [(0.0, 10.0 * math.sin(0.5 * k), 0.0) for k in range(3000)]
    wobble[1500] = wobble[1499]
    assert run_rule(StopRule(min_duration=0.0, hold=0.5, timeout=100.0), wobble)[0] is None
    assert run_rule(StopRule(min_duration=0.0, hold=0.0, timeout=100.0), wobble)[0] == \
        'converged'


def test_timeout_when_the_estimates_keep_moving():
    wobble = [(0.0, 10.0 * math.sin(0.5 * k), 0.0) for k in range(3000)]
    reason, t = run_rule(StopRule(min_duration=1.0, hold=0.5, timeout=20.0), wobble)
    assert reason == 'timeout' and t == pytest.approx(20.0, abs=0.011)


def test_changes_are_scaled_to_10_ms_and_gaps_restart_the_hold():
    rule = StopRule(min_duration=0.0, hold=0.05, timeout=100.0)
    # 20 ms apart: a change of 0.002 is 0.001 per 10 ms step -> quiet
    for k in range(5):
        assert rule.update(0.02 * k, (0.002 * k, 0.0, 0.0)) in (None, 'converged')
    assert rule.reason == 'converged'
    rule = StopRule(min_duration=0.0, hold=0.05, timeout=100.0, max_gap=0.1)
    rule.update(0.0, (0, 0, 0))
    rule.update(0.01, (0, 0, 0))
    rule.update(0.5, (0, 0, 0))            # a 0.49 s gap: not evidence of convergence
    assert rule.quiet_for == 0.0 and rule.reason is None


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='timeout'):
        StopRule(min_duration=30.0, timeout=10.0)
    with pytest.raises(ValueError, match='hold'):
        StopRule(hold=-1.0)


def test_saved_result_loads_into_the_control_core(tmp_path):
    path = tmp_path / 'spinner.yaml'
    cond = dict(omega_d=5.0, lam=10.0, gamma1=0.02, gamma2=0.2, V_b=12.0, duration=84.2,
                initial=(0.0, 10.0, 10.0), stop_reason='converged')
    save_result(path, 1.17, 35.2, 0.9, robot='fixed_pivot', estimator='gradient',
                conditions=cond)
    ident = load_identification(path)
    assert (ident.a2, ident.a3, ident.a4) == (1.17, 35.2, 0.9)
    assert ident.conditions['initial'] == [0.0, 10.0, 10.0]
    assert ident.conditions['omega_d'] == 5.0 and 'date' in ident.conditions
    assert os.listdir(tmp_path) == ['spinner.yaml']


def test_interrupted_save_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / 'spinner.yaml'
    save_result(path, 1.0, 30.0, 1.0)
    before = path.read_text()

    def ctrl_c(src, dst):                 # the temporary file is written when Ctrl-C arrives
        raise KeyboardInterrupt
    monkeypatch.setattr(os, 'replace', ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        save_result(path, 2.0, 31.0, 2.0)
    monkeypatch.undo()
    assert path.read_text() == before
    assert os.listdir(tmp_path) == ['spinner.yaml']


def test_non_finite_estimates_are_not_saved(tmp_path):
    with pytest.raises(ValueError, match='a3'):
        save_result(tmp_path / 's.yaml', 1.0, math.nan, 0.0)
    assert not os.listdir(tmp_path)


def test_trace_round_trip_and_comparison_plot(tmp_path):
    traces = []
    for label, ini in (('blue', (0, 0, 0)), ('orange', (0, 10, 10)), ('green', (2.3, 30, 30))):
        tr = IdentificationTrace(label=label, initial=ini)
        for k, phi in enumerate(converging(500, start=ini)):
            tr.add(100.0 + 0.01 * k, *phi, tracking_error=0.1 * math.sin(k), duty=20.0)
        traces.append(tr)
        back = load_trace(tr.write_csv(tmp_path / f'{label}.csv'))
        assert back.label == label and back.initial == tuple(float(v) for v in ini)
        assert np.array_equal(back.array(), tr.array(), equal_nan=True)
    assert traces[0].duration == pytest.approx(4.99)
    out = plot_comparison(traces, tmp_path / 'compare.png', true_values={'a2': 1.2})
    assert open(out, 'rb').read(4) == b'\x89PNG'


@pytest.mark.parametrize('text, vals', [('0,10,10', (0.0, 10.0, 10.0)), ('green', (2.3, 30.0, 30.0)),
                                        ('1.2 30 1', (1.2, 30.0, 1.0))])
def test_parse_initial(text, vals):
    assert parse_initial(text) == vals


@pytest.mark.parametrize('text', ['1,2', 'red', '1,2,nan'])
def test_parse_initial_refuses(text):
    with pytest.raises(ValueError, match='three numbers'):
        parse_initial(text)


def test_pauses_do_not_count_towards_the_minimum_duration_but_towards_the_timeout():
    rule = StopRule(min_duration=1.0, hold=0.0, timeout=5.0)
    for k in range(300):                       # 3 s disabled: frozen estimates
        assert rule.pause(0.01 * k) is None
    assert rule.active == 0.0
    for k in range(300, 380):                  # adapting, quiet, but only 0.8 s so far
        assert rule.update(0.01 * k, (1.0, 30.0, 1.0)) is None
    reason, k = None, 380
    while reason is None:
        reason = rule.update(0.01 * k, (1.0, 30.0, 1.0))
        k += 1
    assert reason == 'converged' and rule.active == pytest.approx(1.0, abs=0.011)
    rule = StopRule(min_duration=1.0, hold=0.0, timeout=5.0)
    assert [rule.pause(0.01 * k) for k in range(501)][-1] == 'timeout'
