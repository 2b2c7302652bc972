"""Study: the tapping robot, thesis Figs 4.21-4.29, including the average forward velocity at
omega_d = 39, lambda = 0.003 with and without the spring compensator (thesis 0.0773 m/s)."""

from __future__ import annotations

import math

from iajr_sim import analysis as A
from iajr_sim.params import default_config
from iajr_sim.simulator import SimulationError, make_model

from .. import metrics as M
from ..compensators import eq_3_39_constants
from ..continuous import ContinuousLaw, unlimited_config
from ..loops import run_continuous

SCALE = 10.0
T_RUN = 20.0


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
    ctx.end()

