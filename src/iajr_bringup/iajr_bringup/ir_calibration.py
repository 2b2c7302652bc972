"""Two-point calibration of the Sharp IR range finder (thesis section 5.2, eqs 5.1-5.2).

The sensor model is eq 5.1, ``distance = b + m / signal`` (``signal`` in ADC counts, distance in
m; ``iajr_sim.sensor_frame.ir_distance``). The thesis's procedure: average the raw signal over a
set time with the robot on a flat surface (``s1``) and measure its height with a caliper
(``x1``); raise it by about 10 cm, average again (``s2``), measure (``x2``); then eq 5.2::

    b = (s1 x1 - s2 x2) / (s1 - s2)          m = s1 s2 (x2 - x1) / (s1 - s2)

(verified: substituting ``x_i = b + m / s_i`` gives back both). This module is the ROS-free core:

* ``average_signal(samples)`` -> ``SignalAverage``; refuses too few samples, no signal (0 counts:
  nothing in view or a loose wire), a saturated ADC and a noisy average (the robot moved, or
  the surface is bad) -- each with its reason (``CalibrationError.reason``);
* ``two_point(p1, p2)`` -> ``IrCalibration(b, m)`` by eq 5.2; refuses caliper heights outside the
  sensor's specified range (4-30 cm), heights too close together, equal signals (the robot was
  not raised, or the sensor does not see the surface), a signal that rises with the height, and
  a result the robot's parameter loader would refuse (``iajr_sim.params.IrParams``);
* ``signal_from_range(range, b, m)``: the raw signal back from a published ``sensor_msgs/Range``
  under the calibration it was computed with (inverse of eq 5.1) -- the fallback when the raw
  sensor topic is not published;
* ``parse_length("11.2 cm")``: caliper readings with a unit (bare numbers are centimetres);
* ``plot_calibration(...)``: the fitted curve against the samples (PNG).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

__all__ = ['CalibrationError', 'SignalAverage', 'CalibrationPoint', 'IrCalibration',
           'DEFAULT_MIN_SAMPLES', 'DEFAULT_MAX_NOISE', 'DEFAULT_MIN_SIGNAL_CHANGE',
           'DEFAULT_MIN_HEIGHT_CHANGE', 'SENSOR_MIN_RANGE', 'SENSOR_MAX_RANGE',
           'average_signal', 'two_point', 'signal_from_range', 'parse_length',
           'plot_calibration']

#: The Sharp GP2Y0A41SK0F's specified range (thesis 5.2: 4-30 cm) [m].
SENSOR_MIN_RANGE = 0.04
SENSOR_MAX_RANGE = 0.30
#: At least this many samples per average (1 s of frames at 100 Hz; the sensor itself refreshes
#: at 60 Hz, so that is ~60 independent readings).
DEFAULT_MIN_SAMPLES = 100
#: Largest accepted sample standard deviation relative to the mean. The sensor's own noise is a
#: few counts on ~700-1300 counts (< 0.5 %); a robot that moves or a bad surface reads more.
DEFAULT_MAX_NOISE = 0.02
#: The two averages must differ by at least this fraction of the larger one (about 10 cm apart
#: they differ by a factor of ~2).
DEFAULT_MIN_SIGNAL_CHANGE = 0.05
#: The two caliper heights must be at least this far apart [m] (the thesis raises by ~10 cm).
DEFAULT_MIN_HEIGHT_CHANGE = 0.02


class CalibrationError(ValueError):
    """Refused calibration input. ``reason`` is a short code (``too_few_samples``, ``no_signal``,
    ``saturated``, ``noisy``, ``height_out_of_range``, ``heights_too_close``,
    ``equal_signals``, ``inconsistent``, ``invalid_result``, ``out_of_range``, ``bad_length``);
    the message says what to do."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class SignalAverage:
    """The mean of a set of raw IR samples [ADC counts] and its spread."""

    mean: float
    std: float                       # sample standard deviation (ddof=1)
    n: int
    minimum: float
    maximum: float
    duration: float = math.nan       # [s] time span of the samples, if known

    @property
    def sem(self) -> float:
        """Standard error of the mean (for independent samples)."""
        return self.std / math.sqrt(self.n) if self.n > 0 else math.inf

    @property
    def relative_noise(self) -> float:
        return self.std / self.mean if self.mean > 0 else math.inf

    def as_dict(self) -> dict:
        return {'mean': float(self.mean), 'std': float(self.std), 'n': int(self.n),
                'min': float(self.minimum), 'max': float(self.maximum),
                'duration': float(self.duration)}


@dataclass(frozen=True)
class CalibrationPoint:
    """One step of the procedure: the averaged signal and the caliper height [m]."""

    signal: SignalAverage
    height: float
    samples: Optional[np.ndarray] = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class IrCalibration:
    """``distance = b + m / signal`` (eq 5.1): ``b`` [m], ``m`` [m count]."""

    b: float
    m: float

    def distance(self, signal):
        """[m] eq 5.1 (arrays welcome)."""
        return self.b + self.m / np.asarray(signal, dtype=float)

    def signal(self, distance):
        """[counts] inverse of eq 5.1."""
        return self.m / (np.asarray(distance, dtype=float) - self.b)


