"""Stability of the sampled spinner-speed loop (beyond the thesis, whose analysis is continuous).

The loop the control node and the firmware close (``controller.Controller``):

* every ``h`` seconds the encoder angle ``theta_hat_k`` is sampled and the controller estimates
  the speed by a backward difference ``w^_k = (theta_hat_k - theta_hat_{k-1}) / h``;
* it commands ``u_k = a2^ w^_k + (gravity feed-forward) - lambda (w^_k - w_d)`` (eqs 3.9/3.16 with
  the corrected sign), held by the PWM (zero-order hold) and taking effect ``latency`` seconds
  after the sample (0 <= latency <= h: the sensor-to-command round trip).

With the feed-forward cancelling gravity and ``a2^ = a2`` the speed obeys
``a1 w' + a2 w = u`` between samples.  Let ``p = exp(-a2 h / a1)``.

Zero latency, closed form.  Integrating over one period,
``w_{k+1} = p w_k + (1 - p) u_k / a2`` and the backward difference of the angle is
``w^_{k+1} = q w_k + (1 - q) u_k / a2`` with ``q = (1 - p) a1 / (a2 h)``.  With
``beta = 1 - lambda / a2`` the state ``[w_k, w^_k]`` evolves by::

    A = [[p, (1 - p) beta],
         [q, (1 - q) beta]]       z^2 - (p + (1 - q) beta) z + beta (p - q) = 0

Jury: ``1 + a + b = (1 - p) lambda / a2 > 0`` always; ``1 - a + b = 1 + p + beta (1 + p - 2q)
> 0`` and ``|beta (p - q)| < 1``, i.e.::

    lambda < a2 min( 1 + 1/|p - q|,  2 (1 + p - q) / (1 + p - 2q)  [if 1 + p - 2q > 0] )

(with an exact speed measurement instead of the backward difference the loop is first order,
``e_{k+1} = (p + (1 - p) beta) e_k``, and ``lambda < 2 a2 / (1 - p)``).

Non-zero latency: the state gains the previous command; ``closed_loop_matrix`` builds the exact
discretisation (matrix exponential over the two sub-intervals) and ``stability_bound``
bisects the spectral radius.  On a moving body the effective ``a1`` varies with the spinner
angle (``plant.effective_a1_range``); the bound is taken over that range (the smallest).

Numbers (h = 10 ms, docs/control.md): basketball robot (a1 = 0.0210, a2 = 2.98) 13.2 with zero
latency and 7.46 with one period (7.16 with the body's effective inertia); tapping robot's
spinner (a1 = 0.166, a2 = 1.206) 36.1 and 15.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from iajr_sim.params import RobotConfig

from .plant import effective_a1_range, spinner_plant

__all__ = ['GainError', 'closed_loop_matrix', 'spectral_radius', 'stability_bound',
           'stability_bound_closed_form', 'exact_velocity_bound', 'SampledBound',
           'sampled_bound', 'check_gain']


class GainError(ValueError):
    """A gain lies outside the sampled loop's stability bound (the message gives the bound)."""

    def __init__(self, message: str, bound: float):
        super().__init__(message)
        self.bound = bound


def _segment(a1: float, a2: float, T: float):
    """Exact discretisation over ``T`` of ``w' = (-a2 w + u)/a1``, ``Theta' = w`` (input held):
    returns ``(Ad, Bd)`` for the state ``[w, Theta]``."""
    M = np.zeros((3, 3))
    M[0, 0] = -a2 / a1
    M[1, 0] = 1.0
    M[0, 2] = 1.0 / a1
    E = expm(M * T)
    return E[:2, :2], E[:2, 2:]


def closed_loop_matrix(a1: float, a2: float, lam: float, h: float, latency: float = 0.0,
                       a2_hat: float = None) -> np.ndarray:
    """Linear closed-loop map of the state ``[w_k, w^_k, u_{k-1}]`` over one period.

    ``u_k = (a2_hat - lam) w^_k`` (+ constants that do not affect stability); the command
    computed at sample ``k`` takes effect ``latency`` [s] later, until then ``u_{k-1}`` holds.
    """
    if not (0.0 <= latency <= h):
        raise ValueError(f'latency must be in [0, h={h}], got {latency}')
    a2_hat = a2 if a2_hat is None else a2_hat
    k = a2_hat - lam
    K = np.array([0.0, k, 0.0])         # u_k as a row over the state
    Up = np.array([0.0, 0.0, 1.0])      # u_{k-1}
    S0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])   # [w, Theta - Theta_k] at t_k
    Ad1, Bd1 = _segment(a1, a2, latency)
    Ad2, Bd2 = _segment(a1, a2, h - latency)
    S1 = Ad1 @ S0 + Bd1 @ Up[None, :]
    S2 = Ad2 @ S1 + Bd2 @ K[None, :]
    return np.vstack([S2[0], S2[1] / h, K])


