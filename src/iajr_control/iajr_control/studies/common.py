"""Shared plumbing of the studies: output folder, progress, the summary table and JSON, plots."""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Dict, Iterable, List, Sequence

import numpy as np

__all__ = ['Context', 'jsonable']

# which jump-height definition each thesis figure shows (metrics.py defines the three)
HEIGHT_DEFINITIONS = {
    'clearance': 'spring-foot clearance y_m - S_f at apex',
    'body_apex': 'main-body apex y_m',
    'com_rise': 'centre-of-mass rise above static equilibrium',
}


def jsonable(v):
    """Plain JSON types (numpy scalars/arrays -> floats/lists; non-finite -> None)."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return [jsonable(x) for x in v.tolist()]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


class Context:
    """Collects the outputs of the studies run in one invocation."""

    def __init__(self, out: Path, quick: bool = False, verbose: bool = True, stream=None):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.quick = quick
        self.verbose = verbose
        self.stream = stream or sys.stderr
        self.rows: List[Dict[str, Any]] = []
        self.scenarios: List[Dict[str, Any]] = []
        self.analysis: Dict[str, Any] = {}
        self.identification: Dict[str, Any] = {}
        self.timings: Dict[str, float] = {}
        self._t0 = time.time()
        self._study = ''

    # ---- progress -------------------------------------------------------------------------
    def log(self, msg: str) -> None:
        if self.verbose:
            el = time.time() - self._t0
            print(f'[iajr-study {el:6.1f} s] {self._study}: {msg}', file=self.stream, flush=True)

    def progress(self, label: str):
        """A ``progress(fraction)`` callback printing every 25 %."""
        state = {'next': 0.25}

        def cb(frac: float):
            if frac >= state['next'] - 1e-9:
                self.log(f'{label} {int(round(100 * frac))} %')
                while state['next'] <= frac + 1e-9:
                    state['next'] += 0.25
        return cb

    def begin(self, name: str) -> Path:
        self._study = name
        self._tb = time.time()
        d = self.out / name
        d.mkdir(parents=True, exist_ok=True)
        self.log('start')
        return d

    def end(self) -> None:
        self.timings[self._study] = time.time() - self._tb
        self.log(f'done in {self.timings[self._study]:.1f} s')

    # ---- results --------------------------------------------------------------------------
    def row(self, ref: str, quantity: str, thesis, ours, unit: str = '',
            definition: str = '', note: str = '', tol: float = 0.05) -> None:
        """One line of the summary table.  ``thesis``/``ours``: numbers or text; the difference
        is computed for numbers, and ``agrees`` is ``yes`` within ``tol`` (relative)."""
        diff = rel = None
        agrees = ''
        if _num(thesis) and _num(ours):
            diff = float(ours) - float(thesis)
            rel = diff / abs(float(thesis)) if float(thesis) != 0.0 else None
            ok = abs(diff) <= tol * abs(float(thesis)) if rel is not None else abs(diff) < 1e-12
            agrees = 'yes' if ok else 'no'
        self.rows.append(dict(study=self._study, ref=ref, quantity=quantity, unit=unit,
                              definition=definition, thesis=thesis, ours=ours, difference=diff,
                              relative=rel, agrees=agrees, note=note))

    def scenario(self, name: str, inputs: Dict[str, Any], measured: Dict[str, Any]) -> None:
        self.scenarios.append(dict(study=self._study, name=name, inputs=jsonable(inputs),
                                   measured=jsonable(measured)))

    # ---- files ----------------------------------------------------------------------------
    @staticmethod
    def save_csv(path: Path, columns: Dict[str, Sequence]) -> None:
        names = list(columns)
        n = max(len(np.atleast_1d(c)) for c in columns.values())
        with open(path, 'w', newline='', encoding='utf-8') as fh:
            w = csv.writer(fh)
            w.writerow(names)
            cols = [np.atleast_1d(np.asarray(columns[k])) for k in names]
            for i in range(n):
                w.writerow([_fmt(c[i]) if i < len(c) else '' for c in cols])

    @staticmethod
    def figure(nrows: int = 1, ncols: int = 1, **kw):
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        kw.setdefault('figsize', (8.0, 2.6 * nrows + 0.6))
        fig, ax = plt.subplots(nrows, ncols, squeeze=False, **kw)
        return fig, ax

    @staticmethod
    def save_figure(fig, path: Path) -> None:
        import matplotlib.pyplot as plt
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    def write_summary(self, studies_run: Iterable[str]) -> None:
        md = ['# iajr thesis studies: summary', '',
              f'Studies: {", ".join(studies_run)}' + ('  (quick mode: shorter runs, fewer '
                                                     'points)' if self.quick else ''), '',
              'Jump heights: ' + '; '.join(f'**{k}** = {v}' for k, v in
                                           HEIGHT_DEFINITIONS.items()) + '.', '',
              '`agrees`: within 5 % of the thesis (numbers only). Where we differ, '
              'docs/control.md explains why; nothing is tuned to match.', '',
              '| study | thesis | quantity | height def. | thesis value | ours | difference | '
              'agrees | note |', '|---|---|---|---|---|---|---|---|---|']
        for r in self.rows:
            d = '' if r['difference'] is None else (
                f"{_fmt(r['difference'])}" + (f" ({100 * r['relative']:+.1f} %)"
                                              if r['relative'] is not None else ''))
            u = f" {r['unit']}" if r['unit'] else ''
            md.append(f"| {r['study']} | {r['ref']} | {r['quantity']} | {r['definition']} | "
                      f"{_fmt(r['thesis'])}{u if _num(r['thesis']) else ''} | "
                      f"{_fmt(r['ours'])}{u if _num(r['ours']) else ''} | {d} | "
                      f"{r['agrees']} | {r['note']} |")
        md += ['', '## Wall time', '', '| study | s |', '|---|---|']
        md += [f'| {k} | {v:.1f} |' for k, v in self.timings.items()]
        (self.out / 'summary.md').write_text('\n'.join(md) + '\n', encoding='utf-8')
        doc = {'studies': list(studies_run), 'quick': self.quick,
               'scenarios': self.scenarios, 'analysis': self.analysis,
               'identification': self.identification, 'table': self.rows,
               'wall_time_s': self.timings}
        (self.out / 'summary.json').write_text(json.dumps(jsonable(doc), indent=1),
                                               encoding='utf-8')


def _num(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) \
        and math.isfinite(float(v))


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return 'yes' if v else 'no'
    if _num(v):
        f = float(v)
        if f == 0.0:
            return '0'
        a = abs(f)
        if a >= 1e4 or a < 1e-3:
            return f'{f:.3e}'
        return f'{f:.4g}'
    if v is None:
        return ''
    if isinstance(v, float) and not math.isfinite(v):
        return 'n/a'
    return str(v)