def average_signal(samples: Sequence[float], *, duration: float = math.nan,
                   min_samples: int = DEFAULT_MIN_SAMPLES, max_noise: float = DEFAULT_MAX_NOISE,
                   adc_full_scale: Optional[int] = 4095) -> SignalAverage:
    """Average raw IR samples [ADC counts], refusing input that cannot calibrate.

    Raises ``CalibrationError`` with reason ``too_few_samples`` (fewer than ``min_samples``),
    ``no_signal`` (a sample <= 0: nothing in view, a loose wire, or the sensor not powered),
    ``saturated`` (a sample at ``adc_full_scale``: the sensor is closer than its range or the
    input floats), ``noisy`` (std / mean above ``max_noise``).
    """
    x = np.asarray(samples, dtype=float).ravel()
    if not np.all(np.isfinite(x)):
        bad = int(np.count_nonzero(~np.isfinite(x)))
        raise CalibrationError('out_of_range',
                               f'{bad} of {x.size} samples are not finite (the range reading '
                               'is outside 4-30 cm under the current calibration); use the raw '
                               'sensor topic, or bring the robot into range')
    if x.size < min_samples:
        raise CalibrationError('too_few_samples',
                               f'only {x.size} samples (need at least {min_samples}): measure '
                               'longer, or check that the sensor topic is published at its rate')
    if np.any(x <= 0):
        raise CalibrationError('no_signal',
                               f'{int(np.count_nonzero(x <= 0))} of {x.size} samples read 0 '
                               'counts: the sensor sees nothing or is not connected (pin A0, '
                               'see docs/bringup.md)')
    if adc_full_scale is not None and np.any(x >= adc_full_scale):
        raise CalibrationError('saturated',
                               f'{int(np.count_nonzero(x >= adc_full_scale))} of {x.size} '
                               f'samples are at the ADC full scale {adc_full_scale}: the '
                               'surface is closer than the sensor\'s range or the input floats')
    mean = float(np.mean(x))
    std = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
    avg = SignalAverage(mean=mean, std=std, n=int(x.size), minimum=float(x.min()),
                        maximum=float(x.max()), duration=float(duration))
    if avg.relative_noise > max_noise:
        raise CalibrationError('noisy',
                               f'the signal is noisy: std {std:.1f} counts = '
                               f'{100 * avg.relative_noise:.1f} % of the mean {mean:.1f} '
                               f'(limit {100 * max_noise:.1f} %; range {avg.minimum:.0f}-'
                               f'{avg.maximum:.0f}): keep the robot still on a flat, matt '
                               'surface and measure again')
    return avg


def two_point(p1: CalibrationPoint, p2: CalibrationPoint, *,
              min_range: float = SENSOR_MIN_RANGE, max_range: float = SENSOR_MAX_RANGE,
              min_signal_change: float = DEFAULT_MIN_SIGNAL_CHANGE,
              min_height_change: float = DEFAULT_MIN_HEIGHT_CHANGE,
              adc_bits: int = 12) -> IrCalibration:
    """``b``, ``m`` from two calibration points by thesis eq 5.2.

    Raises ``CalibrationError`` (reasons ``height_out_of_range``, ``heights_too_close``,
    ``equal_signals``, ``inconsistent``, ``invalid_result``)."""
    for i, p in ((1, p1), (2, p2)):
        x = float(p.height)
        if not math.isfinite(x) or not (min_range <= x <= max_range):
            raise CalibrationError('height_out_of_range',
                                   f'height {i} = {100 * x:.2f} cm is outside the sensor\'s '
                                   f'range {100 * min_range:.0f}-{100 * max_range:.0f} cm '
                                   '(thesis 5.2): the readings there are not on the curve')
    s1, x1 = float(p1.signal.mean), float(p1.height)
    s2, x2 = float(p2.signal.mean), float(p2.height)
    if abs(x1 - x2) < min_height_change:
        raise CalibrationError('heights_too_close',
                               f'the heights {100 * x1:.2f} cm and {100 * x2:.2f} cm are less '
                               f'than {100 * min_height_change:.0f} cm apart: raise the robot '
                               'by about 10 cm between the measurements')
    if abs(s1 - s2) < min_signal_change * max(s1, s2):
        raise CalibrationError('equal_signals',
                               f'the two averages are (nearly) equal ({s1:.1f} and {s2:.1f} '
                               f'counts, less than {100 * min_signal_change:.0f} % apart): the '
                               'robot was not raised between the measurements, or the sensor '
                               'does not see the surface')
    if (s1 - s2) * (x1 - x2) >= 0:
        raise CalibrationError('inconsistent',
                               f'the signal rose with the height ({s1:.1f} counts at '
                               f'{100 * x1:.2f} cm, {s2:.1f} counts at {100 * x2:.2f} cm); the '
                               'Sharp sensor\'s output falls with distance: heights swapped?')
    # thesis eq 5.2
    b = (s1 * x1 - s2 * x2) / (s1 - s2)
    m = s1 * s2 * (x2 - x1) / (s1 - s2)
    try:
        from iajr_sim.params import IrParams, ParameterError
    except ImportError:              # pragma: no cover - iajr_sim is a dependency
        return IrCalibration(b=b, m=m)
    try:
        IrParams(b=b, m=m, min_range=min_range, max_range=max_range, adc_bits=adc_bits)
    except ParameterError as exc:
        raise CalibrationError('invalid_result',
                               f'the fit b = {b:.5f} m, m = {m:.3f} m count is not a usable '
                               f'calibration ({exc}); repeat the measurements') from None
    return IrCalibration(b=b, m=m)


