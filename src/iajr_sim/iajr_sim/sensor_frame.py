"""Raw sensor frames and their conversion to physical units -- in ONE place.

The sim node, the hardware bridge (which decodes the same raw fields off the serial line, see
``iajr_hw_bridge.protocol.SensorFrame``) and the control core's sampled loop all read the robot
through ``RawSensorFrame`` and convert it with the functions here, so the simulated and the real
robot are seen through the same arithmetic.

Mapping from the serial protocol's ``SensorFrame``: ``t_us`` (after unwrapping) ->
``timestamp_us``; ``count`` -> ``encoder_count``; ``revolutions``; ``ir_adc``; ``battery_mv``;
``rc_us``; ``duty_cp / 100`` -> ``duty_applied``; flags ``INDEX_SEEN`` -> ``index_seen``,
``CONTACT`` -> ``contact``, ``WATCHDOG_TRIPPED`` -> ``watchdog_tripped``.

Conversions:

* encoder: ``theta_hat = 2 pi (revolutions + count / counts_per_rev)`` [rad]
  (``iajr_msgs/EncoderReading.angle``); the spinner angle of the thesis is
  ``theta = theta_hat + delta_theta`` (eq 3.2);
* IR: ``distance = b + m / signal`` [m] (thesis eq 5.1; ``signal`` in ADC counts), valid inside
  ``[min_range, max_range]``;
* velocity: backward difference of the unwrapped angle over the frame interval
  (``VelocityEstimator``), restarted when the encoder's reference changes (first index pulse).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple

__all__ = ['RC_CHANNELS', 'RawSensorFrame', 'SensorReading', 'encoder_angle', 'spinner_angle',
           'ir_distance', 'ir_signal', 'adc_to_volts', 'VelocityEstimator', 'SensorDecoder']

RC_CHANNELS = 6                  # FlySky FS-R6B
ADC_VREF = 3.3                   # [V] Arduino Due analog reference


@dataclass(frozen=True)
class RawSensorFrame:
    """What the robot's microcontroller reports every sensor period (raw units)."""

    timestamp_us: int            # [us] device time of the sample (monotonic, unwrapped)
    encoder_count: int           # quadrature count within the revolution, 0 .. cpr-1
    revolutions: int             # signed revolution counter
    index_seen: bool             # index pulse seen since power-up (count absolute)
    ir_adc: int                  # Sharp IR output, raw ADC counts (12 bit on the Due)
    contact: bool                # spring contact switch S_c closed
    battery_mv: int              # [mV] battery voltage
    rc_us: Tuple[int, ...] = (0,) * RC_CHANNELS   # [us] RC pulse widths, 0 = no valid pulse
    duty_applied: float = 0.0    # [%] duty at the motor driver (after watchdog and clamping)
    watchdog_tripped: bool = False   # the last command lapsed: output forced to 0
    command_fault: bool = False      # a non-finite command was refused (output forced to 0)
    seq: int = 0                 # frame counter

    @property
    def t(self) -> float:
        """[s] timestamp."""
        return self.timestamp_us * 1e-6


def encoder_angle(count: int, revolutions: int, counts_per_rev: int) -> float:
    """[rad] unwrapped encoder angle ``theta_hat = 2 pi (revolutions + count / cpr)``."""
    return 2.0 * math.pi * (revolutions + count / counts_per_rev)


def spinner_angle(theta_hat: float, delta_theta: float) -> float:
    """[rad] thesis spinner angle ``theta = theta_hat + delta_theta`` (eq 3.2)."""
    return theta_hat + delta_theta


def ir_distance(adc: float, b: float, m: float) -> float:
    """[m] thesis eq 5.1, ``distance = b + m / signal``; ``inf`` for a non-positive signal
    (nothing in view)."""
    if not adc > 0:
        return math.inf
    return b + m / adc


def ir_signal(distance: float, b: float, m: float) -> float:
    """Inverse of eq 5.1: ADC counts at ``distance`` (no saturation, no rounding)."""
    return m / (distance - b)


def adc_to_volts(adc: float, bits: int = 12, vref: float = ADC_VREF) -> float:
    return adc * vref / ((1 << bits) - 1)


class VelocityEstimator:
    """Backward difference ``(theta_k - theta_{k-1}) / (t_k - t_{k-1})`` of an unwrapped angle.

    ``update(t, angle, reference=...)`` returns the estimate (0 before two samples).  A change
    of ``reference`` (e.g. ``index_seen`` turning true, which re-references the counter) or a
    non-increasing timestamp restarts the difference instead of producing a spike.
    """

    def __init__(self):
        self._t: Optional[float] = None
        self._a = 0.0
        self._ref = None
        self.value = 0.0

    def reset(self):
        self._t = None
        self.value = 0.0

    def update(self, t: float, angle: float, reference=None) -> float:
        if self._t is not None and reference == self._ref and t > self._t:
            self.value = (angle - self._a) / (t - self._t)
        elif self._t is not None and reference == self._ref:
            pass                 # repeated/out-of-order timestamp: keep the last estimate
        self._t, self._a, self._ref = t, angle, reference
        return self.value


@dataclass(frozen=True)
class SensorReading:
    """A decoded frame in SI units."""

    t: float                     # [s]
    theta_hat: float             # [rad] encoder angle (unwrapped)
    theta: float                 # [rad] theta_hat + delta_theta (thesis eq 3.2)
    omega: float                 # [rad/s] backward-difference speed
    index_seen: bool
    ir_distance: float           # [m] eq 5.1 (inf without signal)
    ir_valid: bool               # inside [min_range, max_range]
    contact: bool
    battery_v: float             # [V]
    rc_us: Tuple[int, ...]
    duty_applied: float          # [%]
    watchdog_tripped: bool


@dataclass
class SensorDecoder:
    """Stateful decoder ``RawSensorFrame -> SensorReading`` with the calibration constants.

    ``SensorDecoder.from_config(cfg)`` takes them from a ``RobotConfig`` (for the real robot
    use the calibrated ``b``, ``m`` of thesis 5.2 and the identified ``delta_theta``)."""

    counts_per_rev: int = 4096
    ir_b: float = -0.0073
    ir_m: float = 152.5
    ir_min_range: float = 0.04
    ir_max_range: float = 0.30
    delta_theta: float = 0.0
    velocity: VelocityEstimator = field(default_factory=VelocityEstimator)

    @classmethod
    def from_config(cls, cfg) -> 'SensorDecoder':
        s = cfg.sensors
        return cls(counts_per_rev=s.encoder.counts_per_rev, ir_b=s.ir.b, ir_m=s.ir.m,
                   ir_min_range=s.ir.min_range, ir_max_range=s.ir.max_range,
                   delta_theta=cfg.spinner.delta_theta)

    def decode(self, f: RawSensorFrame) -> SensorReading:
        th = encoder_angle(f.encoder_count, f.revolutions, self.counts_per_rev)
        t = f.timestamp_us * 1e-6
        w = self.velocity.update(t, th, reference=bool(f.index_seen))
        d = ir_distance(f.ir_adc, self.ir_b, self.ir_m)
        return SensorReading(
            t=t, theta_hat=th, theta=spinner_angle(th, self.delta_theta), omega=w,
            index_seen=bool(f.index_seen), ir_distance=d,
            ir_valid=self.ir_min_range <= d <= self.ir_max_range, contact=bool(f.contact),
            battery_v=f.battery_mv * 1e-3, rc_us=tuple(f.rc_us), duty_applied=f.duty_applied,
            watchdog_tripped=bool(f.watchdog_tripped))
