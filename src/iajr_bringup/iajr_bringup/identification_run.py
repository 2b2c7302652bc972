"""Bench identification of the spinner (thesis 3.2, 6.1): the stop rule, the run's trace, the
saved result and the comparison of runs -- the ROS-free core of ``bench_identify``.

Stop rule (thesis 6.1): "The system identification was ended when the change in any parameter
in one step is less than 0.0013. Each step was 10 milliseconds." ``StopRule`` applies it to
the estimates ``(a2^, a3^, a4^)`` the control node publishes every step
(``iajr_msgs/ControllerState``), with three guards the thesis left to the operator:

* ``min_duration`` [s]: no stop before the estimates have adapted this long (at the start they
  may sit still because the speed error is still small, or frozen until the encoder's index is
  seen); time while the controller is disabled (``pause``) does not count;
* ``hold`` [s]: the rule must hold for every step of a window this long, not just one step (a
  single step of small change happens at every zero crossing of the speed error; ``hold=0`` is
  the rule literally);
* ``timeout`` [s]: the run ends unconverged.

Changes are per 10 ms step: if messages arrive at another period (another control rate, or a
lost message), the change between two messages is scaled to 10 ms (``|da| * 0.01 / dt``); a gap
longer than ``max_gap`` restarts the hold window.

``IdentificationTrace`` keeps the time series (bounded: one row per step; an hour at 100 Hz is
~360,000 rows of 7 floats, 20 MB) for the progress line, the CSV and the comparison plot
(thesis Figs 6.1-6.3: one panel per estimate, one curve per initial condition).
``save_result`` writes the ``iajr_control.identification`` file the control mode loads,
atomically: a Ctrl-C at any moment leaves the old file or the complete new one.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import math
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from iajr_sim.files import atomic_write_text

__all__ = ['THESIS_THRESHOLD', 'THESIS_STEP', 'StopRule', 'IdentificationTrace',
           'save_result', 'load_trace', 'plot_comparison', 'parse_initial',
           'THESIS_INITIAL_ESTIMATES']

THESIS_THRESHOLD = 0.0013    # thesis 6.1: largest change of any estimate in one step
THESIS_STEP = 0.01           # [s] thesis 6.1: each step was 10 ms

# Thesis 6.1, table: initial estimates (a2, a3, a4) of the three experiments.
THESIS_INITIAL_ESTIMATES = {'blue': (0.0, 0.0, 0.0), 'orange': (0.0, 10.0, 10.0),
                            'green': (2.3, 30.0, 30.0)}


@dataclass
class StopRule:
    """The thesis's stop rule with its guards (module docstring). Feed ``update(t, phi)`` with
    every published estimate; it returns ``None`` while running, else ``'converged'`` or
    ``'timeout'``."""

    threshold: float = THESIS_THRESHOLD
    step: float = THESIS_STEP
    min_duration: float = 20.0
    hold: float = 1.0
    timeout: float = 600.0
    max_gap: float = 0.1
    # state
    t0: Optional[float] = None
    t_prev: Optional[float] = None
    phi_prev: Optional[np.ndarray] = None
    quiet_since: Optional[float] = None
    last_change: float = math.inf       # latest per-step change (max over the estimates)
    active: float = 0.0                 # [s] time spent adapting (excludes pauses and gaps)
    reason: Optional[str] = None

    def __post_init__(self):
        for name in ('threshold', 'step', 'min_duration', 'hold', 'timeout', 'max_gap'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f'{name} must be a finite number >= 0, got {v!r}')
        if self.threshold <= 0 or self.step <= 0:
            raise ValueError('threshold and step must be > 0')
        if self.timeout < self.min_duration:
            raise ValueError(f'timeout ({self.timeout} s) must be >= min_duration '
                             f'({self.min_duration} s)')

    @property
    def elapsed(self) -> float:
        return 0.0 if self.t0 is None or self.t_prev is None else self.t_prev - self.t0

    @property
    def quiet_for(self) -> float:
        """[s] how long the rule has held."""
        if self.quiet_since is None or self.t_prev is None:
            return 0.0
        return self.t_prev - self.quiet_since

    def pause(self, t: Optional[float] = None) -> Optional[str]:
        """The estimates are not adapting at time ``t`` (controller disabled, sensors stale):
        not evidence of convergence, so the hold window restarts and the time does not count
        towards ``min_duration`` (it does towards ``timeout``)."""
        self.quiet_since = None
        self.last_change = math.inf
        self.phi_prev = None
        if t is not None:
            t = float(t)
            if self.t0 is None:
                self.t0 = t
            self.t_prev = t
            if self.reason is None and t - self.t0 >= self.timeout:
                self.reason = 'timeout'
        return self.reason

    def update(self, t: float, phi: Sequence[float]) -> Optional[str]:
        if self.reason is not None:
            return self.reason
        phi = np.asarray(phi, dtype=float).reshape(-1)
        t = float(t)
        if self.t0 is None or self.t_prev is None:
            if self.t0 is None:
                self.t0 = t
            self.t_prev, self.phi_prev = t, phi
            return None
        dt = t - self.t_prev
        if not dt > 0:                    # repeated or out-of-order stamp: ignore
            return None
        if self.phi_prev is None or dt > self.max_gap or not np.all(np.isfinite(phi)):
            self.quiet_since = None
            self.last_change = math.inf
        else:
            self.active += dt
            self.last_change = float(np.max(np.abs(phi - self.phi_prev))) * self.step / dt
            if self.last_change < self.threshold:
                if self.quiet_since is None:
                    self.quiet_since = self.t_prev
            else:
                self.quiet_since = None
        self.t_prev, self.phi_prev = t, phi
        elapsed = t - self.t0
        if self.active >= self.min_duration - 1e-9 and self.quiet_since is not None \
                and t - self.quiet_since >= self.hold - 1e-9:
            self.reason = 'converged'
        elif elapsed >= self.timeout:
            self.reason = 'timeout'
        return self.reason


_TRACE_COLUMNS = ('t', 'a2', 'a3', 'a4', 'tracking_error', 'spinner_velocity', 'duty')


@dataclass
class IdentificationTrace:
    """The time series of one identification run (``t`` relative to its start)."""

    label: str = ''
    initial: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    rows: List[Tuple[float, ...]] = field(default_factory=list)
    t0: Optional[float] = None

    def add(self, t: float, a2: float, a3: float, a4: float, tracking_error: float = math.nan,
            spinner_velocity: float = math.nan, duty: float = math.nan) -> None:
        if self.t0 is None:
            self.t0 = float(t)
        self.rows.append((float(t) - self.t0, float(a2), float(a3), float(a4),
                          float(tracking_error), float(spinner_velocity), float(duty)))

    def array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, len(_TRACE_COLUMNS))

    def column(self, name: str) -> np.ndarray:
        return self.array()[:, _TRACE_COLUMNS.index(name)]

    @property
    def duration(self) -> float:
        return self.rows[-1][0] if self.rows else 0.0

    def rms_error(self, window: float = 2.0) -> float:
        """RMS speed error over the last ``window`` seconds."""
        a = self.array()
        if not len(a):
            return math.nan
        sel = a[:, 0] >= a[-1, 0] - window
        return float(np.sqrt(np.mean(a[sel, 4] ** 2)))

    def write_csv(self, path) -> str:
        """Write the trace atomically (header: the column names; ``# label`` and
        ``# initial`` comment lines first)."""
        fh = io.StringIO()
        fh.write(f'# label: {self.label}\n')
        fh.write('# initial: ' + ','.join(repr(float(v)) for v in self.initial) + '\n')
        w = csv.writer(fh, lineterminator='\n')
        w.writerow(_TRACE_COLUMNS)
        for r in self.rows:
            w.writerow([repr(v) for v in r])
        atomic_write_text(path, fh.getvalue())
        return str(path)


def load_trace(path) -> IdentificationTrace:
    """Read a trace written by ``IdentificationTrace.write_csv``."""
    label, initial = os.path.splitext(os.path.basename(str(path)))[0], (math.nan,) * 3
    rows = []
    with open(path, 'r', encoding='utf-8') as fh:
        header = None
        for line in fh:
            if line.startswith('# label:'):
                label = line.split(':', 1)[1].strip() or label
                continue
            if line.startswith('# initial:'):
                initial = tuple(float(v) for v in line.split(':', 1)[1].split(','))
                continue
            if line.startswith('#') or not line.strip():
                continue
            if header is None:
                header = next(csv.reader([line]))
                if tuple(header) != _TRACE_COLUMNS:
                    raise ValueError(f'{path}: not an identification trace (columns {header})')
                continue
            rows.append(tuple(float(v) for v in next(csv.reader([line]))))
    tr = IdentificationTrace(label=label, initial=initial, rows=rows, t0=0.0)
    return tr


def save_result(path, a2: float, a3: float, a4: float, *, robot: str = '',
                estimator: str = '', conditions: Optional[Dict[str, object]] = None,
                true_values: Optional[Dict[str, float]] = None) -> str:
    """Write the identification file the control mode loads
    (``iajr_control.identification.save_identification`` format), atomically. The conditions
    get the date (ISO 8601, UTC) if they do not have one."""
    from iajr_control.identification import Identification, save_identification
    cond = dict(conditions or {})
    cond.setdefault('date', _dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds'))
    for k, v in list(cond.items()):
        if isinstance(v, tuple):
            cond[k] = [float(x) for x in v]
    ident = Identification(a2=float(a2), a3=float(a3), a4=float(a4), robot=robot,
                           estimator=estimator, conditions=cond, true_values=true_values)
    for name, v in (('a2', a2), ('a3', a3), ('a4', a4)):
        if not math.isfinite(float(v)):
            raise ValueError(f'refusing to save a non-finite estimate {name} = {v!r}')
    return save_identification(path, ident)            # atomic (temp file + rename)


def parse_initial(text: str) -> Tuple[float, float, float]:
    """``'a2,a3,a4'`` (or a thesis colour: ``blue``, ``orange``, ``green``) -> 3 floats."""
    key = str(text).strip().lower()
    if key in THESIS_INITIAL_ESTIMATES:
        return THESIS_INITIAL_ESTIMATES[key]
    parts = [p for p in key.replace(' ', ',').split(',') if p]
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f'initial estimates must be three numbers a2,a3,a4 (or one of '
                         f'{", ".join(THESIS_INITIAL_ESTIMATES)}), got {text!r}')
    return vals


def plot_comparison(traces: Sequence[IdentificationTrace], path,
                    true_values: Optional[Dict[str, float]] = None,
                    title: str = '') -> str:
    """One figure, one panel per estimate (a2, a3, a4: thesis Figs 6.1-6.3) plus the speed
    error, one curve per run. Returns the path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8.0, 9.0), sharex=True)
    units = {'a2': '%/(rad/s)', 'a3': '%', 'a4': '%'}
    for i, tr in enumerate(traces):
        a = tr.array()
        if not len(a):
            continue
        ini = ', '.join(f'{v:g}' for v in tr.initial)
        lab = f'{tr.label} (initial {ini})' if tr.label else f'initial {ini}'
        for k, name in enumerate(('a2', 'a3', 'a4')):
            axes[k].plot(a[:, 0], a[:, 1 + k], color=f'C{i}', lw=1.2, label=lab)
        axes[3].plot(a[:, 0], a[:, 4], color=f'C{i}', lw=0.6)
    for k, name in enumerate(('a2', 'a3', 'a4')):
        if true_values and name in true_values:
            axes[k].axhline(true_values[name], color='k', ls=':', lw=1, label='true (sim)')
        axes[k].set_ylabel(f'{name}^ [{units[name]}]')
        axes[k].grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[3].set_ylabel('speed error [rad/s]')
    axes[3].set_xlabel('time [s]')
    axes[3].grid(True, alpha=0.3)
    axes[0].set_title(title or 'Spinner identification from different initial estimates '
                      '(thesis 6.1)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
