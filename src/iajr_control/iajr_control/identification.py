"""Off-line spinner identification (thesis section 3.2) and a faster estimator.

Gradient adaptation (the thesis's self-tuning controller, eqs 3.7-3.15).  With the plant
``u = a1 theta'' + a2 theta' + a3 sin(theta_hat) + a4 cos(theta_hat)`` (``plant.py``) and the
command ``u = phi^T f - lambda e`` (``a1^ = 0``, ``e = theta' - omega_d``, ``omega_d``
constant, so ``theta'' = e'``), the error obeys

    a1 e' + lambda e = phi~^T f,     phi~ = phi^ - phi    (eq 3.12 drops the a1 e' term)

i.e. ``e = H(s) [phi~^T f]`` with ``H(s) = 1 / (a1 s + lambda)``: strictly positive real, ``k =
1 > 0``.  Lemma 1 (eq 3.8) then requires

    phi^' = -Gamma e f,      Gamma = diag(0, gamma1, gamma2, gamma2)

The printed eq 3.14, ``phi~' = +gamma e f``, is the opposite sign: it drives the estimates away
(the tests show it diverges).  Intuition: when the spinner is too slow (``e < 0``) at positive
speed the damping estimate ``a2^`` must grow, ``a2^' = -gamma1 e theta' > 0``.

Convergence time constants (averaging, docs/control.md).  Near the target ``theta ~ omega_d t``;
the estimate errors move slowly, so ``e`` is ``H`` applied to ``phi~2 omega_d`` (DC gain
``1/lambda``) plus the sinusoids ``phi~3 sin + phi~4 cos`` (gain ``|H(j w)|``, phase
``-phi_H``, ``tan phi_H = a1 omega_d / lambda``).  Averaging over a turn:

    phi~2' = -(gamma1 omega_d^2 / lambda) phi~2                         tau2 = lambda / (gamma1 omega_d^2)
    [phi~3, phi~4]' = -(gamma2 |H| / 2) [[cos phi_H, sin phi_H], [-sin phi_H, cos phi_H]] [phi~3, phi~4]

so ``a3^, a4^`` converge as ``exp(-t / tau34)`` while rotating at ``nu = (gamma2 / 2) Im``::

    tau34 = 2 (lambda^2 + a1^2 omega_d^2) / (gamma2 lambda)      nu = gamma2 a1 omega_d / (2 (lambda^2 + a1^2 omega_d^2))

With the thesis's gains (gamma1 = 0.02, gamma2 = 0.2, lambda = 10, omega_d = 5, tapping spinner
``a1 = 0.166``): tau2 = 20 s, tau34 = 100.7 s.  ``predict_convergence`` turns these into the
time each estimate enters a +/-2 % band from given initial estimates (e.g. 78 s for ``a2`` and
about 400 s for ``a3``/``a4`` from zero), against the thesis's quoted ~80-100 s.

Faster estimator: ``RLSEstimator``, recursive least squares with exponential forgetting on the
same regressor, in the sampled loop (what the node runs).  It regresses the applied duty of each
sample interval on the interval's measurements (``a1`` included, so no acceleration is needed
beyond a central difference of the speed estimate), all filtered by the same first-order low
pass (filtered regressors: the linear relation is kept, encoder quantisation noise is removed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Sequence

import numpy as np

from .plant import SpinnerPlant

__all__ = ['ADAPTATION_LAWS', 'GradientEstimator', 'RLSEstimator', 'gradient_time_constants',
           'averaged_error', 'predict_convergence', 'Identification', 'save_identification',
           'load_identification', 'THESIS_INITIAL_ESTIMATES']

ADAPTATION_LAWS = ('lemma1', 'printed')

# Thesis section 6.1, the three experiments' initial estimates (a2, a3, a4): blue, orange, green.
THESIS_INITIAL_ESTIMATES = {'blue': (0.0, 0.0, 0.0), 'orange': (0.0, 10.0, 10.0),
                            'green': (2.3, 30.0, 30.0)}


class GradientEstimator:
    """``phi^ = (a2^, a3^, a4^)`` under the gradient law ``phi^' = sign Gamma e f``.

    ``law='lemma1'`` (default) is ``sign = -1`` (converges); ``'printed'`` is eq 3.14 as printed
    (``sign = +1``, diverges), kept only to demonstrate the erratum.
    """

    def __init__(self, gamma1: float, gamma2: float, phi0: Sequence[float] = (0.0, 0.0, 0.0),
                 law: str = 'lemma1'):
        if law not in ADAPTATION_LAWS:
            raise ValueError(f"adaptation law must be one of {', '.join(ADAPTATION_LAWS)}, "
                             f"got {law!r}")
        for name, v in (('gamma1', gamma1), ('gamma2', gamma2)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {v!r}')
        self.gamma1 = float(gamma1)
        self.gamma2 = float(gamma2)
        self.law = law
        self.sign = -1.0 if law == 'lemma1' else 1.0
        self.phi = np.array(phi0, dtype=float).reshape(3)

    def rate(self, e, omega, theta_hat, phi=None):
        """``d(a2^, a3^, a4^)/dt`` (works on arrays: broadcast over robots)."""
        s = self.sign
        return (s * self.gamma1 * e * omega, s * self.gamma2 * e * np.sin(theta_hat),
                s * self.gamma2 * e * np.cos(theta_hat))

    def update(self, e: float, omega: float, theta_hat: float, dt: float,
               adapt_gravity: bool = True) -> np.ndarray:
        """One explicit Euler step of the law over ``dt`` (the sampled form, thesis 6.1: 10 ms
        steps).  ``adapt_gravity=False`` freezes ``a3^, a4^`` (encoder not yet referenced)."""
        d2, d3, d4 = self.rate(e, omega, theta_hat)
        new = self.phi + dt * np.array([d2, d3 if adapt_gravity else 0.0,
                                        d4 if adapt_gravity else 0.0])
        if np.all(np.isfinite(new)):
            self.phi = new
        return self.phi


class RLSEstimator:
    """Recursive least squares with forgetting on filtered regressors (sampled loop).

    Model per sample interval ``[t_{k-1}, t_k]`` (duty ``u_{k-1}`` held, angle advancing from
    ``theta_{k-1}`` to ``theta_k``)::

        u_{k-1} = a1 acc_k + a2 w^_k + a3 <sin theta_hat>_k + a4 <cos theta_hat>_k

    with ``w^_k`` the interval's mean speed (backward difference), ``<sin>_k = (cos th_{k-1} -
    cos th_k) / (th_k - th_{k-1})`` (exact mean for a uniformly advancing angle),
    ``acc_k = (w^_{k+1} - w^_{k-1}) / (2 h)`` (so each interval enters one sample late).  Both
    sides pass the low pass ``y_f <- y_f + alpha (y - y_f)`` (``alpha = 1 - exp(-h /
    filter_tc)``) and the standard RLS update with forgetting factor ``exp(-h / memory)``;
    the covariance trace is capped (``max_trace``) so weakly excited directions do not wind up.

    ``phi`` (a2, a3, a4) and ``a1`` are the estimates.
    """

    def __init__(self, phi0: Sequence[float] = (0.0, 0.0, 0.0), a1_0: float = 0.0,
                 memory: float = 10.0, filter_tc: float = 0.05, p0: float = 1e3,
                 max_trace: float = 1e4):
        for name, v in (('memory', memory), ('filter_tc', filter_tc), ('p0', p0),
                        ('max_trace', max_trace)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {v!r}')
        self.memory = float(memory)
        self.filter_tc = float(filter_tc)
        self.theta = np.array([a1_0, *phi0], dtype=float)
        self.P = np.eye(4) * float(p0)
        self.p0 = float(p0)
        self.max_trace = float(max_trace)
        self._hist = []           # pending intervals: (u, w^, <sin>, <cos>, dt)
        self._w_prev: Optional[float] = None
        self._filt: Optional[np.ndarray] = None
        self.n_updates = 0

    @property
    def phi(self) -> np.ndarray:
        return self.theta[1:].copy()

    @property
    def a1(self) -> float:
        return float(self.theta[0])

    def reset_history(self):
        """Forget pending intervals (after a gap, an encoder re-reference or saturation)."""
        self._hist = []
        self._w_prev = None

    def update(self, u_prev: float, theta_prev: float, theta: float, w_hat: float,
               dt: float) -> np.ndarray:
        """Feed one interval: duty ``u_prev`` applied from ``theta_prev`` to ``theta`` over
        ``dt`` with mean speed ``w_hat``.  Returns ``phi``."""
        vals = (u_prev, theta_prev, theta, w_hat, dt)
        if not all(math.isfinite(v) for v in vals) or dt <= 0.0:
            self.reset_history()
            return self.phi
        dth = theta - theta_prev
        if abs(dth) > 1e-9:
            ms = (math.cos(theta_prev) - math.cos(theta)) / dth
            mc = (math.sin(theta) - math.sin(theta_prev)) / dth
        else:
            ms, mc = math.sin(theta), math.cos(theta)
        self._hist.append((u_prev, w_hat, ms, mc, dt))
        if len(self._hist) < 3:
            return self.phi
        (u0, w0, _, _, dt0), (u1, w1, s1, c1, dt1), (_, w2, _, _, dt2) = self._hist[-3:]
        self._hist = self._hist[-2:]
        acc = (w2 - w0) / (0.5 * dt0 + dt1 + 0.5 * dt2)
        z = np.array([u1, acc, w1, s1, c1])
        alpha = 1.0 - math.exp(-dt1 / self.filter_tc)
        if self._filt is None:
            self._filt = z.copy()
        else:
            self._filt += alpha * (z - self._filt)
        y = self._filt[0]
        phi = self._filt[1:]
        lam = math.exp(-dt1 / self.memory)
        P = self.P
        Pphi = P @ phi
        den = lam + float(phi @ Pphi)
        K = Pphi / den
        err = y - float(phi @ self.theta)
        theta = self.theta + K * err
        P = (P - np.outer(K, Pphi)) / lam
        P = 0.5 * (P + P.T)
        tr = float(np.trace(P))
        if tr > self.max_trace:
            P *= self.max_trace / tr
        if np.all(np.isfinite(theta)) and np.all(np.isfinite(P)):
            self.theta, self.P = theta, P
            self.n_updates += 1
        else:
            self.P = np.eye(4) * self.p0
        return self.phi


# --------------------------------------------------------------------------------------------
# predictions


def gradient_time_constants(a1: float, lam: float, gamma1: float, gamma2: float,
                            omega_d: float) -> Dict[str, float]:
    """Averaged convergence of the gradient law (module docstring): ``tau2``, ``tau34`` [s],
    rotation rate ``nu`` [rad/s] of the (a3, a4) error, and ``phi_H`` [rad]."""
    den = lam * lam + (a1 * omega_d) ** 2
    tau2 = lam / (gamma1 * omega_d ** 2) if gamma1 > 0 else math.inf
    tau34 = 2.0 * den / (gamma2 * lam) if gamma2 > 0 else math.inf
    nu = gamma2 * a1 * omega_d / (2.0 * den)
    return {'tau2': tau2, 'tau34': tau34, 'nu': nu, 'phi_H': math.atan2(a1 * omega_d, lam),
            'tau34_simple': 2.0 * lam / gamma2 if gamma2 > 0 else math.inf}


def averaged_error(t, err0: Sequence[float], tc: Dict[str, float]) -> np.ndarray:
    """Averaged estimate errors ``(phi~2, phi~3, phi~4)`` at times ``t`` from ``err0``."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    e2 = err0[0] * np.exp(-t / tc['tau2'])
    rot = tc['nu'] * t
    dec = np.exp(-t / tc['tau34'])
    e3 = dec * (err0[1] * np.cos(rot) - err0[2] * np.sin(rot))
    e4 = dec * (err0[1] * np.sin(rot) + err0[2] * np.cos(rot))
    return np.stack([e2, e3, e4], axis=-1)