def spectral_radius(a1, a2, lam, h, latency=0.0, a2_hat=None) -> float:
    A = closed_loop_matrix(a1, a2, lam, h, latency, a2_hat)
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def stability_bound(a1: float, a2: float, h: float, latency: float = 0.0,
                    a2_hat: float = None) -> float:
    """Largest ``lambda`` [%/(rad/s)] for which the sampled loop is stable (spectral radius < 1).

    Scans upward from 0 for the first unstable gain, then bisects to 1e-9 relative."""
    hi = None
    lo = 0.0
    lam = 1e-6 * a2
    step = 0.01 * a2
    while lam < 1e4 * a2:
        if spectral_radius(a1, a2, lam, h, latency, a2_hat) >= 1.0:
            hi = lam
            break
        lo = lam
        lam += step
        step *= 1.05
    if hi is None:
        return math.inf
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if spectral_radius(a1, a2, mid, h, latency, a2_hat) < 1.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-9 * hi:
            break
    return lo


def stability_bound_closed_form(a1: float, a2: float, h: float) -> float:
    """Zero-latency bound from the Jury conditions (module docstring)."""
    p = math.exp(-a2 * h / a1)
    q = (1.0 - p) * a1 / (a2 * h)
    c = 1.0 + 1.0 / abs(p - q) if p != q else math.inf
    den = 1.0 + p - 2.0 * q
    if den > 0.0:
        c = min(c, 2.0 * (1.0 + p - q) / den)
    return a2 * c


def exact_velocity_bound(a1: float, a2: float, h: float) -> float:
    """Bound with an exact sampled speed (no backward difference): ``2 a2 / (1 - p)``."""
    p = math.exp(-a2 * h / a1)
    return 2.0 * a2 / (1.0 - p)


@dataclass(frozen=True)
class SampledBound:
    """Stability bound of one robot's sampled loop."""

    bound: float          # [%/(rad/s)] the bound used (smallest over the a1 range)
    rate_hz: float
    latency: float        # [s]
    a1_min: float
    a1_max: float
    a2: float
    bound_a1_max: float   # bound at the largest effective inertia (fixed-pivot I*)
    exact_velocity: float  # 2 a2/(1-p) at a1_max (reference, not used)

    def as_dict(self) -> dict:
        return dict(bound=self.bound, rate_hz=self.rate_hz, latency=self.latency,
                    a1_min=self.a1_min, a1_max=self.a1_max, a2=self.a2,
                    bound_a1_max=self.bound_a1_max, exact_velocity=self.exact_velocity)


def sampled_bound(cfg: RobotConfig, rate_hz: float, latency: float = None,
                  a2_hat: float = None) -> SampledBound:
    """The bound for ``cfg``'s spinner at ``rate_hz``; ``latency`` defaults to one period."""
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
    h = 1.0 / rate_hz
    lat = h if latency is None else float(latency)
    plant = spinner_plant(cfg)
    a1_lo, a1_hi = effective_a1_range(cfg)
    b_hi = stability_bound(a1_hi, plant.a2, h, lat, a2_hat)
    b_lo = b_hi if a1_lo == a1_hi else stability_bound(a1_lo, plant.a2, h, lat, a2_hat)
    return SampledBound(bound=min(b_lo, b_hi), rate_hz=float(rate_hz), latency=lat,
                        a1_min=a1_lo, a1_max=a1_hi, a2=plant.a2, bound_a1_max=b_hi,
                        exact_velocity=exact_velocity_bound(a1_hi, plant.a2, h))


def check_gain(lam: float, bound: SampledBound, what: str = 'lambda') -> float:
    """Return ``lam`` if it is finite, >= 0 and below the bound; else raise ``GainError``."""
    try:
        v = float(lam)
    except (TypeError, ValueError):
        raise GainError(f'{what} must be a number, got {lam!r}', bound.bound) from None
    if not math.isfinite(v) or v < 0.0:
        raise GainError(f'{what} must be finite and >= 0, got {lam!r}', bound.bound)
    if v >= bound.bound:
        raise GainError(
            f'{what} = {v:g} %/(rad/s) is beyond the sampled-data stability bound '
            f'{bound.bound:.4g} %/(rad/s) at {bound.rate_hz:g} Hz (latency '
            f'{bound.latency * 1e3:.3g} ms, spinner a1 in [{bound.a1_min:.4g}, '
            f'{bound.a1_max:.4g}], a2 = {bound.a2:.4g}); use a gain below the bound, a higher '
            f'control rate, or the continuous-time form for simulation only', bound.bound)
    return v
