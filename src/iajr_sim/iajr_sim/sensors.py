"""Sensor models, as the real hardware sees the robot (thesis chapter 5).

* ``Encoder`` -- 1024-line quadrature encoder on the spinner shaft, 4096 counts per revolution,
  index pulse at ``theta_hat = 0`` where ``theta_hat = theta - delta_theta`` (thesis 5.1, eq 3.2).
  Until the first index pulse the counter is relative to the power-up angle; at the first index
  edge it is re-referenced (count 0 just above the index), so afterwards
  ``count = floor(theta_hat cpr / 2 pi) mod cpr`` is absolute and ``revolutions`` counts turns
  from the revolution where the index was first seen.  Quantisation is exact (floor of the true
  angle), there is no encoder noise.  ``quadrature(theta)`` gives what the Due's quadrature
  decoder and index interrupt hold instead (signed counter since power-up, index pulses seen,
  counter latched at the last index): the firmware core turns those into the same count and
  revolutions (the emulated Due of iajr_hw_bridge feeds them to it).
* ``IrSensor`` -- Sharp GP2Y0A41SK0F-class range finder read by the Due's 12-bit ADC: output
  ``signal = m / (distance - b)`` counts (inverse of the thesis calibration eq 5.1), distance
  saturated to ``[min_range, max_range]`` (4-30 cm), refreshed internally at 60 Hz and held in
  between (``refresh(t, distance)`` at the refresh instants, ``read()`` at any time), Gaussian noise
  per refresh (``noise_std``) and per ADC read (``adc_noise_std``), rounded and clipped to the ADC
  range.
* ``ContactSwitch`` -- the spring contact switch ``S_c``: closes when the spring compression
  exceeds ``threshold`` and opens below ``threshold - hysteresis``.

Noise is drawn from a ``numpy.random.Generator`` seeded from the config (``seed``), so runs
repeat exactly.  ``SimulatedHardware`` (``hardware.py``, re-exported here) ties a simulator,
these sensors and the firmware's safety behaviour together and produces ``RawSensorFrame``s.
"""

from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np

from .params import ContactParams, EncoderParams, IrParams

__all__ = ['Encoder', 'IrSensor', 'ContactSwitch', 'SimulatedHardware']

TWO_PI = 2.0 * math.pi


