"""Study: the response curve, thesis Fig 4.19 -- steady jump height against lambda in [0, 0.126]
at omega_d = 25.7 rad/s, continuous form (the thesis) against the sampled 100 Hz loop, and the
control rate at which the two agree within 5 %."""

from __future__ import annotations

import math

import numpy as np

from iajr_sim.params import default_config

from .. import metrics as M
from ..batch import run_batch
from ..continuous import unlimited_config

OMEGA_D = 25.7
LAM_MAX = 0.126
SCALE = 20.0
AGREE = 0.05


def sweep(cfg, lams, form, duration=20.0, progress=None, **kw):
    cu = unlimited_config(cfg, SCALE)
    kw.setdefault('max_step', 5e-3)      # 1e-5 relative to 1.25 ms on this sweep
    br = run_batch([cu] * len(lams), OMEGA_D, lams, duration, form=form, law_cfg=cfg,
                   compensator='consistent', duty_limit=math.inf, duty_scale=SCALE,
                   progress=progress, **kw)
    rows = [M.summarize_basketball(br.robot(i), cfg) for i in range(len(lams))]
    return br, rows


def heights(rows, key):
    return np.array([r[key] for r in rows])


def run(ctx):
    d = ctx.begin('response_curve')
    cfg = default_config('basketball')
    n = 16 if ctx.quick else 64
    lams = np.linspace(0.0, LAM_MAX, n)
    ctx.log(f'continuous sweep, {n} lambdas x 20 s (BatchSimulator)')
    _, cont = sweep(cfg, lams, 'continuous', progress=ctx.progress('continuous'))
    ctx.log('sampled 100 Hz sweep (hardware sensors, latency one period)')
    _, samp = sweep(cfg, lams, 'sampled', rate_hz=100.0, latency=0.01, sensors='hardware',
                    progress=ctx.progress('sampled'))
    ctx.log('sampled 100 Hz sweep again with half the integration step (sensitivity)')
    _, samp_f = sweep(cfg, lams, 'sampled', rate_hz=100.0, latency=0.01, sensors='hardware',
                      max_step=2.5e-3, progress=ctx.progress('sampled, 2.5 ms steps'))
    ctx.log('sampled 100 Hz sweep (ideal sampling, zero latency)')
    _, samp0 = sweep(cfg, lams, 'sampled', rate_hz=100.0, latency=0.0, sensors='ideal',
                     progress=ctx.progress('sampled ideal'))
    com_c, com_s, com_0, com_f = (heights(r, 'com_rise_max') for r in (cont, samp, samp0,
                                                                        samp_f))
    clr_c = heights(cont, 'clearance_max')
    jumping = clr_c > 1e-4
    i_on = int(np.argmax(jumping)) if jumping.any() else n
    lam_on = float(lams[i_on]) if jumping.any() else math.nan
    seg = slice(i_on, n)
    dec = int(np.sum(np.diff(com_c[seg]) < -1e-6))
    # rate search on a subset of the jumping part, single-robot high-rate loops
    sub = np.array([0.06, LAM_MAX])
    T_RATE = 12.0                        # the weak-lambda cycles settle within ~5 s
    _, ref_rows = sweep(cfg, sub, 'continuous', duration=T_RATE)
    ref = heights(ref_rows, 'com_rise_max')
    rates = [100, 400, 1600] if ctx.quick else [100, 400, 1600, 3200, 6400]
    rate_res = {}
    agree_rate = math.nan
    for rate in rates:
        vals = []
        for lam in sub:
            _, rr = sweep(cfg, np.array([lam]), 'sampled', duration=T_RATE,
                          rate_hz=float(rate), latency=0.0, sensors='ideal')
            vals.append(rr[0]['com_rise_max'])
        vals = np.array(vals)
        err = float(np.max(np.abs(vals - ref) / ref))
        rate_res[rate] = dict(com_rise=vals.tolist(), max_rel_diff=err)
        ctx.log(f'rate {rate} Hz: max relative difference {100 * err:.1f} %')
        if err <= AGREE:
            agree_rate = float(rate)
            break
    ctx.analysis['response_curve'] = dict(
        lam=lams, rate_search_duration=T_RATE, com_rise_continuous=com_c,
        com_rise_sampled_100Hz=com_s,
        com_rise_sampled_100Hz_ideal=com_0, clearance_continuous=clr_c,
        clearance_sampled_100Hz=heights(samp, 'clearance_max'),
        body_apex_continuous=heights(cont, 'body_apex_max'), jump_onset_lambda=lam_on,
        decreases_in_jumping_part=dec, rate_search=dict(lam=sub, reference=ref, rates=rate_res,
                                                        agree_rate_hz=agree_rate))
    for i, lam in enumerate(lams):
        if i % max(1, n // 8) == 0 or i == n - 1:
            ctx.scenario(f'response_curve_lam{lam:.4f}', dict(
                robot='basketball', omega_d=OMEGA_D, lam=lam, compensator='consistent',
                saturation=False, duration=20.0, form='continuous'), cont[i])
            ctx.scenario(f'response_curve_sampled_lam{lam:.4f}', dict(
                robot='basketball', omega_d=OMEGA_D, lam=lam, compensator='consistent',
                saturation=False, duration=20.0, form='sampled', rate_hz=100.0,
                latency=0.01), samp[i])
    ctx.row('4.19', 'CoM rise increases with lambda over the jumping part (continuous)',
            'monotonically increasing', 'yes' if dec == 0 else f'no ({dec} decreases)', '',
            'com_rise')
    ctx.row('4.19', 'lambda at which jumping starts', '', lam_on, '%/(rad/s)')
    for key, defn in (('com_rise_max', 'com_rise'), ('clearance_max', 'clearance'),
                      ('body_apex_max', 'body_apex')):
        ctx.row('4.19', f'height at lambda = 0.126, continuous ({defn})', 'maximum',
                cont[-1][key], 'm', defn, note='thesis: "maximum response", definition not '
                'stated')
    ctx.row('beyond', 'CoM rise at lambda 0.126: sampled 100 Hz (hardware, 1-period latency)',
            '', com_s[-1], 'm', 'com_rise',
            note=f'{100 * (com_s[-1] / com_c[-1] - 1):+.0f} % vs continuous; ideal sampling '
                 f'{100 * (com_0[-1] / com_c[-1] - 1):+.0f} %')
    mj = jumping & (lams > 0)
    sens = np.abs(com_f[mj] / com_s[mj] - 1.0) if mj.any() else np.array([math.nan])
    ctx.analysis['response_curve']['sampled_step_sensitivity'] = dict(
        median=float(np.median(sens)), max=float(np.max(sens)),
        com_rise_sampled_100Hz_2p5ms=com_f)
    ctx.row('beyond', 'sampled 100 Hz curve: change when the integration step is halved',
            '', float(np.max(sens)), '(max relative)',
            note=f'median {100 * np.median(sens):.1f} %: the quantised sampled loop has '
                 'coexisting cycles at the larger lambdas; the continuous curve changes 1e-5')
    ctx.row('beyond', 'control rate at which sampled (ideal sensors) and continuous agree '
            'within 5 %', '', agree_rate, 'Hz',
            note=', '.join(f'{r} Hz: {100 * v["max_rel_diff"]:.1f} %' for r, v in
                           rate_res.items()))
    fig, ax = ctx.figure(2, 1, figsize=(8, 6.5), sharex=True)
    ax[0, 0].plot(lams, com_c, '.-', label='continuous (thesis form)')
    ax[0, 0].plot(lams, com_s, '.-', label='sampled 100 Hz, sensors, 1-period latency')
    ax[0, 0].plot(lams, com_f, '.', ms=3, label='same, 2.5 ms integration step')
    ax[0, 0].plot(lams, com_0, '.-', label='sampled 100 Hz, ideal, no latency')
    ax[0, 0].set_ylabel('CoM rise [m]')
    ax[0, 0].set_title('Fig 4.19: response curve, omega_d = 25.7 rad/s (last 2 s of 20 s)')
    ax[0, 0].legend(fontsize=7)
    ax[1, 0].plot(lams, clr_c, '.-', label='clearance, continuous')
    ax[1, 0].plot(lams, heights(samp, 'clearance_max'), '.-', label='clearance, sampled 100 Hz')
    ax[1, 0].set_ylabel('foot clearance [m]')
    ax[1, 0].set_xlabel('lambda [%/(rad/s)]')
    ax[1, 0].legend(fontsize=7)
    ctx.save_figure(fig, d / 'fig4_19_response_curve.png')
    fig, ax = ctx.figure(1, 1)
    rr = sorted(rate_res)
    ax[0, 0].semilogx(rr, [100 * rate_res[r]['max_rel_diff'] for r in rr], 'o-')
    ax[0, 0].axhline(100 * AGREE, color='k', ls='--', lw=0.7)
    ax[0, 0].set_xlabel('control rate [Hz]')
    ax[0, 0].set_ylabel('max |sampled - continuous| / continuous [%]')
    ax[0, 0].set_title('CoM rise, sampled vs continuous (ideal sensors, no latency)')
    ctx.save_figure(fig, d / 'rate_search.png')
    ctx.save_csv(d / 'fig4_19_response_curve.csv', {
        'lam': lams, 'com_rise_continuous': com_c, 'com_rise_sampled_100Hz': com_s,
        'com_rise_sampled_100Hz_ideal': com_0, 'com_rise_sampled_100Hz_2p5ms': com_f,
        'clearance_continuous': clr_c, 'clearance_sampled_100Hz': heights(samp, 'clearance_max'),
        'body_apex_continuous': heights(cont, 'body_apex_max'),
        'mean_speed_continuous': heights(cont, 'mean_spinner_speed'),
        'max_abs_duty_continuous': heights(cont, 'max_abs_duty')})
    ctx.end()
