"""Studies of the basketball robot: in contact (Figs 4.5-4.8), at resonance (4.9-4.10), jumping
without and with the spring compensator (4.11-4.18, with the sign verdict) and the super jump
(4.20).  Conventions (issue 4): start from static equilibrium with the spinner at rest hanging
down, 20 s, measures over the last 2 s; continuous-time form unless said otherwise; "unlimited"
= the thesis's unsaturated duty (``continuous.unlimited_config``)."""

from __future__ import annotations

import math
from typing import Dict, Optional

import numpy as np

from iajr_sim import analysis as A
from iajr_sim.params import default_config

from .. import metrics as M
from ..continuous import ContinuousLaw, unlimited_config
from ..controller import Controller, ControllerSettings
from ..loops import run_continuous, run_sampled
from ..plant import spinner_plant
from ..sampled import sampled_bound
from .thesis_model import make_thesis_model

SCALE = 20.0          # supply-voltage factor standing in for "no duty limit"
T_RUN = 20.0          # [s] convention
T_STIFF = 6.0         # [s] lambda = 280 runs (0.15 ms steps); measures over the last 2 s
VERDICT_LAMS = (0.05, 0.1, 0.126)


def bb_run(cfg, omega_d, lam, compensator='consistent', pivot='correct', spring='unilateral',
           saturation=False, duration=T_RUN, feedforward=True, max_step=5e-3):
    """One continuous-time basketball run; returns ``(Run, inputs)``."""
    cu = cfg if saturation else unlimited_config(cfg, SCALE)
    model = make_thesis_model(cu, pivot, spring)
    law = ContinuousLaw(cfg, omega_d, lam, compensator, duty_limit=100.0 if saturation
                        else math.inf, duty_scale=1.0 if saturation else SCALE,
                        feedforward=feedforward)
    r = run_continuous(model, law, duration, duty_scale=1.0 if saturation else SCALE,
                       max_step=max_step)
    inputs = dict(robot='basketball', omega_d=omega_d, lam=lam, compensator=compensator,
                  saturation=saturation, duration=duration, form='continuous',
                  pivot_sign=pivot, spring=spring, feedforward=feedforward,
                  start='static equilibrium, spinner at rest hanging down')
    return r, inputs


def measures(r, cfg, omega_d=None, window=2.0) -> Dict[str, float]:
    out = M.summarize_basketball(r, cfg, window)
    if omega_d is not None:
        se = M.speed_error(r.t, r.x[:, 3], omega_d, window)
        out.update(speed_error_max=se['max_abs'], speed_error_max_rel=se['max_abs_rel'],
                   speed_error_mean=se['mean'])
    m = r.t >= r.t[-1] - window
    E = r.extra.get('true_energy')
    if E is not None:
        out['energy_min'] = float(np.min(E[m]))
        out['energy_max'] = float(np.max(E[m]))
    out['speed_ripple'] = float(np.max(r.x[m, 3]) - np.min(r.x[m, 3]))
    return out


def cycle(r, cfg, rel_tol=0.01):
    ap = M.apex_sequence(r.t, r.x[:, 0], r.contact)
    lc = M.limit_cycle(ap['y_apex'] - cfg.body.S_f, ap['t_apex'], rel_tol=rel_tol)
    return lc, ap


def _plot_runs(ctx, path, runs, title, cfg, what=('y', 'w'), t0=0.0):
    fig, ax = ctx.figure(len(what), 1, sharex=True)
    for label, r in runs.items():
        m = r.t >= t0
        for j, w in enumerate(what):
            a = ax[j, 0]
            if w == 'y':
                a.plot(r.t[m], r.x[m, 0], lw=0.8, label=label)
                a.set_ylabel('y_m [m]')
            elif w == 'w':
                a.plot(r.t[m], r.x[m, 3], lw=0.8, label=label)
                a.set_ylabel("theta' [rad/s]")
            elif w == 'E':
                a.plot(r.t[m], r.extra['true_energy'][m], lw=0.8, label=label)
                a.set_ylabel('energy [J]')
            elif w == 'com':
                s = cfg.spinner
                Mt = cfg.body.m_m + s.m_p
                a.plot(r.t[m], r.x[m, 0] - s.m_p * s.l_p * np.cos(r.x[m, 1]) / Mt, lw=0.8,
                       label=label)
                a.set_ylabel('CoM height [m]')
            elif w == 'duty':
                a.plot(r.t[m], r.duty[m], lw=0.8, label=label)
                a.set_ylabel('duty [%]')
    if 'y' in what:
        ax[list(what).index('y'), 0].axhline(cfg.body.S_f, color='k', lw=0.6, ls='--')
    ax[0, 0].set_title(title)
    ax[0, 0].legend(fontsize=7)
    ax[-1, 0].set_xlabel('t [s]')
    ctx.save_figure(fig, path)


