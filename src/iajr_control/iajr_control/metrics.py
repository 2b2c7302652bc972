"""Measures of a recorded run: jumps, apexes, limit cycles, speeds, forward progress.

Jump height, three ways (issue 4 conventions; ``y_m`` is the basketball robot's body height, the
spring attachment point):

* ``clearance`` -- spring-foot clearance above the ground at the apex, ``max(y_m) - S_f``;
* ``body_apex`` -- the main body's apex ``max(y_m)`` (height above the ground);
* ``com_rise``  -- the apex of the centre of mass above its static-equilibrium height
  (``y_m - m_p l_p cos(theta)/M``, eq 2.11; what thesis Fig 4.18 plots, "in terms of the centre of
  mass", after Lees).

Apexes are per flight phase (lift-off to touch-down), refined by a parabola through the three
samples around the sampled maximum.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

__all__ = ['flights', 'apex_sequence', 'limit_cycle', 'summarize_basketball',
           'summarize_tapping', 'speed_error']


def _refine(t, v, i):
    if 0 < i < len(v) - 1:
        y0, y1, y2 = v[i - 1], v[i], v[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            s = 0.5 * (y0 - y2) / den
            if abs(s) <= 1.0:
                return t[i] + s * (t[i + 1] - t[i]), y1 - 0.25 * (y0 - y2) * s
    return t[i], v[i]


def flights(contact: np.ndarray) -> List[tuple]:
    """``(i_start, i_end)`` index ranges of the flight phases (contact false), complete ones
    only (a lift-off and a touch-down inside the record)."""
    c = np.asarray(contact, dtype=bool)
    out = []
    i = 0
    n = len(c)
    while i < n and not c[i]:
        i += 1                      # skip a flight in progress at the start
    while i < n:
        while i < n and c[i]:
            i += 1
        j = i
        while j < n and not c[j]:
            j += 1
        if i < n and j < n:
            out.append((i, j))
        i = j
    return out


def apex_sequence(t, y, contact, com=None) -> Dict[str, np.ndarray]:
    """Per flight: apex time, ``y`` apex (refined), ``com`` apex (refined), lift-off time."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    com = None if com is None else np.asarray(com, dtype=float)
    ta, ya, ca, tl = [], [], [], []
    for i0, i1 in flights(contact):
        seg = slice(max(i0 - 1, 0), min(i1 + 1, len(y)))
        k = seg.start + int(np.argmax(y[seg]))
        tk, yk = _refine(t, y, k)
        ta.append(tk)
        ya.append(yk)
        tl.append(t[i0])
        if com is not None:
            kc = seg.start + int(np.argmax(com[seg]))
            ca.append(_refine(t, com, kc)[1])
    return {'t_apex': np.array(ta), 'y_apex': np.array(ya),
            'com_apex': np.array(ca) if com is not None else np.array([]),
            't_liftoff': np.array(tl)}


def limit_cycle(values: Sequence[float], times: Optional[Sequence[float]] = None,
                rel_tol: float = 0.01, abs_tol: float = 1e-4, k_max: int = 8,
                min_repeats: int = 3) -> Dict[str, float]:
    """Smallest period ``k`` (in jumps) with which the tail of ``values`` repeats: every
    ``|v[j + k] - v[j]| <= max(rel_tol |v[j]|, abs_tol)`` over the last ``min_repeats k``
    (and at least 4) jumps.  ``settle_index``/``settle_time``: first jump from which that holds to
    the end.  ``k = 0``: no periodic tail found."""
    v = np.asarray(values, dtype=float)
    n = len(v)
    res = {'k': 0, 'settle_index': math.nan, 'settle_time': math.nan, 'n_jumps': n,
           'spread': math.nan}
    for k in range(1, k_max + 1):
        need = max(min_repeats * k, 4)
        if n < need + k:
            break
        ok = np.abs(v[k:] - v[:-k]) <= np.maximum(rel_tol * np.abs(v[:-k]), abs_tol)
        if not ok[-need:].all():
            continue
        bad = np.nonzero(~ok)[0]
        j0 = 0 if bad.size == 0 else int(bad[-1] + 1)
        res.update(k=k, settle_index=j0,
                   settle_time=float(times[j0]) if times is not None else math.nan,
                   spread=float(np.max(v[-need:]) - np.min(v[-need:])))
        return res
    return res