def predict_convergence(plant: SpinnerPlant, phi0: Sequence[float], lam: float, gamma1: float,
                        gamma2: float, omega_d: float, tol: float = 0.02,
                        t_max: float = 5000.0) -> Dict[str, float]:
    """Predicted time [s] after which each of ``a2^, a3^, a4^`` stays within ``tol`` (relative)
    of its true value, from the averaged error dynamics; plus the time constants."""
    tc = gradient_time_constants(plant.a1, lam, gamma1, gamma2, omega_d)
    true = np.array([plant.a2, plant.a3, plant.a4])
    err0 = np.asarray(phi0, dtype=float) - true
    t = np.linspace(0.0, t_max, int(t_max * 10) + 1)
    E = averaged_error(t, err0, tc)
    out = dict(tc)
    for i, name in enumerate(('a2', 'a3', 'a4')):
        bad = np.abs(E[:, i]) > tol * abs(true[i])
        idx = np.nonzero(bad)[0]
        out[f't_{name}'] = 0.0 if idx.size == 0 else (
            float(t[idx[-1] + 1]) if idx[-1] + 1 < t.size else math.inf)
    out['t_all'] = max(out['t_a2'], out['t_a3'], out['t_a4'])
    return out



# --------------------------------------------------------------------------------------------
# the identification file


