"""Study: the tapping robot, thesis Figs 4.21-4.29, including the average forward velocity at
omega_d = 39, lambda = 0.003 with and without the spring compensator (thesis 0.0773 m/s); and,
beyond the thesis, the hopping map: forward velocity against omega_d (both spin directions) of
the sampled 100 Hz controller within the motor's real limits."""

from __future__ import annotations

import math

import numpy as np

from iajr_sim import analysis as A
from iajr_sim.params import default_config
from iajr_sim.simulator import SimulationError, make_model

from .. import metrics as M
from ..compensators import eq_3_39_constants
from ..continuous import ContinuousLaw, unlimited_config
from ..controller import Controller, ControllerSettings
from ..loops import run_continuous, run_sampled
from ..plant import spinner_plant

SCALE = 10.0
T_RUN = 20.0
# Beyond the thesis: the hopping map of the sampled controller (what the nodes run) within the
# motor's real limits, lambda inside the 100 Hz bound (15.1 for the tapping spinner).
HOP_LAMBDA = 10.0
HOP_SPEEDS = (36.0, 40.0, 45.0, 49.0, 55.0, 60.0)


def tap_run(cfg, omega_d, lam, comp, saturation=False, at_speed=False, duration=T_RUN):
    cu = cfg if saturation else unlimited_config(cfg, SCALE)
    x0 = make_model(cu).static_equilibrium()
    if at_speed:
        x0[5] = omega_d
    law = ContinuousLaw(cfg, omega_d, lam, comp, duty_limit=100.0 if saturation else math.inf,
                        duty_scale=1.0 if saturation else SCALE)
    inputs = dict(robot='tapping', variant=cfg.variant or 'appendix', omega_d=omega_d, lam=lam,
                  compensator=comp, saturation=saturation, duration=duration, form='continuous',
                  start=('static equilibrium, spinner at omega_d' if at_speed else
                         'static equilibrium, spinner at rest hanging down'))
    try:
        r = run_continuous(cu, law, duration, x0=x0, max_step=2.5e-3,
                           duty_scale=1.0 if saturation else SCALE)
    except SimulationError as exc:
        return None, inputs, str(exc)
    return r, inputs, ''


def lifted_time(events, t0: float, t1: float) -> float:
    """Time in [t0, t1] during which the back pivot would have to pull (``pivot_lift`` to
    ``pivot_reload``): outside the thesis's model (docs/physics.md)."""
    total, since = 0.0, None
    for e in sorted(events, key=lambda e: e.t):
        if e.kind == 'pivot_lift':
            since = e.t
        elif e.kind == 'pivot_reload' and since is not None:
            total += max(0.0, min(e.t, t1) - max(since, t0))
            since = None
    if since is not None:
        total += max(0.0, t1 - max(since, t0))
    return total


def hop_run(cfg, omega_d: float, lam: float, comp: str, duration: float = T_RUN):
    """The sampled 100 Hz controller through ``SimulatedHardware`` (sensors, +/-100 % duty,
    one-period latency), true spinner parameters, from static equilibrium at rest."""
    p = spinner_plant(cfg)
    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=omega_d, lam=lam,
                                             compensator=comp, phi0=(p.a2, p.a3, p.a4)))
    r = run_sampled(cfg, ctl, duration, seed=0)
    m = M.summarize_tapping(r, cfg)
    m['lifted_fraction_window'] = lifted_time(r.events, r.t[-1] - 2.0, r.t[-1]) / 2.0
    m['saturated_fraction_window'] = float(np.mean(r.extra['saturated'][r.t >= r.t[-1] - 2.0]))
    inputs = dict(robot='tapping', variant=cfg.variant or 'appendix', omega_d=omega_d, lam=lam,
                  compensator=comp, saturation=True, duration=duration, form='sampled 100 Hz',
                  start='static equilibrium, spinner at rest hanging down')
    return r, inputs, m


