"""The spinner and the common interface of the three robot models.

Spinner conventions (all robots, thesis eqs 2.1, 2.11, 3.1):

* ``theta`` [rad] is the spinner angle measured from hanging straight down **relative to the body
  that carries the motor**, positive counter-clockwise seen from the motor side (the robot's
  right side: x forward to the right, z up).  The spinner mass sits at
  ``pivot + l_p (sin(theta + psi), -cos(theta + psi))`` where ``psi`` is the body's tilt (0 for
  the fixed pivot and the basketball robot).
* The motor torque ``tau`` (``motor.py``) acts between body and spinner; positive ``tau`` and
  positive duty drive ``theta`` positive.
* ``I_p`` is the spinner's inertia about its own centre of mass; ``I_p* = I_p + m_p l_p^2``.

Every model exposes the same interface (used by ``simulator.Simulator`` /
``BatchSimulator``, ``sensors.SimulatedHardware`` and the analysis/tests):

* ``robot``, ``coordinate_names`` (generalised coordinates ``q``), ``state_names``; the state is
  ``x = (q, q')``, a flat vector of length ``n = 2 len(q)``.
* ``static_equilibrium()`` -- state at rest with the spinner hanging down (``theta + psi = 0``).
* ``energy(x)`` -- total mechanical energy [J], zero at the static equilibrium.
* ``initial_mode(x)``, ``mode_name(mode)``, the hybrid mode logic (``kernel(...).deriv`` returns
  the guards, ``transition`` the switch).
* ``observables(x, mode, duty)`` -- the ground truth of ``iajr_msgs/GroundTruth`` (plus extras).
* ``kernel(xp, p)`` -- the right-hand side for a backend (``backend.SCALAR``/``VECTOR``) and
  runtime parameters ``p`` (floats, or arrays for a batch) from ``runtime_params``.

Option ``motor='off'`` removes the motor (no torque, no back-EMF damping: a freewheeling
spinner), e.g. for energy-conservation checks.  Option ``spinner='constant_speed'`` holds
``theta'`` at its initial value (the motor delivers whatever torque that takes;
``motor_torque`` reports it): the constant-angular-velocity assumption of thesis 2.2.2 / 2.3,
used to check eq 2.24.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any, Dict, Sequence, Tuple

import numpy as np

from .params import RobotConfig

__all__ = ['RobotModel', 'SPINNER_MODES', 'stack_runtime']

SPINNER_MODES = ('free', 'constant_speed')
MOTOR_MODES = ('on', 'off')


class RobotModel:
    """Base class: the parts of a robot model that do not depend on the robot."""

    robot = ''
    coordinate_names: Tuple[str, ...] = ()
    mode_fields: Tuple[str, ...] = ()
    guard_names: Tuple[str, ...] = ()
    event_kinds: Tuple[str, ...] = ()
    spinner_index = 0         # index of theta in q
    default_max_step = 2.5e-3   # [s] RK4 step the simulator uses unless told otherwise

    def __init__(self, cfg: RobotConfig, spinner: str = 'free', motor: str = 'on'):
        if cfg.robot != self.robot:
            raise ValueError(f'{type(self).__name__} needs a {self.robot!r} config, '
                             f'got {cfg.robot!r}')
        if spinner not in SPINNER_MODES:
            raise ValueError(f"spinner must be one of {', '.join(SPINNER_MODES)}, got {spinner!r}")
        if motor not in MOTOR_MODES:
            raise ValueError(f"motor must be one of {', '.join(MOTOR_MODES)}, got {motor!r}")
        self.cfg = cfg
        self.spinner = spinner
        self.motor = motor
        self.constant_speed = spinner == 'constant_speed'
        self.nq = len(self.coordinate_names)
        self.n = 2 * self.nq
        self.state_names = tuple(self.coordinate_names) + tuple(
            c + '_dot' for c in self.coordinate_names)
        self.p = self.runtime_params(cfg)
        if motor == 'off':        # spinner freewheels: no torque, no back-EMF damping
            self.p.C1 = 0.0

    # ---- runtime parameters -----------------------------------------------------------------
    def runtime_params(self, cfg: RobotConfig) -> SimpleNamespace:
        s, m = cfg.spinner, cfg.motor
        return SimpleNamespace(
            g=cfg.g, m_p=s.m_p, l_p=s.l_p, I_p=s.I_p, I_star=s.I_star, mlp=s.m_p * s.l_p,
            C1=m.C1, C2=m.C2, R_g=m.R_g)

    # ---- modes ------------------------------------------------------------------------------
    def mode_name(self, mode) -> str:
        raise NotImplementedError

    def mode_names(self, mode, N: int) -> np.ndarray:
        """``mode_name`` over a batch of ``N`` robots (``mode``: tuple of (N,) arrays), as an
        (N,) array of names. Models override it with a vectorised form (BatchSimulator calls it
        at every right-hand-side evaluation with a callable input)."""
        return np.array([self.mode_name(tuple(c[i] for c in mode)) for i in range(N)])

    def initial_mode(self, x) -> tuple:
        raise NotImplementedError

    # ---- common helpers ---------------------------------------------------------------------
    def check_state(self, x) -> np.ndarray:
        a = np.array(x, dtype=float).reshape(-1)
        if a.shape != (self.n,):
            raise ValueError(f'{self.robot} state must have {self.n} entries '
                             f'({", ".join(self.state_names)}), got {a.shape[0]}')
        if not np.all(np.isfinite(a)):
            raise ValueError(f'{self.robot} state must be finite, got {a.tolist()}')
        return a

    def motor_torque(self, x, duty: float, mode=None) -> float:
        """[N m] the motor torque on the spinner at state ``x`` and duty (after sanitising).

        With ``spinner='constant_speed'`` this is the torque the prescribed motion takes."""
        p = self.p
        w = x[self.nq + self.spinner_index]
        if self.constant_speed:
            return self._required_torque(x, mode if mode is not None else self.initial_mode(x))
        return p.C1 * (p.C2 * duty - p.R_g * w)

    def _required_torque(self, x, mode):
        raise NotImplementedError

    def kernel(self, xp, p=None):
        raise NotImplementedError

    def deriv(self, x, mode=None, duty: float = 0.0, t: float = 0.0):
        """Convenience: ``dx/dt`` as an array at state ``x`` (scalar backend)."""
        from .backend import SCALAR
        x = self.check_state(x)
        mode = self.initial_mode(x) if mode is None else mode
        dx, _ = self.kernel(SCALAR).deriv(t, tuple(float(v) for v in x), mode, float(duty))
        return np.array(dx)

    def guards(self, x, mode=None, duty: float = 0.0, t: float = 0.0):
        from .backend import SCALAR
        x = self.check_state(x)
        mode = self.initial_mode(x) if mode is None else mode
        _, g = self.kernel(SCALAR).deriv(t, tuple(float(v) for v in x), mode, float(duty))
        return g

    def _base_observables(self, x, mode, duty) -> Dict[str, Any]:
        x = np.asarray(x, dtype=float)
        i = self.spinner_index
        return {
            'robot': self.robot,
            'mode': self.mode_name(mode),
            'coordinate_names': list(self.coordinate_names),
            'position': x[:self.nq].tolist(),
            'velocity': x[self.nq:].tolist(),
            'spinner_angle': float(x[i]),
            'spinner_velocity': float(x[self.nq + i]),
            'mechanical_energy': float(self.energy(x)),
            'motor_torque': float(self.motor_torque(x, duty, mode)),
            'duty_applied': float(duty),
        }


def stack_runtime(items: Sequence[SimpleNamespace]) -> SimpleNamespace:
    """Stack per-robot runtime parameters into arrays (one element per robot)."""
    keys = vars(items[0]).keys()
    out = {}
    for k in keys:
        vals = [getattr(it, k) for it in items]
        out[k] = np.array(vals, dtype=float)
    return SimpleNamespace(**out)
