"""Geared DC motor driving the spinner (thesis eq 2.1, parameters eq 3.6, Appendix A).

    tau = eta R_g (u/100 V_b K_v - R_g theta') / T_s = C1 (C2 u - R_g theta')

``u`` is the PWM duty in percent, clamped to +/-100 %; ``theta'`` is the spinner speed relative to
the body carrying the motor; ``C1 = eta R_g / T_s``, ``C2 = V_b K_v / 100``.

Erratum (verified): eq 2.1 prints ``- g theta'`` where the gear ratio ``R_g`` is meant.
Dimensions: ``u V_b K_v / 100`` is a motor speed [rad/s] and so must be the subtracted term; the
motor turns ``R_g`` times faster than the spinner, and ``1/T_s`` [N m s/rad] turns the speed
deficit into motor torque, ``eta R_g`` into spinner torque.  Check: the velocity coefficient of the
identification, ``a2 = R_g / C2`` (eq 3.4 with the same fix), is 5.8 / (12 x 41.469 / 100) =
1.1655 %/(rad/s) at 12 V, the 1.165 %/(rad/s) thesis 6.1 quotes for the Maxon motor.  With
``g`` instead (9.81 1/s^2 x rad/s) the term would not even be a speed.

Non-finite duties (NaN, +/-inf) are refused: treated as 0 % and flagged, so a NaN can never reach
the state.  This mirrors what the firmware and the bridge do with a bad command.
"""

import math

from .params import MotorParams

__all__ = ['DUTY_LIMIT', 'sanitize_duty', 'motor_torque', 'Motor']

DUTY_LIMIT = 100.0   # [%]


def sanitize_duty(u):
    """Return ``(duty, fault)``: ``u`` clamped to +/-100 %, or ``(0.0, True)`` if not finite.

    Accepts anything ``float()`` accepts; a value that is not a number at all is a fault too.
    """
    try:
        v = float(u)
    except (TypeError, ValueError):
        return 0.0, True
    if not math.isfinite(v):
        return 0.0, True
    if v > DUTY_LIMIT:
        return DUTY_LIMIT, False
    if v < -DUTY_LIMIT:
        return -DUTY_LIMIT, False
    return v, False


def sanitize_duty_array(u, n):
    """Vector form of ``sanitize_duty`` for ``n`` robots: ``(duty array, fault mask)``."""
    import numpy as np
    a = np.broadcast_to(np.asarray(u, dtype=float), (n,))
    bad = ~np.isfinite(a)
    return np.where(bad, 0.0, np.clip(a, -DUTY_LIMIT, DUTY_LIMIT)), bad


def motor_torque(C1, C2, R_g, duty, omega):
    """[N m] spinner torque at ``duty`` [%] (already sanitised) and spinner speed ``omega``
    [rad/s] relative to the motor's housing: ``C1 (C2 duty - R_g omega)``.  Works on floats and
    numpy arrays alike."""
    return C1 * (C2 * duty - R_g * omega)


class Motor:
    """Convenience wrapper around one ``MotorParams``."""

    def __init__(self, params: MotorParams):
        self.params = params
        self.C1 = params.C1
        self.C2 = params.C2
        self.R_g = params.R_g

    def torque(self, u, omega):
        """``(tau, duty_applied, fault)`` for a raw command ``u`` [%] at speed ``omega``."""
        duty, fault = sanitize_duty(u)
        return motor_torque(self.C1, self.C2, self.R_g, duty, omega), duty, fault