@dataclass
class Identification:
    """Identified spinner parameters (what the control mode loads)."""

    a2: float                       # [%/(rad/s)]
    a3: float                       # [%]
    a4: float                       # [%]
    a1: Optional[float] = None      # [% s^2/rad] (RLS only)
    robot: str = ''
    estimator: str = ''
    conditions: Dict[str, object] = field(default_factory=dict)
    true_values: Optional[Dict[str, float]] = None   # simulation only

    @property
    def delta_theta(self) -> float:
        """[rad] encoder offset implied by the estimates (eq 3.2)."""
        return math.atan2(self.a4, self.a3)

    @property
    def gravity_amplitude(self) -> float:
        return math.hypot(self.a3, self.a4)

    def as_dict(self) -> dict:
        d = {'robot': self.robot, 'estimator': self.estimator, 'a2': float(self.a2),
             'a3': float(self.a3), 'a4': float(self.a4),
             'delta_theta': float(self.delta_theta),
             'gravity_amplitude': float(self.gravity_amplitude)}
        if self.a1 is not None:
            d['a1'] = float(self.a1)
        d['conditions'] = {k: (float(v) if isinstance(v, (int, float, np.floating))
                               and not isinstance(v, bool) else v)
                           for k, v in self.conditions.items()}
        if self.true_values is not None:
            d['true_values'] = {k: float(v) for k, v in self.true_values.items()}
        return d