def hop_map(ctx, d):
    """Average forward velocity against the desired spinner speed, both spin directions."""
    cfg = default_config('tapping')
    speeds = HOP_SPEEDS[1::2] if ctx.quick else HOP_SPEEDS
    dur = 10.0 if ctx.quick else T_RUN
    rows, traces = [], {}
    for wd in [-w for w in reversed(speeds)] + list(speeds):
        for comp in ('consistent', 'none'):
            if comp == 'none' and abs(wd) != 49.0:
                continue
            ctx.log(f'hopping map: omega_d {wd:+.0f}, lambda {HOP_LAMBDA}, {comp}')
            r, inp, m = hop_run(cfg, wd, HOP_LAMBDA, comp, dur)
            ctx.scenario(f'tapping_hop_{wd:+.0f}_{comp}', inp, m)
            rows.append((wd, comp, m))
            if abs(wd) == 49.0:
                traces[f'omega_d {wd:+.0f}, {comp}'] = r
    for wd in (49.0, -49.0):
        m = {c: mm for w, c, mm in rows if w == wd}
        if 'consistent' not in m:
            continue
        mc, mn = m['consistent'], m.get('none')
        ctx.row('beyond', f'hopping within +/-100 % PWM (sampled 100 Hz, lambda {HOP_LAMBDA:g}, '
                f'compensator): avg forward velocity at omega_d {wd:+.0f}', '',
                mc['avg_forward_velocity'], 'm/s',
                note=(f"no compensator {mn['avg_forward_velocity']:+.4f} m/s; " if mn else '')
                + f"{mc['n_lift_offs_window']} hops in the last 2 s, clearance "
                f"{mc['clearance_max'] * 100:.1f} cm, duty saturated "
                f"{mc['saturated_fraction_window'] * 100:.0f} %, back pivot would pull "
                f"{mc['lifted_fraction_window'] * 100:.0f} % of the time")
    with_comp = [r for r in rows if r[1] == 'consistent']
    best = max(with_comp, key=lambda r: r[2]['avg_forward_velocity'])
    worst = min(with_comp, key=lambda r: r[2]['avg_forward_velocity'])
    ctx.row('beyond', 'hopping map: fastest +x / -x travel (omega_d)', '',
            f"{best[2]['avg_forward_velocity']:+.4f} m/s ({best[0]:+.0f}) / "
            f"{worst[2]['avg_forward_velocity']:+.4f} m/s ({worst[0]:+.0f})", '',
            note='direction and speed of travel depend on the spin direction and speed (map: '
                 'tapping_hopping_map.png); the thesis quotes 0.0773 m/s at 39 rad/s')
    fig, ax = ctx.figure(2, 1, figsize=(8, 7))
    for sign, label in ((-1, 'compensator (consistent)'), (1, None)):
        cons = [r for r in with_comp if r[0] * sign > 0]
        ax[0, 0].plot([r[0] for r in cons], [r[2]['avg_forward_velocity'] for r in cons], 'o-',
                      color='C0', label=label)
    none = [r for r in rows if r[1] == 'none']
    ax[0, 0].plot([r[0] for r in none], [r[2]['avg_forward_velocity'] for r in none], 's',
                  color='C1', label='no compensator')
    ax[0, 0].axhline(0.0, color='k', lw=0.5)
    ax[0, 0].set_xlabel('omega_d [rad/s]')
    ax[0, 0].set_ylabel('avg forward velocity [m/s]\n(last 2 s)')
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title(f'Tapping robot hopping map (Appendix A.2): sampled 100 Hz,\n'
                       f'lambda {HOP_LAMBDA:g}, +/-100 % duty, 20 s from rest', fontsize=10)
    for label, r in traces.items():
        ax[1, 0].plot(r.t, r.x[:, 0], lw=0.8, label=label)
    ax[1, 0].set_xlabel('t [s]')
    ax[1, 0].set_ylabel('X_m [m]')
    ax[1, 0].legend(fontsize=8)
    ctx.save_figure(fig, d / 'tapping_hopping_map.png')
    ctx.save_csv(d / 'tapping_hopping_map.csv', {
        'omega_d': [r[0] for r in rows], 'compensator': [r[1] for r in rows],
        **{k: [r[2][k] for r in rows] for k in (
            'avg_forward_velocity', 'mean_spinner_speed', 'n_lift_offs_window', 'clearance_max',
            'saturated_fraction_window', 'lifted_fraction_window')}})