def signal_from_range(range_m: Sequence[float], b: float, m: float) -> np.ndarray:
    """Raw signal [counts] that gave the published ranges under calibration ``(b, m)`` (inverse
    of eq 5.1: ``signal = m / (range - b)``). Ranges of +/-inf (outside the sensor's range under
    that calibration, REP 117) come back as NaN: their signal is lost."""
    r = np.asarray(range_m, dtype=float)
    out = np.full(r.shape, np.nan)
    ok = np.isfinite(r) & (r > b)
    out[ok] = m / (r[ok] - b)
    return out


_LENGTH = re.compile(r'^\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(mm|cm|m)?\s*$')


def parse_length(text: str, default_unit: str = 'cm') -> float:
    """A caliper reading with an optional unit (``mm``, ``cm``, ``m``; bare numbers are
    ``default_unit``) -> metres. ``CalibrationError('bad_length')`` otherwise."""
    mt = _LENGTH.match(str(text))
    if not mt:
        raise CalibrationError('bad_length', f'{text!r} is not a length (e.g. 11.2, 11.2 cm, '
                                             '112 mm, 0.112 m)')
    value = float(mt.group(1))
    unit = mt.group(2) or default_unit
    return value * {'mm': 1e-3, 'cm': 1e-2, 'm': 1.0}[unit]


def plot_calibration(points: Sequence[CalibrationPoint], cal: IrCalibration, path,
                     previous: Optional[IrCalibration] = None, title: str = '') -> str:
    """PNG of eq 5.1 with the fitted ``b, m`` against the samples (and the previous calibration
    dashed, if given). Returns the path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7.0, 6.5),
                                  gridspec_kw={'height_ratios': [3, 1.4]})
    lo = min(p.signal.minimum for p in points)
    hi = max(p.signal.maximum for p in points)
    s_lo = max(1.0, min(lo * 0.8, float(cal.signal(SENSOR_MAX_RANGE))))
    s_hi = max(hi * 1.2, float(cal.signal(SENSOR_MIN_RANGE)))
    s = np.linspace(s_lo, s_hi, 400)
    ax.plot(s, 100 * cal.distance(s), 'C0-',
            label=f'fit (eq 5.1): b = {100 * cal.b:.3f} cm, m = {cal.m:.2f} m count')
    if previous is not None:
        ax.plot(s, 100 * previous.distance(s), 'C7--',
                label=f'previous: b = {100 * previous.b:.3f} cm, m = {previous.m:.2f}')
    for i, p in enumerate(points, 1):
        if p.samples is not None and len(p.samples):
            ax.plot(p.samples, np.full(len(p.samples), 100 * p.height), '.', color='C1',
                    alpha=0.25, ms=3, label='samples' if i == 1 else None)
            # each sample's distance under the fit, against the caliper height
            err = 1000 * (cal.distance(p.samples) - p.height)
            jitter = np.random.default_rng(i).uniform(-0.3, 0.3, len(err))
            ax2.plot(np.full(len(err), i) + jitter, err, '.', color='C1', alpha=0.3, ms=3)
            ax2.errorbar([i], [1000 * (float(cal.distance(p.signal.mean)) - p.height)],
                         yerr=[1000 * abs(float(cal.distance(p.signal.mean + p.signal.std))
                                          - float(cal.distance(p.signal.mean)))],
                         fmt='o', color='C3', capsize=4)
        ax.errorbar([p.signal.mean], [100 * p.height], xerr=[p.signal.std], fmt='o',
                    color='C3', capsize=4,
                    label=(f'point {i}: {p.signal.mean:.1f} counts (n={p.signal.n}) at '
                           f'{100 * p.height:.2f} cm'))
    ax2.axhline(0.0, color='C0', lw=1)
    ax2.set_xticks(range(1, len(points) + 1))
    ax2.set_xticklabels([f'point {i}\n{100 * p.height:.2f} cm'
                         for i, p in enumerate(points, 1)])
    ax2.set_xlim(0.4, len(points) + 0.6)
    ax2.set_ylabel('sample - caliper [mm]')
    ax2.grid(True, alpha=0.3)
    ax.axhspan(100 * SENSOR_MIN_RANGE, 100 * SENSOR_MAX_RANGE, color='0.93', zorder=0)
    ax.set_xlabel('raw signal [ADC counts]')
    ax.set_ylabel('distance [cm]')
    ax.set_title(title or 'IR range finder calibration (thesis 5.2)')
    ax.set_ylim(0, 100 * SENSOR_MAX_RANGE * 1.15)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