def _csv(ctx, path, runs, every=2):
    cols = {}
    for label, r in runs.items():
        k = slice(None, None, every)
        cols.setdefault('t', r.t[k])
        cols[f'y_m_{label}'] = r.x[k, 0]
        cols[f'omega_{label}'] = r.x[k, 3]
        cols[f'duty_{label}'] = r.duty[k]
    ctx.save_csv(path, cols)


# ============================================================================================


def run_contact(ctx):
    d = ctx.begin('contact')
    cfg = default_config('basketball')
    T = 4.0 if ctx.quick else T_STIFF
    runs, meas = {}, {}
    for wd in (5.0, 17.4):
        for ff in (True, False):
            label = f'w{wd:g}_{"FL" if ff else "noFF"}'
            dur = T if (wd == 17.4 and ff) else min(T, 3.0)   # ripple only: 3 s
            ctx.log(f'{label}: attached spring, lambda 280, {dur:g} s')
            r, inp = bb_run(cfg, wd, 280.0, 'none', spring='attached', duration=dur,
                            feedforward=ff)
            runs[label] = r
            meas[label] = measures(r, cfg, wd)
            ctx.scenario(f'contact_{label}', inp, meas[label])
    ctx.log('17.4 rad/s, lambda 280, real (unilateral) spring')
    r_u, inp = bb_run(cfg, 17.4, 280.0, 'none', duration=T)
    meas['w17.4_unilateral'] = measures(r_u, cfg, 17.4)
    ctx.scenario('contact_w17.4_unilateral_spring', inp, meas['w17.4_unilateral'])
    # sampled controller at 100 Hz through the simulated hardware, gain 90 % of the bound
    bound = sampled_bound(cfg, 100.0)
    lam_s = 0.9 * bound.bound
    p = spinner_plant(cfg)
    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=17.4, lam=lam_s,
                                             compensator='none', phi0=(p.a2, p.a3, p.a4)))
    ctx.log(f'17.4 rad/s, sampled 100 Hz, lambda {lam_s:.2f} (0.9 x bound), real spring, 20 s')
    r_s = run_sampled(cfg, ctl, T_RUN)
    meas['w17.4_sampled'] = measures(r_s, cfg, 17.4)
    meas['w17.4_sampled']['saturated_samples'] = int(np.sum(r_s.extra['saturated']))
    ctx.scenario('contact_w17.4_sampled_100Hz', dict(
        robot='basketball', omega_d=17.4, lam=lam_s, compensator='none', saturation=True,
        duration=T_RUN, form='sampled', rate_hz=100.0, latency=bound.latency,
        estimates='true values'), meas['w17.4_sampled'])

    fl = meas['w17.4_FL']
    ctx.row('4.6', 'FL speed error max |theta\' - omega_d| / omega_d, 17.4 rad/s, lambda 280',
            'small', fl['speed_error_max_rel'], '', note='issue target < 1 %; attached spring')
    ctx.row('4.5', "speed ripple at 5 rad/s: FL vs phi^f ignored", 'gravity visible without FF',
            meas['w5_FL']['speed_ripple'], 'rad/s',
            note=f"without FF: {meas['w5_noFF']['speed_ripple']:.3g} rad/s")
    ctx.row('4.6', "speed ripple at 17.4 rad/s: FL vs phi^f ignored", 'smaller at high speed',
            meas['w17.4_FL']['speed_ripple'], 'rad/s',
            note=f"without FF: {meas['w17.4_noFF']['speed_ripple']:.3g} rad/s")
    ctx.row('4.7', 'body apex at 17.4 rad/s (springs attached)', 0.1250,
            fl['body_apex_max'], 'm', 'body_apex')
    ctx.row('4.7', 'apex deviation from S_f at 17.4 rad/s', 2.31e-5,
            abs(fl['body_apex_max'] - cfg.body.S_f), 'm', 'body_apex',
            note='eq 2.31 puts the apex exactly at S_f at steady state')
    ctx.row('4.8', 'energy in steady state (min..max, last 2 s)', 'converges to an oscillation',
            f"{fl['energy_min']:.3g}..{fl['energy_max']:.3g} J", '',
            note='model energy (energy.py: eq 3.20 fixed)')
    u = meas['w17.4_unilateral']
    ctx.row('4.7 (real spring)', 'clearance at 17.4 rad/s when the spring can lift off', 0.0,
            u['clearance_max'], 'm', 'clearance',
            note='the spin-up transient starts a jumping orbit the attached-spring analysis '
                 'cannot show' if u['clearance_max'] > 1e-3 else '')
    s = meas['w17.4_sampled']
    ctx.row('beyond', f'sampled 100 Hz FL at 17.4 rad/s, lambda {lam_s:.2f}: speed error',
            '', s['speed_error_max_rel'], '(of omega_d)',
            note=f"mean error {s['speed_error_mean']:.3g} rad/s; saturated samples "
                 f"{s['saturated_samples']}")
    _plot_runs(ctx, d / 'fig4_5_speed_5rad.png',
               {k: runs[k] for k in ('w5_FL', 'w5_noFF')},
               'Fig 4.5: omega_d = 5, lambda = 280, springs attached', cfg, ('w',))
    _plot_runs(ctx, d / 'fig4_6_speed_17rad.png',
               {k: runs[k] for k in ('w17.4_FL', 'w17.4_noFF')},
               'Fig 4.6: omega_d = 17.4, lambda = 280, springs attached', cfg, ('w',))
    _plot_runs(ctx, d / 'fig4_7_height_17rad.png',
               {'attached': runs['w17.4_FL'], 'real spring': r_u, 'sampled 100 Hz': r_s},
               'Fig 4.7: body height at the jump-onset speed 17.4 rad/s', cfg, ('y',))
    _plot_runs(ctx, d / 'fig4_8_energy.png', {'attached': runs['w17.4_FL']},
               'Fig 4.8: mechanical energy, 17.4 rad/s', cfg, ('E',))
    _csv(ctx, d / 'contact.csv', runs, every=1)
    ctx.end()