def run(ctx):
    d = ctx.begin('tapping')
    app, ch2 = default_config('tapping'), default_config('tapping', 'thesis_ch2')
    la, lc = A.tapping_linearization(app, 'thesis'), A.tapping_linearization(ch2, 'thesis')
    ctx.analysis['tapping'] = dict(
        appendix=dict(transition=la.transition_speed(), resonance=la.resonant_speed()),
        thesis_ch2=dict(transition=lc.transition_speed(), resonance=lc.resonant_speed()),
        eq_3_39_constants=dict(appendix=eq_3_39_constants(app), thesis_ch2=eq_3_39_constants(ch2)))
    ctx.row('2.3', 'transition speed (eq 2.33), Appendix A.2', 35.3, la.transition_speed(),
            'rad/s')
    ctx.row('2.3', 'transition speed (eq 2.33), thesis_ch2 variant (h_m, h_p swapped)', 35.3,
            lc.transition_speed(), 'rad/s')
    ctx.row('2.3', 'resonant speed', 49.0, la.resonant_speed(), 'rad/s')
    k_a, k_c = eq_3_39_constants(app), eq_3_39_constants(ch2)
    for name, thesis, key in (('gain (C1 K_v: volts)', 6250.0, 'gain_volts'),
                              ('offset (h_m - S_f)/d', 0.0560, 'offset'),
                              ('l_m / h', 2.76, 'lm_over_h'), ('I*/(l_p m_p h)', 0.978,
                                                              'inertia_over_mlph'),
                              ('J/(2 l_p m_p h)', 132.0, 'J_over_2mlph')):
        ctx.row('3.39', f'eq 3.39 constant {name}', thesis, k_c[key], '',
                note=f'thesis_ch2 variant; Appendix: {k_a[key]:.4g}')
    ctx.row('3.38', 'eq 3.39 gain in duty units (consistent: / C1 C2)', 6250.0, k_c['gain_duty'],
            '%', note='printed divides by C1 K_v: a factor V_b/100 smaller')
    specs = [('4.21-4.23', 35.3, 0.5625, 'none', False),
             ('4.24-4.25', 49.0, 0.00032, 'consistent', False),
             ('4.26-4.27', 39.0, 0.003, 'consistent', False),
             ('4.28-4.29', 39.0, 0.003, 'none', False),
             ('4.26 (eq 3.38 printed, at speed)', 39.0, 0.003, 'printed', True),
             ('4.26 (at speed)', 39.0, 0.003, 'consistent', True),
             ('4.28 (at speed)', 39.0, 0.003, 'none', True)]
    runs = {}
    for cfg, vname in ((ch2, 'thesis_ch2'),):
        for fig, wd, lam, comp, at_speed in specs:
            label = f'{vname} {fig}'
            ctx.log(f'{label}: omega_d {wd}, lambda {lam}, {comp}')
            r, inp, err = tap_run(cfg, wd, lam, comp, at_speed=at_speed,
                                  duration=10.0 if ctx.quick else T_RUN)
            if r is None:
                ctx.scenario(f'tapping_{vname}_{fig}', inp, dict(failed=err))
                ctx.row(fig, f'{vname}: simulation', '', 'failed', '', note=err[:80])
                continue
            m = M.summarize_tapping(r, cfg)
            m['pivot_lift_events'] = sum(1 for e in r.events if e.kind == 'pivot_lift')
            runs[label] = (r, m)
            ctx.scenario(f'tapping_{vname}_{fig}'.replace(' ', '_'), inp, m)

    def v(label):
        return runs[label][1] if label in runs else {}
    for vname in ('thesis_ch2',):
        a = v(f'{vname} 4.26-4.27')
        b = v(f'{vname} 4.28-4.29')
        if a:
            ctx.row('4.26', f'{vname}: avg forward velocity, 39 rad/s, lambda 0.003, compensator',
                    0.0773, a['avg_forward_velocity'], 'm/s',
                    note=f"mean spinner speed {a['mean_spinner_speed']:.1f} rad/s (spinner "
                         'does not spin up: lambda omega_d = 0.12 % of duty)')
        if b:
            ctx.row('4.29', f'{vname}: avg forward velocity, no compensator', 'negative',
                    b['avg_forward_velocity'], 'm/s')
    for lab in ('thesis_ch2 4.26 (at speed)', 'thesis_ch2 4.28 (at speed)',
                'thesis_ch2 4.26 (eq 3.38 printed, at speed)'):
        m = v(lab)
        if m:
            ctx.row(lab.split(' ', 1)[1], f'{lab}: avg forward velocity', '',
                    m['avg_forward_velocity'], 'm/s',
                    note=f"mean spinner speed {m['mean_spinner_speed']:.1f} rad/s")
    m = v('thesis_ch2 4.21-4.23')
    if m:
        ctx.row('4.21-4.23', 'transition run (35.3, 0.5625): spring clearance', '> 0 (jumps above S_f)',
                m['clearance_max'], 'm', 'clearance',
                note=f"avg velocity {m['avg_forward_velocity']:.4f} m/s, mean speed "
                     f"{m['mean_spinner_speed']:.1f} rad/s")
    m = v('thesis_ch2 4.24-4.25')
    if m:
        ctx.row('4.24-4.25', 'resonance run (49, 0.00032): spring clearance', 'unstable',
                m['clearance_max'], 'm', 'clearance',
                note=f"mean spinner speed {m['mean_spinner_speed']:.1f} rad/s")
    # plots
    fig, ax = ctx.figure(3, 1, figsize=(8, 7.5), sharex=True)
    for label, (r, _) in runs.items():
        if not label.startswith('thesis_ch2'):
            continue
        ax[0, 0].plot(r.t, r.x[:, 0], lw=0.8, label=label.split(' ', 1)[1])
        ax[1, 0].plot(r.t, r.x[:, 1], lw=0.8)
        ax[2, 0].plot(r.t, r.x[:, 5], lw=0.8)
    ax[0, 0].set_ylabel('X_m [m]')
    ax[1, 0].set_ylabel('tilt psi [rad]')
    ax[2, 0].set_ylabel("theta' [rad/s]")
    ax[2, 0].set_xlabel('t [s]')
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].set_title('Figs 4.21-4.29: tapping robot (thesis_ch2 parameters, unlimited duty)')
    ctx.save_figure(fig, d / 'fig4_21-4_29_tapping.png')
    cols = {}
    for label, (r, _) in runs.items():
        k = slice(None, None, 2)
        cols.setdefault('t', r.t[k])
        key = label.replace(' ', '_')
        cols[f'X_{key}'] = r.x[k, 0]
        cols[f'psi_{key}'] = r.x[k, 1]
        cols[f'omega_{key}'] = r.x[k, 5]
    ctx.save_csv(d / 'tapping.csv', cols)
    hop_map(ctx, d)
    ctx.end()