def speed_error(t, omega, omega_d, window: float) -> Dict[str, float]:
    """Speed error over the last ``window`` seconds: max |e|, mean e, rms e (and relative)."""
    t = np.asarray(t)
    m = t >= t[-1] - window
    e = np.asarray(omega)[m] - omega_d
    return {'max_abs': float(np.max(np.abs(e))), 'mean': float(np.mean(e)),
            'rms': float(np.sqrt(np.mean(e * e))),
            'max_abs_rel': float(np.max(np.abs(e)) / abs(omega_d)),
            'mean_speed': float(np.mean(np.asarray(omega)[m]))}


def summarize_basketball(run, cfg, window: float = 2.0) -> Dict[str, float]:
    """Measures over the last ``window`` seconds of a basketball run (issue 4 conventions)."""
    b, s = cfg.body, cfg.spinner
    M = b.m_m + s.m_p
    t, X = run.t, run.x
    y = X[:, 0]
    com = y - s.m_p * s.l_p * np.cos(X[:, 1]) / M
    y_eq = b.S_f - cfg.g * M / b.k
    com_eq = y_eq - s.m_p * s.l_p / M
    ap = apex_sequence(t, y, run.contact, com)
    m = t >= t[-1] - window
    last = ap['t_apex'] >= t[-1] - window
    out = {
        'n_jumps_total': int(len(ap['y_apex'])),
        'n_jumps_window': int(last.sum()),
        'clearance_max': float(np.max(ap['y_apex'][last]) - b.S_f) if last.any() else 0.0,
        'clearance_last': [float(v - b.S_f) for v in ap['y_apex'][last]],
        'body_apex_max': float(np.max(y[m])),
        'com_rise_max': float(np.max(com[m]) - com_eq),
        'max_compression': float(b.S_f - np.min(y[m])),
        'max_displacement': float(np.max(np.abs(y[m] - y_eq))),
        'mean_spinner_speed': float(np.mean(X[m, 3])),
        'min_spinner_speed': float(np.min(X[m, 3])),
        'max_spinner_speed': float(np.max(X[m, 3])),
        'max_abs_duty': float(np.max(np.abs(run.duty[m]))),
    }
    tl = ap['t_liftoff'][ap['t_liftoff'] >= t[-1] - window]
    out['jump_period'] = float(np.mean(np.diff(tl))) if len(tl) > 1 else math.nan
    out['flying'] = bool(last.any())
    return out


def summarize_tapping(run, cfg, window: float = 2.0) -> Dict[str, float]:
    t, X = run.t, run.x
    m = t >= t[-1] - window
    b = cfg.body
    L = (b.l_m + b.l_s) * np.tan(X[:, 1]) + b.h_m
    ap = apex_sequence(t, L, run.contact)
    i0 = int(np.argmax(m))
    dur = t[-1] - t[i0]
    return {
        'avg_forward_velocity': float((X[-1, 0] - X[i0, 0]) / dur) if dur > 0 else math.nan,
        'avg_forward_velocity_total': float((X[-1, 0] - X[0, 0]) / (t[-1] - t[0])),
        'distance': float(X[-1, 0] - X[0, 0]),
        'mean_spinner_speed': float(np.mean(X[m, 5])),
        'max_tilt': float(np.max(X[m, 1])), 'min_tilt': float(np.min(X[m, 1])),
        'spring_length_max': float(np.max(L[m])),
        'clearance_max': float(np.max(L[m]) - b.S_f),
        'max_compression': float(b.S_f - np.min(L[m])),
        'n_lift_offs_window': int(np.sum(ap['t_liftoff'] >= t[-1] - window)),
        'max_abs_duty': float(np.max(np.abs(run.duty[m]))),
    }