def run_resonance(ctx):
    d = ctx.begin('resonance')
    cfg = default_config('basketball')
    T = 4.0 if ctx.quick else T_STIFF
    wr = A.resonant_speed(cfg)
    xi_r = A.max_response(cfg)
    ctx.analysis['basketball'] = dict(resonant_speed=wr, max_response=xi_r,
                                      jump_onset_speed=A.jump_onset_speed(cfg),
                                      static_compression=A.static_compression(cfg))
    ctx.log(f'resonance {wr:.2f} rad/s, lambda 280, attached spring, {T:g} s')
    r, inp = bb_run(cfg, 25.7, 280.0, 'none', spring='attached', duration=T)
    m = measures(r, cfg, 25.7)
    ctx.scenario('resonance_attached', inp, m)
    ctx.log('resonance, lambda 280, real spring')
    r_u, inp_u = bb_run(cfg, 25.7, 280.0, 'none', duration=T)
    mu = measures(r_u, cfg, 25.7)
    ctx.scenario('resonance_unilateral', inp_u, mu)
    ctx.row('2.2.2.1', 'resonant speed eq 2.28', 25.7, wr, 'rad/s')
    ctx.row('2.2.2.1', 'maximum response eq 2.30', 0.164, xi_r, 'm')
    ctx.row('4.9', 'max spinner speed error at resonance (lambda 280)', 2.79,
            m['speed_error_max'], 'rad/s', note='thesis lambda for Fig 4.9 not stated')
    ctx.row('4.10', 'height amplitude minus eq 2.30 (springs attached)', 0.0638,
            m['max_displacement'] - xi_r, 'm', 'body_apex',
            note='ours follows eq 2.30: with lambda = 280 the spinner is at constant speed')
    ctx.row('4.2.3', 'max spring deflection at resonance, steady state', 0.133,
            m['max_compression'] - A.static_compression(cfg), 'm',
            note='deflection from the static position (ours); thesis: "maximum spring '
                 'deflection"')
    ctx.row('4.10 (real spring)', 'clearance at resonance, lambda 280, spring can lift off', '',
            mu['clearance_max'], 'm', 'clearance')
    _plot_runs(ctx, d / 'fig4_9_4_10_resonance.png', {'attached': r, 'real spring': r_u},
               'Figs 4.9-4.10: omega_d = 25.7, lambda = 280', cfg, ('w', 'y'))
    _csv(ctx, d / 'resonance.csv', {'attached': r, 'real_spring': r_u}, every=1)
    ctx.end()


