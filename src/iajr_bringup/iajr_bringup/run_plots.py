"""A recording folder (``recorder``'s CSV files) to the figures people look at -- the ROS-free
core of ``plot_run``.

Figures (PNG, each only when its data were recorded):

* ``spinner_speed.png`` -- spinner speed (encoder's backward difference, the controller's
  estimate, the simulator's truth) against the desired ``omega_d``;
* ``height.png`` (basketball, fixed pivot) or ``tilt.png`` (tapping robot) -- IR range, body
  height / centre-of-mass height, or body tilt, with the contact phases shaded;
* ``pwm.png`` -- commanded duty, its terms (feed-forward, feedback, spring compensator) and the
  duty applied at the driver;
* ``estimates.png`` -- the estimates ``a2^, a3^, a4^``;
* ``jump_apexes.png`` -- the apex of every flight phase (``iajr_control.metrics.apex_sequence``:
  simulator truth when recorded, else the IR range with the contact switch).

Time is the recording's ``time`` column (ROS time at reception), relative to the first row of
the recording.
"""

from __future__ import annotations

import math
import os
from typing import Dict, List, Optional

import numpy as np

from .csv_record import TIME_COLUMN, file_stem_for_topic

__all__ = ['Recording', 'plot_recording', 'RecordingError']


class RecordingError(ValueError):
    pass


def _num(s: str) -> float:
    if s == 'True':
        return 1.0
    if s == 'False':
        return 0.0
    try:
        return float(s)
    except ValueError:
        return math.nan


class Table:
    """One CSV file: columns by name as float arrays (strings kept for non-numeric ones)."""

    def __init__(self, path: str):
        import csv
        with open(path, 'r', encoding='utf-8', newline='') as fh:
            rd = csv.reader(fh)
            try:
                self.header = next(rd)
            except StopIteration:
                raise RecordingError(f'{path}: empty file (no header)') from None
            rows = [r for r in rd if len(r) == len(self.header)]
        self.path = path
        self.text = {name: [r[i] for r in rows] for i, name in enumerate(self.header)}
        self._num: Dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.text.get(TIME_COLUMN, []))

    def has(self, name: str) -> bool:
        return name in self.text

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._num:
            if name not in self.text:
                raise KeyError(f'{self.path}: no column {name!r}')
            self._num[name] = np.array([_num(v) for v in self.text[name]], dtype=float)
        return self._num[name]


class Recording:
    """A recording folder: ``Recording(path).table('/iajr/encoder')``."""

    def __init__(self, path: str):
        self.path = os.fspath(path)
        if not os.path.isdir(self.path):
            raise RecordingError(f'{self.path}: not a folder')
        self._tables: Dict[str, Optional[Table]] = {}
        csvs = [f for f in os.listdir(self.path) if f.endswith('.csv')]
        if not csvs:
            raise RecordingError(f'{self.path}: no CSV files (record with '
                                 '`ros2 run iajr_bringup recorder`)')
        self.t0 = math.inf
        for f in csvs:
            tab = self._load(os.path.join(self.path, f))
            if tab is not None and len(tab):
                self.t0 = min(self.t0, float(np.nanmin(tab[TIME_COLUMN])))
        if not math.isfinite(self.t0):
            self.t0 = 0.0

    def _load(self, path: str) -> Optional[Table]:
        if path not in self._tables:
            self._tables[path] = Table(path) if os.path.exists(path) else None
        return self._tables[path]

    def table(self, topic: str) -> Optional[Table]:
        """The first layout of ``topic`` (None when not recorded or empty)."""
        tab = self._load(os.path.join(self.path, file_stem_for_topic(topic) + '.csv'))
        return tab if tab is not None and len(tab) else None

    def t(self, tab: Table) -> np.ndarray:
        return tab[TIME_COLUMN] - self.t0


def _fig(n=1, height=3.2):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(n, 1, figsize=(8.0, height * n), sharex=True, squeeze=False)
    return plt, fig, axes[:, 0]


