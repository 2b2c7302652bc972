"""The control laws as pure functions (floats or numpy arrays alike).

Every form of the controller -- the sampled ``controller.Controller`` the node wraps, the
continuous-time forms of ``continuous.py`` and the vectorised sweeps of ``batch.py`` -- computes
its command with these functions, so they cannot drift apart.

Spinner law (identification, thesis eq 3.9, and feedback linearization, eq 3.16, are the same
law with ``omega_d`` constant and ``a1^ = 0``)::

    u = u_ff + u_fb + (1 - S_c) sp
    u_ff = a2^ theta' + a3^ sin(theta_hat) + a4^ cos(theta_hat)        (phi^T f, eq 3.10)
    u_fb = lambda (omega_d - theta')  = -lambda e,   e = theta' - omega_d   (eq 3.11)

Sign: eq 3.16 prints ``u = phi^ f - u_v`` with ``u_v = lambda (omega_d - theta')``, i.e.
``+lambda e``: positive speed feedback.  Substituted into ``u = phi^T f`` it gives
``a1 theta'' = -lambda (omega_d - theta')`` -- unstable.  With ``+u_v`` (eq 3.9's ``-lambda e``):
``a1 theta'' + lambda (theta' - omega_d) = 0``, i.e. eq 3.17 with ``lambda* = lambda / a1 =
C1 C2 lambda / I*`` (eq 3.18).

Saturation: ``saturate`` clips to +/-100 % and reports it (the thesis's simulations evidently
ran without the limit: ``duty_limit=inf`` reproduces that, see ``studies``).
"""

from __future__ import annotations

import numpy as np

__all__ = ['DUTY_LIMIT', 'feedforward', 'feedback', 'saturate']

DUTY_LIMIT = 100.0   # [%]


def feedforward(a2, a3, a4, theta_hat, omega):
    """``phi^T f`` without the acceleration term [%] (eq 3.10, ``a1^ = 0``)."""
    return a2 * omega + a3 * np.sin(theta_hat) + a4 * np.cos(theta_hat)


def feedback(lam, omega_d, omega):
    """``u_v = lambda (omega_d - theta')`` [%], added (eq 3.16 with the stabilising sign)."""
    return lam * (omega_d - omega)


def saturate(u, limit=DUTY_LIMIT):
    """``(duty, saturated)``: ``u`` clipped to +/-``limit``; a non-finite ``u`` gives 0 %
    (and counts as saturated: the controller could not deliver what it computed)."""
    u = np.asarray(u, dtype=float)
    bad = ~np.isfinite(u)
    d = np.where(bad, 0.0, np.clip(u, -limit, limit))
    sat = bad | (np.abs(np.where(bad, 0.0, u)) > limit)
    if d.ndim == 0:
        return float(d), bool(sat)
    return d, sat