def run_jumping(ctx):
    d = ctx.begin('jumping')
    cfg = default_config('basketball')
    T_long = 30.0
    runs, meas, cyc = {}, {}, {}
    combos = [(lam, comp, 'correct') for lam in (10.0, 0.1)
              for comp in ('none', 'consistent', 'printed', 'printed_sign')]
    combos += [(0.1, comp, 'printed') for comp in ('none', 'consistent', 'printed_sign')]
    # sign verdict: the response-curve trend around lambda = 0.1 for each combination
    verdict_combos = [('correct', 'consistent'), ('correct', 'printed_sign'),
                      ('printed', 'consistent'), ('printed', 'printed_sign')]
    combos += [(lam, comp, pivot) for lam in VERDICT_LAMS if lam != 0.1
               for pivot, comp in verdict_combos]
    for lam, comp, pivot in combos:
        long = pivot == 'correct' and comp in ('none', 'consistent') and lam in (0.1, 10.0)
        dur = T_long if long else T_RUN
        label = f'lam{lam:g}_{comp}_{pivot}'
        ctx.log(f'{label}: {dur:g} s')
        r, inp = bb_run(cfg, 25.7, lam, comp, pivot=pivot, duration=dur)
        r20 = _clip(r, T_RUN)
        runs[label] = r
        meas[label] = measures(r20, cfg, 25.7)
        lc, ap = cycle(r, cfg)
        cyc[label] = lc
        meas[label].update(limit_cycle_k=lc['k'], settle_time=lc['settle_time'],
                           n_jumps_run=lc['n_jumps'], run_duration=dur)
        inp['duration'] = T_RUN
        ctx.scenario(f'jumping_{label}', inp, meas[label])
    # rows
    for lam in (10.0, 0.1):
        a, b = meas[f'lam{lam:g}_none_correct'], meas[f'lam{lam:g}_consistent_correct']
        fig = '4.11-4.14' if lam == 10.0 else '(4.17 without)'
        ctx.row(fig, f'lambda {lam:g}, no compensator: limit-cycle period k / settle time',
                'oscillating phase (4.11-4.13)' if lam == 10.0 else '',
                _k_text(a), 'jumps / s', 'clearance', note=f"clearance {a['clearance_max']:.4f} m")
        fig = '4.15-4.16' if lam == 10.0 else '4.17-4.18'
        ctx.row(fig, f'lambda {lam:g}, compensator (consistent): k / settle time',
                'stable periodic', _k_text(b), 'jumps / s', 'clearance',
                note=f"clearance {b['clearance_max']:.4f} m")
        st_a, st_b = a['settle_time'], b['settle_time']
        ctx.row('beyond', f'lambda {lam:g}: compensator effect on the apex settling time',
                'stabilises', _fmt_pair(st_a, st_b), 's (none -> consistent)',
                note=f'runs of {T_long:g} s, 1 % criterion')
    b10 = meas['lam10_consistent_correct']
    ctx.row('4.2.3', 'max spring deflection, lambda 10 with compensator', 0.047,
            b10['max_compression'], 'm')
    b01 = meas['lam0.1_consistent_correct']
    ctx.row('4.18', 'CoM rise, lambda 0.1 with compensator', 'limit cycle',
            b01['com_rise_max'], 'm', 'com_rise')
    for lam in (10.0, 0.1):
        for comp in ('printed', 'printed_sign'):
            mm = meas[f'lam{lam:g}_{comp}_correct']
            ctx.row('3.36/3.37 option', f'lambda {lam:g}, compensator {comp}: k, clearance',
                    '', _k_text(mm), '', 'clearance',
                    note=f"clearance {mm['clearance_max']:.4f} m, mean speed "
                         f"{mm['mean_spinner_speed']:.1f} rad/s")
    verdict = {}
    for pivot, comp in verdict_combos:
        com = [meas[f'lam{lam:g}_{comp}_{pivot}']['com_rise_max'] for lam in VERDICT_LAMS]
        k01 = meas[f'lam0.1_{comp}_{pivot}']['limit_cycle_k']
        inc = bool(np.all(np.diff(com) > 0.0))
        verdict[f'{pivot}/{comp}'] = dict(com_rise=com, increasing=inc, k_at_0_1=k01,
                                          matches_thesis=bool(inc and k01 > 0))
        ctx.row('sign verdict', f'eq 2.1 pivot sign {pivot}, compensator {comp}: Fig 4.19 '
                f'trend (lambda {", ".join(f"{v:g}" for v in VERDICT_LAMS)}) and Fig 4.18 cycle',
                'increasing; periodic', ('increasing' if inc else 'not increasing') + (
                    f'; k = {k01}' if k01 else '; not periodic'), '', 'com_rise',
                note='CoM rise ' + ' / '.join(f'{v:.3f}' for v in com) + ' m')
    ctx.analysis['sign_verdict'] = verdict
    mm = meas['lam0.1_none_printed']
    ctx.row('sign verdict', 'eq 2.1 as printed, lambda 0.1, no compensator', '',
            mm['clearance_max'], 'm', 'clearance',
            note=f"mean speed {mm['mean_spinner_speed']:.1f} rad/s, k = {mm['limit_cycle_k']}")
    ctx.analysis['jumping_limit_cycles'] = {k: v for k, v in cyc.items()}
    _plot_runs(ctx, d / 'fig4_11_4_15_lambda10.png',
               {'no compensator': runs['lam10_none_correct'],
                'compensator': runs['lam10_consistent_correct']},
               'Figs 4.11, 4.15: omega_d = 25.7, lambda = 10', cfg, ('y', 'w'), t0=10.0)
    _plot_runs(ctx, d / 'fig4_14_4_16_energy.png',
               {'no compensator': runs['lam10_none_correct'],
                'compensator': runs['lam10_consistent_correct']},
               'Figs 4.14, 4.16: mechanical energy, lambda = 10', cfg, ('E',), t0=10.0)
    _plot_runs(ctx, d / 'fig4_17_lambda0.1.png',
               {'no compensator': runs['lam0.1_none_correct'],
                'consistent': runs['lam0.1_consistent_correct'],
                'eq 3.37 printed': runs['lam0.1_printed_correct']},
               'Fig 4.17: omega_d = 25.7, lambda = 0.1', cfg, ('y', 'w'), t0=10.0)
    # Fig 4.18: limit cycle in the centre-of-mass phase plane
    fig, ax = ctx.figure(1, 1, figsize=(5.5, 4.5))
    s = cfg.spinner
    Mt = cfg.body.m_m + s.m_p
    for label in ('lam0.1_consistent_correct', 'lam0.1_none_correct'):
        r = runs[label]
        mk = r.t >= r.t[-1] - 4.0
        yG = r.x[:, 0] - s.m_p * s.l_p * np.cos(r.x[:, 1]) / Mt
        vG = r.x[:, 2] + s.m_p * s.l_p * np.sin(r.x[:, 1]) * r.x[:, 3] / Mt
        ax[0, 0].plot(yG[mk], vG[mk], lw=0.8, label=label)
    ax[0, 0].set_xlabel('CoM height [m]')
    ax[0, 0].set_ylabel('CoM velocity [m/s]')
    ax[0, 0].set_title('Fig 4.18: limit cycle (CoM), lambda = 0.1, last 4 s')
    ax[0, 0].legend(fontsize=7)
    ctx.save_figure(fig, d / 'fig4_18_limit_cycle.png')
    # apex sequences
    fig, ax = ctx.figure(1, 1)
    for label in ('lam10_none_correct', 'lam10_consistent_correct', 'lam0.1_none_correct',
                  'lam0.1_consistent_correct'):
        lc, ap = cycle(runs[label], cfg)
        ax[0, 0].plot(ap['t_apex'], ap['y_apex'] - cfg.body.S_f, '.-', ms=3, lw=0.6,
                      label=f'{label} (k={lc["k"]})')
    ax[0, 0].set_xlabel('t [s]')
    ax[0, 0].set_ylabel('apex clearance [m]')
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].set_title('Apex sequences (limit-cycle detection)')
    ctx.save_figure(fig, d / 'apex_sequences.png')
    _csv(ctx, d / 'jumping.csv', {k: _clip(v, T_RUN) for k, v in runs.items()
                                  if k.endswith('_correct')}, every=2)
    ctx.end()


