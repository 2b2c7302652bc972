"""Study: off-line spinner identification, thesis Figs 4.1-4.4 (and section 6.1's initial
conditions), the printed adaptation sign, and the faster RLS estimator."""

from __future__ import annotations

import math

import numpy as np

from iajr_sim.params import default_config

from ..continuous import GradientIdentificationCT
from ..controller import Controller, ControllerSettings
from ..identification import (THESIS_INITIAL_ESTIMATES, Identification, averaged_error,
                              gradient_time_constants, predict_convergence,
                              save_identification)
from ..loops import run_continuous, run_sampled
from ..plant import spinner_plant

# thesis 4.1
OMEGA_D, LAM, GAMMA1, GAMMA2, T_THESIS = 5.0, 10.0, 0.02, 0.2, 150.0
TOL = 0.02


def settle_time(t, rel_err, tol=TOL):
    """First time after which ``|rel_err| <= tol`` holds to the end (inf if it never does)."""
    bad = np.nonzero(np.abs(rel_err) > tol)[0]
    if bad.size == 0:
        return float(t[0])
    if bad[-1] + 1 >= len(t):
        return math.inf
    return float(t[bad[-1] + 1])


def _t(v, T):
    """A 2 % time for the table: the number, or '> T s' when the run never got there."""
    return v if math.isfinite(v) else f'> {T:g} s (not within the run)'


