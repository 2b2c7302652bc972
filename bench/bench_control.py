#!/usr/bin/env python3
"""Benchmark of the iajr_control studies (issue 4).  Prints numbers; asserts nothing.

Targets on the 2-core reference machine:
  * the Fig 4.19 sweep -- 64 lambda values in [0, 0.126] at omega_d = 25.7 rad/s, 20 s each,
    last 2 s measured -- in under 10 s (continuous form, one BatchSimulator run; the sampled
    100 Hz form is timed too);
  * the full study set (``python -m iajr_control.studies``) in under 2 minutes.

Usage:  PYTHONPATH=src/iajr_sim:src/iajr_control python bench/bench_control.py
        [--skip-studies] [--quick] [--json out.json]
Runs single-process (one heavy process at a time).
"""
import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ('iajr_sim', 'iajr_control'):
    sys.path.insert(0, str(ROOT / 'src' / pkg))

import numpy as np  # noqa: E402

from iajr_control import metrics as M  # noqa: E402
from iajr_control.batch import run_batch  # noqa: E402
from iajr_control.continuous import unlimited_config  # noqa: E402
from iajr_sim.params import default_config  # noqa: E402


def sweep(form, n=64, **kw):
    cfg = default_config('basketball')
    cu = unlimited_config(cfg, 20.0)
    lams = np.linspace(0.0, 0.126, n)
    t0 = time.perf_counter()
    br = run_batch([cu] * n, 25.7, lams, 20.0, form=form, law_cfg=cfg, duty_limit=math.inf,
                   duty_scale=20.0, **kw)
    rows = [M.summarize_basketball(br.robot(i), cfg) for i in range(n)]
    wall = time.perf_counter() - t0
    return wall, np.array([r['com_rise_max'] for r in rows])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--skip-studies', action='store_true', help='only the Fig 4.19 sweeps')
    ap.add_argument('--quick', action='store_true', help='time the --quick study set')
    ap.add_argument('--json', help='also write the results to this file')
    a = ap.parse_args()
    out = {}
    w, com = sweep('continuous', max_step=5e-3)
    out['fig4_19_sweep_continuous_64_s'] = w
    print(f'Fig 4.19 sweep, 64 lambdas x 20 s, continuous (max_step 5 ms): {w:6.2f} s '
          f'(target < 10 s); CoM rise at 0.126: {com[-1]:.4f} m')
    w, com = sweep('sampled', rate_hz=100.0, latency=0.01, sensors='hardware', max_step=5e-3)
    out['fig4_19_sweep_sampled_100Hz_64_s'] = w
    print(f'Fig 4.19 sweep, 64 lambdas x 20 s, sampled 100 Hz:            {w:6.2f} s; '
          f'CoM rise at 0.126: {com[-1]:.4f} m')
    if not a.skip_studies:
        from iajr_control.studies.cli import main as study
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            study(['--out', tmp, '--quiet'] + (['--quick'] if a.quick else []))
            w = time.perf_counter() - t0
            per = json.loads((Path(tmp) / 'summary.json').read_text())['wall_time_s']
        out['study_set_s'] = w
        out['study_wall_time_s'] = per
        print(f'full study set{" (--quick)" if a.quick else ""}: {w:6.1f} s (target < 120 s)')
        for k, v in per.items():
            print(f'    {k:16s} {v:6.1f} s')
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