def run_super_jump(ctx):
    d = ctx.begin('super_jump')
    cfg = default_config('basketball')
    runs = {}
    for sat in (False, True):
        label = 'real limits' if sat else 'unlimited'
        ctx.log(f'omega_d 45, lambda 0.08, {label}')
        r, inp = bb_run(cfg, 45.0, 0.08, 'consistent', saturation=sat)
        m = measures(r, cfg, 45.0)
        lc, _ = cycle(r, cfg)
        m.update(limit_cycle_k=lc['k'], settle_time=lc['settle_time'])
        runs[label] = (r, m)
        ctx.scenario(f'super_jump_{"limited" if sat else "unlimited"}', inp, m)
    sens = {}
    for f in (0.9, 1.1):
        ctx.log(f'sensitivity: lambda x {f}')
        r, inp = bb_run(cfg, 45.0, 0.08 * f, 'consistent')
        sens[f] = measures(r, cfg, 45.0)
        ctx.scenario(f'super_jump_unlimited_lambda_x{f}', inp, sens[f])
    m = runs['unlimited'][1]
    for key, defn in (('clearance_max', 'clearance'), ('body_apex_max', 'body_apex'),
                      ('com_rise_max', 'com_rise')):
        ctx.row('4.20', f'super jump (45, 0.08) unlimited: {defn}', 0.6, m[key], 'm', defn,
                note='thesis: "steady state jump height", definition not stated')
    ml = runs['real limits'][1]
    ctx.row('4.20', 'super jump with +/-100 % duty: clearance', '', ml['clearance_max'], 'm',
            'clearance', note=f"com rise {ml['com_rise_max']:.3f} m, max |duty| unlimited "
                              f"{m['max_abs_duty']:.0f} %")
    ctx.row('4.20', 'sensitivity: clearance at lambda x0.9 / x1.1', 'very sensitive',
            _fmt_pair(sens[0.9]['clearance_max'], sens[1.1]['clearance_max']), 'm', 'clearance')
    _plot_runs(ctx, d / 'fig4_20_super_jump.png', {k: v[0] for k, v in runs.items()},
               'Fig 4.20: omega_d = 45, lambda = 0.08', cfg, ('y', 'w', 'duty'), t0=10.0)
    _csv(ctx, d / 'super_jump.csv', {k.replace(' ', '_'): v[0] for k, v in runs.items()})
    ctx.end()


# ---- helpers -------------------------------------------------------------------------------


def _clip(r, T):
    """The first ``T`` seconds of a run (same object type)."""
    from ..loops import Run
    m = r.t <= T + 1e-9
    return Run(r.robot, r.t[m], r.x[m], r.contact[m], r.duty[m],
               {k: v[m] for k, v in r.extra.items() if hasattr(v, '__len__') and len(v) == len(
                   r.t)}, [e for e in r.events if e.t <= T], dict(r.info))


def _k_text(m) -> str:
    k = m.get('limit_cycle_k', 0)
    if not k:
        return 'not periodic'
    st = m.get('settle_time')
    return f'k = {k}, settled at {st:.1f} s' if st is not None and math.isfinite(st) else f'k={k}'


def _fmt_pair(a: Optional[float], b: Optional[float]) -> str:
    f = (lambda v: 'never' if v is None or not math.isfinite(v) else f'{v:.3g}')
    return f'{f(a)} -> {f(b)}'
