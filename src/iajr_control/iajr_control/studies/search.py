"""Study (beyond the thesis): the highest steady jump of the basketball robot within the motor's
real limits (+/-100 % PWM at the battery voltage), over a grid of (omega_d, lambda), with the
sampled controller as it will run (100 Hz, sensors, one-period latency, gains below the
stability bound) -- against the thesis's headline of 0.25 m."""

from __future__ import annotations

import numpy as np

from iajr_sim.params import default_config

from .. import metrics as M
from ..batch import run_batch
from ..sampled import sampled_bound


def steady_height(row):
    """Lowest apex clearance of the jumps in the last 2 s (the height the robot sustains)."""
    c = row['clearance_last']
    return float(min(c)) if len(c) >= 2 else 0.0


def grid(cfg, wds, lams, ctx, label):
    W, L = np.meshgrid(wds, lams, indexing='ij')
    w, lam = W.ravel(), L.ravel()
    br = run_batch([cfg] * len(w), w, lam, 20.0, form='sampled', compensator='consistent',
                   rate_hz=100.0, latency=0.01, sensors='hardware', duty_limit=100.0,
                   progress=ctx.progress(label))
    rows = [M.summarize_basketball(br.robot(i), cfg) for i in range(len(w))]
    for r, i in zip(rows, range(len(w))):
        r['steady_clearance'] = steady_height(r)
        r['saturated_fraction'] = float(np.mean(br.saturated[-200:, i]))
    return w, lam, rows


def run(ctx):
    d = ctx.begin('search')
    cfg = default_config('basketball')
    bound = sampled_bound(cfg, 100.0).bound
    n = 5 if ctx.quick else 8
    wds = np.linspace(15.0, 45.0, n)
    lams = np.geomspace(0.02, 0.95 * bound, n)
    ctx.log(f'coarse grid {n} x {n}, sampled 100 Hz, +/-100 %, lambda < bound {bound:.2f}')
    w, lam, rows = grid(cfg, wds, lams, ctx, 'coarse')
    h = np.array([r['steady_clearance'] for r in rows])
    i = int(np.argmax(h))
    w0, l0 = w[i], lam[i]
    ctx.log(f'refine around omega_d {w0:.1f}, lambda {l0:.3f}')
    dw = (wds[1] - wds[0])
    wds2 = np.linspace(max(w0 - dw, 5.0), w0 + dw, n)
    lams2 = np.geomspace(max(l0 / 2.5, 0.005), min(l0 * 2.5, 0.95 * bound), n)
    w2, lam2, rows2 = grid(cfg, wds2, lams2, ctx, 'refined')
    W = np.concatenate([w, w2])
    Lm = np.concatenate([lam, lam2])
    R = rows + rows2
    H = np.array([r['steady_clearance'] for r in R])
    j = int(np.argmax(H))
    best = R[j]
    ctx.analysis['search'] = dict(omega_d=W, lam=Lm, steady_clearance=H,
                                  com_rise=[r['com_rise_max'] for r in R],
                                  best=dict(omega_d=W[j], lam=Lm[j], **{
                                      k: v for k, v in best.items() if k != 'clearance_last'}),
                                  bound=bound)
    ctx.scenario('search_best', dict(robot='basketball', omega_d=W[j], lam=Lm[j],
                                     compensator='consistent', saturation=True, duration=20.0,
                                     form='sampled', rate_hz=100.0, latency=0.01), best)
    # the same gains on the real sampled loop (SimulatedHardware, sensor noise on)
    from ..controller import Controller, ControllerSettings
    from ..loops import run_sampled
    from ..plant import spinner_plant
    p = spinner_plant(cfg)
    ctx.log(f'check on the simulated hardware (noise on): omega_d {W[j]:.1f}, lambda {Lm[j]:.3f}')
    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=float(W[j]),
                                             lam=float(Lm[j]), compensator='consistent',
                                             phi0=(p.a2, p.a3, p.a4)))
    hw = M.summarize_basketball(run_sampled(cfg, ctl, 20.0), cfg)
    hw['steady_clearance'] = steady_height(hw)
    ctx.scenario('search_best_on_simulated_hardware', dict(
        robot='basketball', omega_d=W[j], lam=Lm[j], compensator='consistent', saturation=True,
        duration=20.0, form='sampled', rate_hz=100.0, latency=0.01, sensors='SimulatedHardware'),
        hw)
    note = (f"at omega_d = {W[j]:.1f} rad/s, lambda = {Lm[j]:.3g}; body apex "
            f"{best['body_apex_max']:.3f} m, CoM rise {best['com_rise_max']:.3f} m; saturated "
            f"{100 * best['saturated_fraction']:.0f} % of the last 2 s")
    ctx.row('abstract', 'highest steady jump within +/-100 % PWM (sampled controller)', 0.25,
            float(H[j]), 'm', 'clearance', note=note + '; thesis definition not stated')
    ctx.row('abstract', 'same run, CoM rise', 0.25, best['com_rise_max'], 'm', 'com_rise')
    ctx.row('abstract', 'same gains through SimulatedHardware (sensor noise on): clearance', 0.25,
            hw['steady_clearance'], 'm', 'clearance',
            note=f"CoM rise {hw['com_rise_max']:.3f} m")
    fig, ax = ctx.figure(1, 1, figsize=(7, 5))
    sc = ax[0, 0].scatter(W, Lm, c=H, s=40, cmap='viridis')
    ax[0, 0].set_yscale('log')
    ax[0, 0].plot([W[j]], [Lm[j]], 'r*', ms=14)
    fig.colorbar(sc, ax=ax[0, 0], label='steady clearance [m]')
    ax[0, 0].set_xlabel('omega_d [rad/s]')
    ax[0, 0].set_ylabel('lambda [%/(rad/s)]')
    ax[0, 0].set_title('Highest steady jump within +/-100 % PWM (sampled, 100 Hz)')
    ctx.save_figure(fig, d / 'search.png')
    ctx.save_csv(d / 'search.csv', {'omega_d': W, 'lam': Lm, 'steady_clearance': H,
                                    'com_rise': [r['com_rise_max'] for r in R],
                                    'body_apex': [r['body_apex_max'] for r in R],
                                    'mean_speed': [r['mean_spinner_speed'] for r in R],
                                    'saturated_fraction': [r['saturated_fraction'] for r in R]})
    ctx.end()