def run(ctx):
    d = ctx.begin('identification')
    cfg = default_config('fixed_pivot')
    plant = spinner_plant(cfg)
    true = np.array([plant.a2, plant.a3, plant.a4])
    names = ('a2', 'a3', 'a4')
    t_long = 200.0 if ctx.quick else 700.0
    ctx.identification['true_values'] = dict(zip(names, true.tolist()), a1=plant.a1)
    ctx.identification['plant'] = plant.as_dict()

    # 1. continuous gradient (Lemma-1 sign) from the three initial conditions of thesis 6.1
    runs = {}
    for color, phi0 in THESIS_INITIAL_ESTIMATES.items():
        ctx.log(f'gradient, continuous, initial estimates {color} {phi0}, {t_long:g} s')
        law = GradientIdentificationCT(cfg, OMEGA_D, LAM, GAMMA1, GAMMA2, phi0)
        r = run_continuous(cfg, law, t_long, dt=0.5, max_step=0.02)
        runs[color] = r
    # 2. printed sign (eq 3.14), thesis duration
    ctx.log('gradient, continuous, printed sign (eq 3.14), 150 s')
    law = GradientIdentificationCT(cfg, OMEGA_D, LAM, GAMMA1, GAMMA2, (0, 0, 0), law='printed')
    r_pr = run_continuous(cfg, law, T_THESIS, dt=0.5, max_step=0.02)
    # 3. sampled (SimulatedHardware at 100 Hz, encoder counts), gradient and RLS
    t_s = 60.0 if ctx.quick else T_THESIS
    ctx.log(f'gradient, sampled 100 Hz through the simulated hardware, {t_s:g} s')
    ctl = Controller(cfg, ControllerSettings(mode='identify', omega_d=OMEGA_D, lam=LAM,
                                             gamma1=GAMMA1, gamma2=GAMMA2))
    r_sg = run_sampled(cfg, ctl, t_s, progress=ctx.progress('sampled gradient'))
    id_sg = ctl.identification()
    rls = {}
    for color, phi0 in THESIS_INITIAL_ESTIMATES.items():
        ctx.log(f'RLS, sampled 100 Hz, initial estimates {color}, 30 s')
        c = Controller(cfg, ControllerSettings(mode='identify', omega_d=OMEGA_D, lam=LAM,
                                               estimator='rls', phi0=phi0))
        rls[color] = (run_sampled(cfg, c, 30.0), c)

    # ---- measures -------------------------------------------------------------------------
    ident = {}
    for color, r in runs.items():
        Z = r.extra['z']
        rel = (Z - true) / np.abs(true)
        pred = predict_convergence(plant, THESIS_INITIAL_ESTIMATES[color], LAM, GAMMA1, GAMMA2,
                                   OMEGA_D, TOL)
        sim = {n: settle_time(r.t, rel[:, i]) for i, n in enumerate(names)}
        e = r.x[:, 1] - OMEGA_D
        sim['omega'] = settle_time(r.t, e / OMEGA_D)
        i150 = int(np.searchsorted(r.t, T_THESIS))
        ident[color] = dict(initial=THESIS_INITIAL_ESTIMATES[color], predicted=pred,
                            simulated_2pct=sim, at_150s=dict(zip(names, Z[i150].tolist())),
                            final=dict(zip(names, Z[-1].tolist())), duration=t_long)
        ctx.scenario(f'identification_gradient_continuous_{color}',
                     dict(robot='fixed_pivot', omega_d=OMEGA_D, lam=LAM, gamma1=GAMMA1,
                          gamma2=GAMMA2, phi0=THESIS_INITIAL_ESTIMATES[color],
                          form='continuous', saturation=True, duration=t_long,
                          compensator='none'),
                     dict(t_2pct=sim, predicted_t_2pct={n: pred[f't_{n}'] for n in names},
                          final=ident[color]['final'],
                          mean_spinner_speed=float(np.mean(r.x[-100:, 1]))))
    tc = predict_convergence(plant, (0, 0, 0), LAM, GAMMA1, GAMMA2, OMEGA_D, TOL)
    ctx.identification['time_constants'] = {k: tc[k] for k in ('tau2', 'tau34', 'nu', 'phi_H',
                                                               'tau34_simple')}
    ctx.identification['gradient_continuous'] = ident
    Zp = r_pr.extra['z']
    pr_err = float(np.max(np.abs((Zp[-1] - true) / true)))
    ctx.identification['printed_sign'] = dict(final=dict(zip(names, Zp[-1].tolist())),
                                             max_rel_error_final=pr_err,
                                             mean_speed_last_10s=float(np.mean(
                                                 r_pr.x[-100:, 1])))
    Zs = np.stack([r_sg.extra[n] for n in names], axis=1)
    rel_s = (Zs - true) / np.abs(true)
    ctx.identification['gradient_sampled'] = dict(
        final=dict(zip(names, Zs[-1].tolist())), duration=t_s,
        simulated_2pct={n: settle_time(r_sg.t, rel_s[:, i]) for i, n in enumerate(names)})
    rls_out = {}
    for color, (r, c) in rls.items():
        Zr = np.stack([r.extra[n] for n in names], axis=1)
        rel_r = (Zr - true) / np.abs(true)
        rls_out[color] = dict(final=dict(zip(names, Zr[-1].tolist())), a1=c.estimator.a1,
                              simulated_2pct={n: settle_time(r.t, rel_r[:, i])
                                              for i, n in enumerate(names)})
        rls_out[color]['t_all'] = max(rls_out[color]['simulated_2pct'].values())
    ctx.identification['rls_sampled'] = rls_out

    # identification files the controller loads
    blue = runs['blue'].extra['z'][-1]
    save_identification(d / 'spinner_identification_gradient.yaml', Identification(
        *blue.tolist(), robot='fixed_pivot', estimator='gradient',
        conditions=dict(omega_d=OMEGA_D, lam=LAM, gamma1=GAMMA1, gamma2=GAMMA2,
                        duration=t_long, V_b=cfg.motor.V_b, form='continuous'),
        true_values=dict(zip(names, true.tolist()))))
    ir = rls['blue'][1].identification(form='sampled')
    ir.true_values = dict(zip(names, true.tolist()))
    save_identification(d / 'spinner_identification_rls.yaml', ir)
    id_sg.true_values = dict(zip(names, true.tolist()))
    save_identification(d / 'spinner_identification_gradient_sampled.yaml', id_sg)

    # ---- table ----------------------------------------------------------------------------
    cfg12 = cfg.replace(**{'motor.V_b': 12.0})
    p12 = spinner_plant(cfg12)
    ctx.row('6.1', 'a2 = R_g/C2 at 12 V (Maxon speed constant)', 1.165, p12.a2, '%/(rad/s)',
            note='eq 3.4 with R_g for g (erratum)')
    ctx.row('6.1', 'gravity magnitude sqrt(a3^2+a4^2) at 12 V', 29.90, p12.gravity_amplitude,
            '%', note='thesis: measuring tools; ours: Appendix A.2 m_p, l_p (a factor ~2: the '
            'Appendix spinner mass/arm do not give the measured value)')
    b = ident['blue']
    ctx.row('4.2', 'a2^ 2 % time from zero (blue)', 80.0, _t(b['simulated_2pct']['a2'], t_long),
            's',
            note=f"predicted {b['predicted']['t_a2']:.0f} s (tau2 = {tc['tau2']:.1f} s)")
    ctx.row('4.3', 'a3^ 2 % time from zero (blue)', 90.0, _t(b['simulated_2pct']['a3'], t_long),
            's',
            note=f"predicted {b['predicted']['t_a3']:.0f} s (tau34 = {tc['tau34']:.1f} s); "
            'the thesis gains cannot converge in 90 s')
    ctx.row('4.4', 'a4^ 2 % time from zero (blue)', 100.0, _t(b['simulated_2pct']['a4'], t_long),
            's',
            note=f"predicted {b['predicted']['t_a4']:.0f} s")
    ctx.row('4.1', "theta' within 2 % of omega_d to the end (blue)", 120.0,
            _t(b['simulated_2pct']['omega'], t_long), 's')
    for color in ('orange', 'green'):
        o = ident[color]
        ctx.row('6.1', f'all estimates within 2 %, initial {color} (sim / predicted)',
                'n/a (experiment)', _t(max(o['simulated_2pct'][n] for n in names), t_long), 's',
                note=f"predicted {o['predicted']['t_all']:.0f} s")
    for i, n in enumerate(names):
        ctx.row('4.2-4.4', f'{n}^ at 150 s (blue) vs true {true[i]:.4g}', 'converged',
                b['at_150s'][n], '%' if n != 'a2' else '%/(rad/s)',
                note=f'{100 * (b["at_150s"][n] / true[i] - 1):+.1f} % from true')
    ctx.row('3.2 (eq 3.14)', 'printed adaptation sign: max estimate error at 150 s',
            'converges (claimed)', pr_err, '(relative)',
            note='diverges: the printed sign violates Lemma 1')
    rb = rls_out['blue']
    ctx.row('beyond', 'RLS (sampled 100 Hz): all estimates within 2 % (blue / orange / green)',
            '', max(v['t_all'] for v in rls_out.values()), 's',
            note=' / '.join(f"{rls_out[c]['t_all']:.1f}" for c in rls_out)
            + ' s; issue target < 30 s')
    sg = ctx.identification['gradient_sampled']['simulated_2pct']
    ctx.row('beyond', 'gradient law, sampled 100 Hz through the hardware: 2 % times a2/a3/a4',
            '', _t(max(sg.values()), t_s), 's',
            note=' / '.join(f'{v:.0f}' for v in sg.values()) + f' s (run of {t_s:g} s)')

    # ---- plots and CSV --------------------------------------------------------------------
    tcs = gradient_time_constants(plant.a1, LAM, GAMMA1, GAMMA2, OMEGA_D)
    fig, ax = ctx.figure(4, 1, figsize=(8, 10), sharex=True)
    r = runs['blue']
    ax[0, 0].plot(r.t, r.x[:, 1], lw=0.6, label="theta' (blue)")
    ax[0, 0].axhline(OMEGA_D, color='k', lw=0.8, ls='--', label='omega_d')
    ax[0, 0].set_ylabel("theta' [rad/s]")
    ax[0, 0].set_title('Fig 4.1-4.4: gradient identification (Lemma-1 sign), continuous')
    ax[0, 0].legend(loc='lower right')
    for i, n in enumerate(names):
        a = ax[i + 1, 0]
        for color, rr in runs.items():
            a.plot(rr.t, rr.extra['z'][:, i], lw=1.0, label=color,
                   color={'blue': 'C0', 'orange': 'C1', 'green': 'C2'}[color])
            E = averaged_error(rr.t, np.asarray(THESIS_INITIAL_ESTIMATES[color]) - true, tcs)
            a.plot(rr.t, true[i] + E[:, i], lw=0.8, ls=':', color='k')
        a.axhline(true[i], color='k', lw=0.8, ls='--')
        a.axvline(T_THESIS, color='grey', lw=0.6)
        a.set_ylabel(f'{n}^')
    ax[1, 0].legend(title='initial (6.1); dotted: averaged prediction', fontsize=7)
    ax[3, 0].set_xlabel('t [s]')
    ctx.save_figure(fig, d / 'fig4_1-4_4_gradient.png')

    fig, ax = ctx.figure(3, 1, figsize=(8, 7), sharex=True)
    for i, n in enumerate(names):
        a = ax[i, 0]
        for color, (rr, _) in rls.items():
            a.plot(rr.t, rr.extra[n], lw=1.0, label=f'RLS {color}')
        m = runs['blue'].t <= 30.0
        a.plot(runs['blue'].t[m], runs['blue'].extra['z'][m, i], lw=1.0, ls='--',
               label='gradient (blue)')
        a.plot(r_pr.t[r_pr.t <= 30], Zp[r_pr.t <= 30, i], lw=0.8, ls='-.', label='printed sign')
        a.axhline(true[i], color='k', lw=0.8, ls=':')
        a.set_ylabel(f'{n}^')
    ax[0, 0].legend(fontsize=7, ncol=2)
    ax[0, 0].set_title('RLS (sampled, 100 Hz) vs gradient law; printed sign diverges')
    ax[2, 0].set_xlabel('t [s]')
    ctx.save_figure(fig, d / 'estimators_compared.png')
    k = slice(None, None, 2)
    cols = {'t': runs['blue'].t[k]}
    for color, rr in runs.items():
        for i, n in enumerate(names):
            cols[f'{n}_{color}'] = rr.extra['z'][k, i]
    cols['omega_blue'] = runs['blue'].x[k, 1]
    ctx.save_csv(d / 'gradient_continuous.csv', cols)
    ctx.save_csv(d / 'rls_sampled.csv', {'t': rls['blue'][0].t, **{
        f'{n}_{c}': rr.extra[n] for c, (rr, _) in rls.items() for n in names}})
    ctx.end()