def save_identification(path, ident: Identification) -> str:
    """Write ``ident`` as YAML (``identification:`` mapping, units in the header comment).

    Atomic: written to a temporary file in the same folder, flushed to disk, then renamed over
    ``path`` -- an interrupted save (Ctrl-C, power loss) leaves the old file or none, never a
    partial one. Creates missing folders; returns the absolute path. Refuses non-finite
    estimates (``ValueError``)."""
    import yaml
    from iajr_sim.files import atomic_write_text
    for name in ('a2', 'a3', 'a4'):
        v = getattr(ident, name)
        if not math.isfinite(float(v)):
            raise ValueError(f'refusing to save a non-finite estimate {name} = {v!r}')
    text = ('# iajr spinner identification (thesis 3.2): u = a2 theta\' + a3 sin(theta_hat) '
            '+ a4 cos(theta_hat)\n# a2 [%/(rad/s)], a3, a4 [%], a1 [% s^2/rad], delta_theta '
            '[rad] = atan2(a4, a3)\n')
    text += yaml.safe_dump({'identification': ident.as_dict()}, sort_keys=False)
    return atomic_write_text(path, text)


def load_identification(path) -> Identification:
    """Read a file written by ``save_identification``; ``ValueError`` naming the bad field."""
    import yaml
    try:
        with open(path, 'r', encoding='utf-8') as fh:
            doc = yaml.safe_load(fh)
    except OSError as exc:
        raise ValueError(f'{path}: cannot read identification file: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'{path}: not valid YAML: {exc}') from None
    if not isinstance(doc, dict) or not isinstance(doc.get('identification'), dict):
        raise ValueError(f"{path}: expected a mapping with an 'identification' section")
    d = doc['identification']
    vals = {}
    for key in ('a2', 'a3', 'a4'):
        v = d.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{path}: identification.{key} must be a finite number, got {v!r}")
        vals[key] = float(v)
    a1 = d.get('a1')
    if a1 is not None and (isinstance(a1, bool) or not isinstance(a1, (int, float))
                           or not math.isfinite(a1)):
        raise ValueError(f'{path}: identification.a1 must be a finite number, got {a1!r}')
    return Identification(a1=None if a1 is None else float(a1), robot=str(d.get('robot', '')),
                          estimator=str(d.get('estimator', '')),
                          conditions=dict(d.get('conditions') or {}),
                          true_values=d.get('true_values'), **vals)