def _save(plt, fig, path, written):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def _shade_contact(ax, rec: Recording, contact: Optional[Table]):
    if contact is None or not contact.has('in_contact'):
        return
    t = rec.t(contact)
    c = contact['in_contact'] > 0.5
    if not len(t):
        return
    edges = np.flatnonzero(np.diff(c.astype(int))) + 1
    starts = [0] + list(edges)
    ends = list(edges) + [len(c)]
    for i0, i1 in zip(starts, ends):
        if c[i0]:
            ax.axvspan(t[i0], t[min(i1, len(t) - 1)], color='0.9', lw=0, zorder=0)


def plot_recording(path: str, out_dir: Optional[str] = None, namespace: str = '/iajr'
                   ) -> Dict[str, object]:
    """Write the figures of the recording at ``path`` into ``out_dir`` (default
    ``<path>/plots``). Returns ``{'figures': [paths], 'summary': {...}}``."""
    rec = Recording(path)
    out_dir = out_dir or os.path.join(rec.path, 'plots')
    os.makedirs(out_dir, exist_ok=True)
    ns = namespace.rstrip('/')
    enc = rec.table(f'{ns}/encoder')
    rng = rec.table(f'{ns}/ir_range')
    con = rec.table(f'{ns}/contact')
    pwm = rec.table(f'{ns}/pwm_cmd')
    cst = rec.table(f'{ns}/controller_state')
    gt = rec.table(f'{ns}/ground_truth')
    raw = rec.table(f'{ns}/raw_sensors')
    written: List[str] = []
    summary: Dict[str, object] = {}
    robot = gt.text['robot'][0] if gt is not None and gt.has('robot') and len(gt) else ''

    # 1. spinner speed
    if enc is not None or cst is not None or gt is not None:
        plt, fig, (ax,) = _fig(1, 3.6)
        if enc is not None:
            ax.plot(rec.t(enc), enc['angular_velocity'], lw=0.6, color='C0',
                    label='encoder (backward difference)')
        if cst is not None:
            ax.plot(rec.t(cst), cst['spinner_velocity'], lw=0.8, color='C1',
                    label='controller estimate')
            ax.plot(rec.t(cst), cst['omega_d'], lw=1.5, color='k', ls='--', label='omega_d')
            e = cst['tracking_error'][-min(len(cst), 200):]
            summary['speed_error_rms_last_2s'] = float(np.sqrt(np.mean(e ** 2)))
        if gt is not None:
            ax.plot(rec.t(gt), gt['spinner_velocity'], lw=0.6, color='C2', alpha=0.8,
                    label='true (sim)')
        ax.set_ylabel('spinner speed [rad/s]')
        ax.set_xlabel('time [s]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title('Spinner speed')
        _save(plt, fig, os.path.join(out_dir, 'spinner_speed.png'), written)

    # 2. height or tilt
    if robot == 'tapping' and gt is not None:
        plt, fig, (ax,) = _fig(1, 3.6)
        ax.plot(rec.t(gt), np.degrees(gt['body_tilt']), color='C0', label='body tilt (sim)')
        ax.set_ylabel('tilt psi [deg]')
        ax.set_xlabel('time [s]')
        _shade_contact(ax, rec, con)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title('Body tilt (contact phases shaded)')
        _save(plt, fig, os.path.join(out_dir, 'tilt.png'), written)
    elif rng is not None or gt is not None:
        plt, fig, (ax,) = _fig(1, 3.6)
        if rng is not None:
            r = rng['range'].copy()
            r[~np.isfinite(r)] = np.nan
            ax.plot(rec.t(rng), 100 * r, '.', ms=2, color='C0', label='IR range')
        if gt is not None:
            ax.plot(rec.t(gt), 100 * gt['body_height'], lw=0.8, color='C1',
                    label='body height (sim)')
        ax.set_ylabel('height [cm]')
        ax.set_xlabel('time [s]')
        _shade_contact(ax, rec, con)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title('Height (contact phases shaded)')
        _save(plt, fig, os.path.join(out_dir, 'height.png'), written)

    # 3. PWM
    if pwm is not None or cst is not None or raw is not None:
        plt, fig, (ax,) = _fig(1, 3.6)
        if cst is not None:
            for col, lab in (('u_feedforward', 'feed-forward'), ('u_feedback', 'feedback'),
                             ('u_spring_compensator', 'spring compensator')):
                ax.plot(rec.t(cst), cst[col], lw=0.6, label=lab)
        if pwm is not None:
            ax.plot(rec.t(pwm), pwm['duty'], lw=1.0, color='k', label='commanded duty')
        if raw is not None and raw.has('duty_applied'):
            ax.plot(rec.t(raw), raw['duty_applied'], lw=0.8, color='C3', ls='--',
                    label='applied at the driver')
        ax.axhline(100, color='0.5', lw=0.5)
        ax.axhline(-100, color='0.5', lw=0.5)
        ax.set_ylabel('duty [%]')
        ax.set_xlabel('time [s]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title('PWM duty')
        _save(plt, fig, os.path.join(out_dir, 'pwm.png'), written)

    # 4. estimates
    if cst is not None:
        plt, fig, axes = _fig(3, 2.2)
        for ax, name, unit in zip(axes, ('a2', 'a3', 'a4'), ('%/(rad/s)', '%', '%')):
            ax.plot(rec.t(cst), cst[name], color='C0')
            ax.set_ylabel(f'{name}^ [{unit}]')
            ax.grid(True, alpha=0.3)
            summary[name] = float(cst[name][-1])
        axes[-1].set_xlabel('time [s]')
        axes[0].set_title('Spinner parameter estimates')
        _save(plt, fig, os.path.join(out_dir, 'estimates.png'), written)

    # 5. jump apexes
    apex = None
    if gt is not None and gt.has('in_contact') and robot != 'tapping':
        from iajr_control.metrics import apex_sequence
        apex = apex_sequence(rec.t(gt), gt['body_height'], gt['in_contact'] > 0.5,
                             com=gt['com_height'] if gt.has('com_height') else None)
        source = 'body height (sim truth)'
    elif rng is not None and con is not None:
        from iajr_control.metrics import apex_sequence
        t_r = rec.t(rng)
        r = rng['range'].copy()
        r[~np.isfinite(r)] = np.nan
        # contact at the range samples' times (both topics come from the same frame at 100 Hz)
        t_c = rec.t(con)
        idx = np.clip(np.searchsorted(t_c, t_r), 0, len(t_c) - 1)
        apex = apex_sequence(t_r, np.nan_to_num(r, nan=-np.inf), con['in_contact'][idx] > 0.5)
        source = 'IR range'
    if apex is not None and len(apex['t_apex']):
        plt, fig, (ax,) = _fig(1, 3.4)
        ax.plot(apex['t_apex'], 100 * apex['y_apex'], 'o-', ms=4, label=f'apex ({source})')
        if len(apex['com_apex']):
            ax.plot(apex['t_apex'], 100 * apex['com_apex'], 's-', ms=3,
                    label='centre-of-mass rise (sim)')
        ax.set_ylabel('apex [cm]')
        ax.set_xlabel('time [s]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f'Jump apexes ({len(apex["t_apex"])} jumps)')
        _save(plt, fig, os.path.join(out_dir, 'jump_apexes.png'), written)
        last = apex['y_apex'][-min(5, len(apex['y_apex'])):]
        summary['jumps'] = int(len(apex['t_apex']))
        summary['apex_last5_mean'] = float(np.mean(last))
    if not written:
        raise RecordingError(f'{rec.path}: none of the iajr topics under {ns}/ was recorded')
    return {'figures': written, 'summary': summary}