class Encoder:
    """Quadrature encoder with index.  ``sample(theta)`` takes the true spinner angle (rad,
    unwrapped, relative to the body) and returns ``(count, revolutions, index_seen)``."""

    def __init__(self, params: EncoderParams, delta_theta: float, theta0: float):
        self.cpr = int(params.counts_per_rev)
        self.delta_theta = float(delta_theta)
        th = float(theta0) - self.delta_theta
        self._n0 = self._counts(th)          # counter zero at power-up
        self._lo = self._hi = self._start = th
        self._index_rev: Optional[int] = None
        # quadrature-decoder view (quadrature()): index pulses crossed, counter at the last one
        self._n_last = self._n0
        self.index_count = 0
        self.index_position = 0
        self._index_latched = False
        self._check_index()
        self._first_index()

    def _counts(self, theta_hat: float) -> int:
        return math.floor(theta_hat * self.cpr / TWO_PI)

    def _check_index(self):
        if self._index_rev is not None:
            return
        # the index edge sits at theta_hat = 2 pi k; seen once the visited range contains one
        k_lo = math.ceil(self._lo / TWO_PI)
        k_hi = math.floor(self._hi / TWO_PI)
        if k_lo <= k_hi:
            # the first edge passed is the one next to the power-up angle
            self._index_rev = min(max(round(self._start / TWO_PI), k_lo), k_hi)

    @property
    def index_seen(self) -> bool:
        return self._index_rev is not None

    def _track_index_pulses(self, n: int) -> None:
        """Count the index edges (at every ``n = k cpr``) crossed since the previous counter
        value, either way, and latch the counter at the last one, as the Due's index interrupt
        does."""
        n_prev = self._n_last
        k0, k1 = n_prev // self.cpr, n // self.cpr
        if k1 != k0:
            self.index_count = (self.index_count + abs(k1 - k0)) & 0xFFFFFFFF
            k_last = k1 if n > n_prev else k1 + 1
            self.index_position = self.cpr * k_last - self._n0
        self._n_last = n

    def _first_index(self) -> None:
        # The firmware takes the first index pulse it sees as the reference: make the latched
        # position that of the index this model references (also when powered up on it).
        if self._index_rev is not None and not self._index_latched:
            self._index_latched = True
            if self.index_count == 0:
                self.index_count = 1
            self.index_position = self.cpr * self._index_rev - self._n0

    def position(self, theta: float) -> int:
        """Signed counter value at true angle ``theta`` (updates the index state)."""
        th = float(theta) - self.delta_theta
        if th < self._lo:
            self._lo = th
        if th > self._hi:
            self._hi = th
        n = self._counts(th)
        self._track_index_pulses(n)
        self._check_index()
        self._first_index()
        if self._index_rev is None:
            return n - self._n0
        return n - self.cpr * self._index_rev

    def quadrature(self, theta: float) -> Tuple[int, int, int]:
        """``(position, index_count, index_position)`` at true angle ``theta``: the signed 4x
        counter since power-up, the number of index pulses seen and the counter value latched at
        the last one -- the inputs of the firmware core's encoder handling (HAL ``EncoderRaw``,
        docs/protocol.md s. 8), which turns them into the same ``(count, revolutions,
        index_seen)`` as ``sample()``."""
        self.position(theta)
        return self._n_last - self._n0, self.index_count, self.index_position

    def sample(self, theta: float) -> Tuple[int, int, bool]:
        pos = self.position(theta)
        return pos % self.cpr, pos // self.cpr, self.index_seen


class IrSensor:
    """Sharp IR range finder with internal refresh and hold, read through an ADC."""

    def __init__(self, params: IrParams, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        self.full_scale = (1 << params.adc_bits) - 1
        self.period = 1.0 / params.refresh_hz
        self._next = params.refresh_phase
        self._signal: Optional[float] = None     # held output [counts] (None before 1st refresh)
        self.n_refresh = 0

    def signal_of(self, distance: float) -> float:
        """Noise-free output [counts] at ``distance``, saturated outside the range."""
        p = self.p
        d = min(max(float(distance), p.min_range), p.max_range)
        return p.m / (d - p.b)

    @property
    def next_refresh(self) -> float:
        """[s] time of the next internal refresh."""
        return self._next

    def refresh(self, t: float, distance: float) -> None:
        """Internal measurement at time ``t`` (the caller calls it at ``next_refresh``)."""
        s = self.signal_of(distance)
        if self.p.noise_std > 0.0:
            s += self.rng.normal(0.0, self.p.noise_std)
        self._signal = s
        self.n_refresh += 1
        while self._next <= t + 1e-12:
            self._next += self.period

    def read(self) -> int:
        """ADC counts of the held output (0 before the first refresh, as at power-up)."""
        if self._signal is None:
            return 0
        s = self._signal
        if self.p.adc_noise_std > 0.0:
            s += self.rng.normal(0.0, self.p.adc_noise_std)
        return int(min(max(round(s), 0), self.full_scale))


class ContactSwitch:
    """Spring contact switch with threshold and hysteresis on the spring compression [m]."""

    def __init__(self, params: ContactParams, compression0: float = -math.inf):
        self.p = params
        self.closed = compression0 > params.threshold

    def sample(self, compression: float) -> bool:
        p = self.p
        if self.closed:
            if compression < p.threshold - p.hysteresis or (p.hysteresis == 0.0
                                                             and compression <= p.threshold):
                self.closed = False
        elif compression > p.threshold:
            self.closed = True
        return self.closed


def __getattr__(name):               # lazy re-export (hardware.py imports this module)
    if name == 'SimulatedHardware':
        from .hardware import SimulatedHardware
        return SimulatedHardware
    raise AttributeError(name)
