"""Hybrid integration of the robot models: ``Simulator`` (one robot) and ``BatchSimulator``
(many robots at once, vectorised with numpy, each with its own parameters and input).

Integrator: classical fixed-step Runge-Kutta 4 with steps ``h <= max_step`` that end exactly on
every ``step(dt)`` boundary (so a held input changes only at step boundaries), plus event
location for the hybrid modes:

1. Each model's kernel returns, with the derivative, its *guards*: one value per possible switch,
   positive while the current mode holds (``basketball``: ``+/-(y_m - S_f)``; ``tapping``:
   spring, friction cone / slide direction, pivot normal force).
2. When a guard is negative at the end of an RK4 step, the crossing time is located on the
   cubic Hermite interpolant of the step (state and derivative at both ends) by the Illinois
   method to ``event_tol`` [s]; the state at that time is then recomputed by an exact RK4 step of
   that length from the step's start, nudged forward until the guard has really crossed.
3. The model's ``transition`` switches the mode at that state (and applies any reset, e.g.
   ``X' := 0`` when a slide stops), the event is logged, and integration restarts from there.
   The guard of the new mode starts on its admissible side by construction; a guard already
   negative at a step's start (e.g. after an input jump) switches at once.  More than
   ``MAX_ZERO_TIME_SWITCHES`` switches without time advancing raise ``SimulationError``
   (chattering / Zeno), rather than looping.

Limits (docs/physics.md): a guard crossing twice within one RK4 step (grazing contact) is not
seen; RK4 is explicit, so a stiff closed loop needs small steps.  For callable inputs the step is
limited to ``2 / rho(J)`` with the spectral radius of the closed-loop Jacobian estimated by
finite differences at the start of every ``step()`` (for held inputs once, at construction): the
thesis's lambda = 280 velocity loop on the basketball robot (lambda* ~ 1.3e4 1/s) then runs at
h ~ 0.15 ms, correct but slow (about 4 s per simulated 20 s).

Inputs ``u`` for ``step(dt, u)``:

* a number: the PWM duty [%] held over the step (clamped to +/-100 %; NaN/inf -> 0 % and counted
  in ``input_faults``);
* a callable ``u(t, x, mode) -> duty`` evaluated at every stage (continuous-time controller);
  ``x`` is the state array, ``mode`` the mode name.  It must be a pure function: the integrator
  evaluates it at trial states (RK stages, event location, Jacobian estimate);
* a ``ContinuousController`` (object with ``n_states``, ``initial_state()``,
  ``output(t, x, mode, z)`` and ``rate(t, x, mode, z, duty)``): a controller with its own
  continuous state ``z`` (e.g. the adaptation law of thesis eq 3.14) integrated together with the
  robot; ``Simulator.controller_state`` holds ``z``.

``BatchSimulator`` takes the same kinds of inputs with arrays: a number or an ``(N,)`` array of
duties, or a callable ``u(t, X, modes) -> (N,)`` with ``t`` an ``(N,)`` array (robots can sit at
different times inside a step while events are handled), ``X`` an ``(N, n)`` array and
``modes`` an array of mode names.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Sequence

import numpy as np

from .backend import SCALAR, VECTOR
from .motor import sanitize_duty, sanitize_duty_array
from .params import RobotConfig
from .spinner import RobotModel, stack_runtime

__all__ = ['Simulator', 'BatchSimulator', 'Event', 'SimulationError', 'make_model',
           'Trajectory', 'MAX_ZERO_TIME_SWITCHES']

MAX_ZERO_TIME_SWITCHES = 16
CHATTER_WINDOW = 1e-6          # [s]
# sample points (fractions of a step) where a guard that starts on its surface is probed
_SURFACE_SAMPLES = tuple(2.0 ** -k for k in range(30, 3, -1)) + tuple(j / 8.0 for j in range(1, 8))
CHATTER_WINDOW_COUNT = 64
DEFAULT_EVENT_TOL = 1e-10      # [s]


class SimulationError(RuntimeError):
    """The integration cannot continue meaningfully (non-finite state, chattering)."""


class Event(NamedTuple):
    t: float            # [s] located switching time
    kind: str           # touch_down | lift_off | stick | slip | pivot_lift | pivot_reload
    mode_from: str
    mode_to: str
    robot: int = 0      # index in a BatchSimulator


class Trajectory(NamedTuple):
    t: np.ndarray       # (K,)
    x: np.ndarray       # (K, n)
    mode: List[str]     # (K,)
    duty: np.ndarray    # (K,) duty at the sample (held value or callable output)


def make_model(cfg_or_model, **options) -> RobotModel:
    """A model object for a ``RobotConfig`` (or pass a model through)."""
    if isinstance(cfg_or_model, RobotModel):
        return cfg_or_model
    if not isinstance(cfg_or_model, RobotConfig):
        raise TypeError(f'expected a RobotConfig or a model, got {type(cfg_or_model).__name__}')
    from .basketball import BasketballModel
    from .fixed_pivot import FixedPivotModel
    from .tapping import TappingModel
    cls = {'fixed_pivot': FixedPivotModel, 'basketball': BasketballModel,
           'tapping': TappingModel}[cfg_or_model.robot]
    return cls(cfg_or_model, **options)


def _is_controller(u) -> bool:
    return all(hasattr(u, a) for a in ('n_states', 'initial_state', 'output', 'rate'))


def _check_dt(dt) -> float:
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f'dt must be a number of seconds, got {dt!r}') from None
    if not math.isfinite(dt) or dt < 0.0:
        raise ValueError(f'dt must be finite and >= 0, got {dt!r}')
    return dt


# ============================================================================================
# one robot


class Simulator:
    """Advance one robot's hybrid dynamics.

    ``Simulator(model_or_config, x0=None, t0=0.0, mode=None, max_step=None, event_tol=1e-10,
    spinner='free', motor='on')``: ``max_step`` defaults to the model's ``default_max_step``
    (2.5 ms; tapping robot 1 ms); ``x0`` defaults to the model's static equilibrium; ``mode``
    (the model's mode tuple) defaults to the mode implied by ``x0``.
    """

    def __init__(self, model, x0=None, t0: float = 0.0, mode=None,
                 max_step: Optional[float] = None, event_tol: float = DEFAULT_EVENT_TOL,
                 **model_options):
        self.model = make_model(model, **model_options)
        m = self.model
        if max_step is None:
            max_step = m.default_max_step
        x = m.static_equilibrium() if x0 is None else m.check_state(x0)
        if not (math.isfinite(max_step) and max_step > 0.0):
            raise ValueError(f'max_step must be > 0, got {max_step!r}')
        self.max_step = float(max_step)
        self.event_tol = float(event_tol)
        self._t = float(t0)
        self._x = tuple(float(v) for v in x)
        self._mode = tuple(mode) if mode is not None else tuple(m.initial_mode(x))
        self._K = m.kernel(SCALAR)
        self._deriv = self._K.deriv
        self._n = m.n
        self._duty = 0.0
        self.events: List[Event] = []
        self.input_faults = 0
        self.pivot_lift_count = 0
        self.pivot_lift_time = 0.0
        self.n_rhs = 0
        self._controller = None
        self._z: tuple = ()
        self._recent: List[float] = []
        self._h_stab = self._stability_step(lambda t, x, mode: 0.0)   # held input

    # ---- properties ---------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._t

    @property
    def x(self) -> np.ndarray:
        return np.array(self._x)

    @property
    def mode(self) -> str:
        return self.model.mode_name(self._mode)

    @property
    def mode_state(self) -> tuple:
        return self._mode

    @property
    def duty(self) -> float:
        """[%] the duty applied at the end of the last step (after clamping)."""
        return self._duty

    @property
    def controller_state(self) -> np.ndarray:
        return np.array(self._z)

    def set_state(self, x, mode=None, t: Optional[float] = None):
        x = self.model.check_state(x)
        self._x = tuple(float(v) for v in x)
        self._mode = tuple(mode) if mode is not None else tuple(self.model.initial_mode(x))
        if t is not None:
            self._t = float(t)

    def ground_truth(self) -> Dict[str, Any]:
        """Observables of ``iajr_msgs/GroundTruth`` (same field names) plus extras."""
        out = self.model.observables(np.array(self._x), self._mode, self._duty)
        out.update(t=self._t, input_faults=self.input_faults,
                   pivot_lift_count=self.pivot_lift_count, pivot_lift_time=self.pivot_lift_time,
                   n_events=len(self.events))
        return out

    def energy(self) -> float:
        return self.model.energy(self._x)

    # ---- input plumbing -------------------------------------------------------------------
    def _make_input(self, u):
        """Return ``(ufun, const)``: ``ufun(t, x, mode) -> sanitised duty`` or a constant."""
        if _is_controller(u):
            if u is not self._controller:
                self._controller = u
                z0 = tuple(float(v) for v in u.initial_state())
                if len(z0) != int(u.n_states):
                    raise ValueError('controller initial_state() length != n_states')
                self._z = z0
            return None, None
        if callable(u):
            names = self.model.mode_name
            n = self._n

            def ufun(t, x, mode):
                v, bad = sanitize_duty(u(t, np.array(x[:n]), names(mode)))
                if bad:
                    self.input_faults += 1
                return v
            return ufun, None
        duty, bad = sanitize_duty(u)
        if bad:
            self.input_faults += 1
        return None, duty

    def _system(self, ufun, const):
        """Return ``deriv(t, x, mode) -> (dx, guards, duty)`` for the augmented state."""
        d = self._deriv
        if const is not None:
            def f(t, x, mode):
                dx, g = d(t, x, mode, const)
                return dx, g, const
            return f
        if ufun is not None:
            def f(t, x, mode):
                v = ufun(t, x, mode)
                dx, g = d(t, x, mode, v)
                return dx, g, v
            return f
        ctl = self._controller
        n = self._n
        names = self.model.mode_name

        def f(t, x, mode):
            xs, z = x[:n], x[n:]
            xa = np.array(xs)
            nm = names(mode)
            v, bad = sanitize_duty(ctl.output(t, xa, nm, np.array(z)))
            if bad:
                self.input_faults += 1
            dx, g = d(t, xs, mode, v)
            dz = tuple(float(a) for a in ctl.rate(t, xa, nm, np.array(z), v))
            return dx + dz, g, v
        return f

    def _stability_step(self, raw_u) -> float:
        """``2 / rho(J)`` for the closed loop at the current state, by finite differences.

        ``raw_u(t, x, mode)`` is the controller *before* the +/-100 % clamp, so a loop that
        starts saturated still gets the step its linear region needs."""
        x0 = np.array(self._x)
        mode = self._mode
        n = self._n
        d = self._deriv
        t = self._t

        def F(xx, uu):
            return np.array(d(t, tuple(xx), mode, uu)[0])

        def U(xx):
            try:
                v = float(raw_u(t, tuple(xx), mode))
            except (TypeError, ValueError):
                return 0.0
            return v if math.isfinite(v) else 0.0
        u0 = U(x0)
        uc = min(max(u0, -100.0), 100.0)
        f0 = F(x0, uc)
        B = (F(x0, uc + 1e-3) - f0) / 1e-3
        J = np.empty((n, n))
        dU = np.empty(n)
        for j in range(n):
            e = 1e-6 * max(1.0, abs(x0[j]))
            xp = x0.copy()
            xp[j] += e
            J[:, j] = (F(xp, uc) - f0) / e
            dU[j] = (U(xp) - u0) / e
        self.n_rhs += n + 2
        J = J + np.outer(B, dU)
        rho = float(np.max(np.abs(np.linalg.eigvals(J)))) if np.all(np.isfinite(J)) else 0.0
        return 2.0 / rho if rho > 0.0 else math.inf

    # ---- stepping -------------------------------------------------------------------------
    def step(self, dt: float, u=0.0) -> None:
        """Advance by ``dt`` [s] with input ``u`` (see module docstring)."""
        dt = _check_dt(dt)
        if dt == 0.0:
            return
        ufun, const = self._make_input(u)
        h_max = self.max_step
        if const is None:
            names = self.model.mode_name
            if ufun is not None:
                raw = (lambda t, x, mode: u(t, np.array(x), names(mode)))
            else:
                z = np.array(self._z)
                raw = (lambda t, x, mode: u.output(t, np.array(x), names(mode), z))
            h_max = min(h_max, self._stability_step(raw))
        else:
            h_max = min(h_max, self._h_stab)
        f = self._system(ufun, const)
        x_prev, mode_prev, t_prev = self._x, self._mode, self._t
        n_ev = len(self.events)
        try:
            self._integrate(self._t + dt, f, h_max, ufun, const)
        except SimulationError:
            self._x, self._mode, self._t = x_prev, mode_prev, t_prev
            del self.events[n_ev:]
            raise
        except (ArithmeticError, ValueError) as exc:
            # math.sin(inf), overflow ...: the state ran away inside the step
            self._x, self._mode, self._t = x_prev, mode_prev, t_prev
            del self.events[n_ev:]
            raise SimulationError(
                f'{self.model.robot}: state became non-finite between t={t_prev:.6f} s and '
                f't={t_prev + dt:.6f} s ({exc}); reduce max_step or check the parameters'
            ) from exc
        if not all(math.isfinite(v) for v in self._x):
            bad = self._x
            self._x, self._mode, self._t = x_prev, mode_prev, t_prev
            del self.events[n_ev:]
            raise SimulationError(
                f'{self.model.robot}: state became non-finite between t={t_prev:.6f} s and '
                f't={t_prev + dt:.6f} s ({bad}); reduce max_step or check the parameters')

    def run(self, duration: float, u=0.0, dt: float = 0.01) -> Trajectory:
        """Step ``duration`` seconds in steps of ``dt`` with input ``u`` (anything ``step``
        takes), recording the state after each step and at the start."""
        n = int(round(duration / dt))
        ts = [self._t]
        xs = [self._x]
        ms = [self.mode]
        ds = [self._duty]
        for _ in range(n):
            self.step(dt, u)
            ts.append(self._t)
            xs.append(self._x)
            ms.append(self.mode)
            ds.append(self._duty)
        return Trajectory(np.array(ts), np.array(xs), ms, np.array(ds))

    # ---- the hybrid loop ------------------------------------------------------------------
    def _integrate(self, t_end, f, h_max, ufun, const):
        model = self.model
        x = self._x + self._z
        n = self._n
        mode = self._mode
        t0 = self._t
        f0, g0, v = f(t0, x, mode)
        nrhs = 1
        zero_time = 0
        last_switch_t = None
        t = t0
        fast = _rk4_held(len(x)) if (const is not None and not self._z) else None
        d = self._deriv
        while True:
            rem = t_end - t0
            if rem <= 1e-15 * max(1.0, abs(t_end)):
                break
            # sub-steps of at most h_max on a fixed grid from the step's start; after an event
            # the robot finishes the current sub-step (same grid as BatchSimulator)
            h = rem if rem <= h_max else (rem / math.ceil(rem / h_max) if rem < 2.0 * h_max
                                          else h_max)
            t_sub = t0 + h
            while True:
                if g0 and min(g0) < 0.0:
                    # guards already violated (input jump, simultaneous events): switch now
                    i = min(range(len(g0)), key=lambda j: g0[j])
                    x, mode = self._switch(t, x, mode, v, i)
                    zero_time = zero_time + 1 if last_switch_t == t else 1
                    last_switch_t = t
                    self._check_chatter(zero_time, t, i, mode)
                    f0, g0, v = f(t, x, mode)
                    nrhs += 1
                    continue
                r = t_sub - t
                if r <= 0.0:
                    break
                if fast is not None:
                    x1, f1, g1 = fast(d, t, x, f0, r, mode, const)
                    v1 = const
                else:
                    x1, _ = _rk4(f, t, x, f0, r, mode)
                    f1, g1, v1 = f(t_sub, x1, mode)
                nrhs += 4
                if not g1 or min(g1) >= 0.0:
                    if len(mode) == 4 and mode[3] > 0.5:
                        self.pivot_lift_time += r
                    t = t_sub
                    x, f0, g0, v = x1, f1, g1, v1
                    break
                # ---- an event inside (t, t_sub]
                tau, xe, fe, ge, ve, k = self._locate(f, t, x, f0, g0, x1, f1, g1, r, mode)
                nrhs += k
                if len(mode) == 4 and mode[3] > 0.5:
                    self.pivot_lift_time += tau
                t = t_sub if tau >= r else t + tau
                fired = [gi <= 0.0 and g1i < 0.0 for gi, g1i in zip(ge, g1)]
                if not any(fired):
                    fired = [gi <= 0.0 for gi in ge]
                i = min((j for j in range(len(ge)) if fired[j]), key=lambda j: ge[j])
                x, mode = self._switch(t, xe, mode, ve, i)
                zero_time = zero_time + 1 if last_switch_t == t else 1
                last_switch_t = t
                self._check_chatter(zero_time, t, i, mode)
                f0, g0, v = f(t, x, mode)
                nrhs += 1
            t0 = t_sub
        self._t = t_end if abs(t - t_end) <= 1e-12 * max(1.0, abs(t_end)) else t
        self._x = x[:n]
        self._z = x[n:]
        self._mode = mode
        self._duty = v
        self.n_rhs += nrhs

    def _check_chatter(self, zero_time, t, i, mode):
        """Raise on chattering: many switches without time advancing, or a Zeno-like pile-up
        (``CHATTER_WINDOW_COUNT`` switches within ``CHATTER_WINDOW`` seconds)."""
        model = self.model
        why = None
        if zero_time > MAX_ZERO_TIME_SWITCHES:
            why = f'{zero_time} mode switches at t={t:.9f} s without time advancing'
        else:
            times = self._recent
            times.append(t)
            if len(times) > CHATTER_WINDOW_COUNT:
                times.pop(0)
                if times[-1] - times[0] < CHATTER_WINDOW:
                    why = (f'{CHATTER_WINDOW_COUNT} mode switches within '
                           f'{times[-1] - times[0]:.2e} s at t={t:.9f} s')
        if why:
            raise SimulationError(
                f'{model.robot}: {why} (chattering at the {model.guard_names[i]} guard, mode '
                f'{model.mode_name(mode)}; e.g. friction so high that sliding is inconsistent)')

    def _account(self, mode, h):
        if len(mode) == 4 and mode[3] > 0.5:     # tapping: back pivot would lift
            self.pivot_lift_time += h

    def _switch(self, t, x, mode, v, i):
        model = self.model
        n = self._n
        fired = tuple(j == i for j in range(len(model.guard_names)))
        if model.robot == 'tapping':
            xs, mode2, kinds = model.transition(SCALAR, model.p, t, x[:n], mode, v, fired,
                                                self._K)
        else:
            xs, mode2, kinds = model.transition(SCALAR, model.p, t, x[:n], mode, v, fired)
        kind = model.event_kinds[int(kinds[i])]
        self.events.append(Event(t, kind, model.mode_name(mode), model.mode_name(mode2)))
        if kind == 'pivot_lift':
            self.pivot_lift_count += 1
        return tuple(xs) + x[n:], tuple(mode2)

    def _locate(self, f, t, x0, f0, g0, x1, f1, g1, h, mode):
        """Earliest crossing of the guards negative at ``x1``: returns ``(tau, x, f, g, v,
        n_rhs)`` at a time where the guard is <= 0 (crossed)."""
        fired = [gi < 0.0 for gi in g1]
        tol = self.event_tol
        nrhs = 0

        def phi_of(g):
            return min(g[j] for j in range(len(g)) if fired[j])

        def herm(theta):
            a = theta * theta
            b = a * theta
            h00 = 2 * b - 3 * a + 1.0
            h10 = (b - 2 * a + theta) * h
            h01 = -2 * b + 3 * a
            h11 = (b - a) * h
            return tuple(h00 * p + h10 * q + h01 * r + h11 * s
                         for p, q, r, s in zip(x0, f0, x1, f1))

        sg = getattr(self._K, 'state_guards', None)

        def phi_h(tau):
            nonlocal nrhs
            if sg is not None:
                return phi_of(sg(t + tau, herm(tau / h), mode))
            nrhs += 1
            return phi_of(f(t + tau, herm(tau / h), mode)[1])

        lo, flo = 0.0, phi_of(g0)
        hi, fhi = h, phi_of(g1)
        g0m, g1m = flo, fhi
        tol = max(tol, 1e-6 * h)
        if flo <= 0.0:
            # the guard starts on the surface (e.g. a slide that has just begun): find the first
            # admissible sample (geometric near the start, where a short excursion lives, then
            # uniform), and bracket the first crossing after it
            found = False
            for tj in _SURFACE_SAMPLES:
                tj *= h
                pj = phi_h(tj)
                if not found:
                    if pj > 0.0:
                        lo, flo, found = tj, pj, True
                elif pj <= 0.0:
                    hi, fhi = tj, pj
                    break
            if not found:
                lo, flo = 0.0, 0.0
        if flo > 0.0:
            side = 0
            for _ in range(100):
                if hi - lo <= tol:
                    break
                tn = hi - fhi * (hi - lo) / (fhi - flo)
                if not lo < tn < hi:
                    tn = 0.5 * (lo + hi)
                pn = phi_h(tn)
                if pn <= 0.0:
                    hi, fhi = tn, pn
                    if side == -1:
                        flo *= 0.5
                    side = -1
                else:
                    lo, flo = tn, pn
                    if side == 1:
                        fhi *= 0.5
                    side = 1
            tau = hi
        else:
            tau = 0.0
        # exact state at tau by one RK4 step; nudge forward until the guard has crossed
        if tau >= h:
            xe, fe, ge, ve = x1, *f(t + h, x1, mode)
            return h, xe, fe, ge, ve, nrhs + 1
        slope = (fhi - flo) / (hi - lo) if hi > lo and fhi < flo else (g1m - g0m) / h
        step = max(tol, 1e-14 * max(1.0, abs(t)))
        for _ in range(60):
            if tau <= 0.0:
                xe = x0
            else:
                xe, _ = _rk4(f, t, x0, f0, tau, mode)
                nrhs += 3
            fe, ge, ve = f(t + tau, xe, mode)
            nrhs += 1
            pe = phi_of(ge)
            if pe <= 0.0 or tau >= h:
                break
            # still on the old side: secant step past the surface
            jump = 1.5 * pe / -slope if slope < 0.0 else step
            tau = min(h, tau + max(jump, step))
            step *= 4.0
        return tau, xe, fe, ge, ve, nrhs


_RK4_CACHE: Dict[int, Callable] = {}


def _rk4_held(n: int) -> Callable:
    """RK4 step for a held input, unrolled for ``n`` state components (generated once per
    ``n``): ``rk(deriv, t, x, k1, h, mode, u) -> (x1, f1, g1)`` with the derivative and guards
    at the end of the step.  The lean scalar fast path: no per-component loops."""
    fn = _RK4_CACHE.get(n)
    if fn is not None:
        return fn
    r = range(n)
    X = ', '.join(f'x{i}' for i in r) + ','
    A = ', '.join(f'a{i}' for i in r) + ','
    B = ', '.join(f'b{i}' for i in r) + ','
    C = ', '.join(f'c{i}' for i in r) + ','
    E = ', '.join(f'e{i}' for i in r) + ','
    src = f"""
def rk(d, t, x, k, h, mode, u):
    ({X}) = x
    ({A}) = k
    hh = 0.5 * h
    ({B}), _ = d(t + hh, ({', '.join(f'x{i} + hh * a{i}' for i in r)},), mode, u)
    ({C}), _ = d(t + hh, ({', '.join(f'x{i} + hh * b{i}' for i in r)},), mode, u)
    ({E}), _ = d(t + h, ({', '.join(f'x{i} + h * c{i}' for i in r)},), mode, u)
    h6 = h / 6.0
    x1 = ({', '.join(f'x{i} + h6 * (a{i} + 2.0 * (b{i} + c{i}) + e{i})' for i in r)},)
    f1, g1 = d(t + h, x1, mode, u)
    return x1, f1, g1
"""
    ns: Dict[str, Any] = {}
    exec(compile(src, f'<rk4_held_{n}>', 'exec'), ns)
    fn = _RK4_CACHE[n] = ns['rk']
    return fn


def _rk4(f, t, x, k1, h, mode):
    """One classical RK4 step of the (scalar-tuple) system ``f`` from ``(t, x)`` with
    ``k1 = f(t, x)``; returns ``(x_new, None)``."""
    hh = 0.5 * h
    x2 = tuple([a + hh * b for a, b in zip(x, k1)])
    k2 = f(t + hh, x2, mode)[0]
    x3 = tuple([a + hh * b for a, b in zip(x, k2)])
    k3 = f(t + hh, x3, mode)[0]
    x4 = tuple([a + h * b for a, b in zip(x, k3)])
    k4 = f(t + h, x4, mode)[0]
    h6 = h / 6.0
    return tuple([a + h6 * (b + 2.0 * (c + d) + e)
                  for a, b, c, d, e in zip(x, k1, k2, k3, k4)]), None


# ============================================================================================
# many robots


class BatchSimulator:
    """Advance N robots of the same kind at once (numpy-vectorised), e.g. a parameter sweep.

    ``BatchSimulator(configs, x0=None, t0=0.0, modes=None, max_step=None, event_tol=1e-10,
    spinner='free', motor='on')`` with ``configs`` a sequence of ``RobotConfig`` of one robot
    type (or of models).  ``x0``: ``(N, n)`` array (default: each robot's static equilibrium).
    """

    def __init__(self, configs: Sequence, x0=None, t0: float = 0.0, modes=None,
                 max_step: Optional[float] = None, event_tol: float = DEFAULT_EVENT_TOL,
                 **model_options):
        if len(configs) == 0:
            raise ValueError('BatchSimulator needs at least one robot')
        self.models = [make_model(c, **model_options) for c in configs]
        robots = {m.robot for m in self.models}
        if len(robots) != 1:
            raise ValueError(f'all robots of a batch must be of one type, got {sorted(robots)}')
        spin = {m.spinner for m in self.models}
        if len(spin) != 1:
            raise ValueError('all robots of a batch must use the same spinner option')
        m0 = self.models[0]
        self.model = m0
        self.N = len(self.models)
        self.n = m0.n
        self.p = stack_runtime([m.p for m in self.models])
        self._K = m0.kernel(VECTOR, self.p)
        if x0 is None:
            X = np.array([m.static_equilibrium() for m in self.models])
        else:
            X = np.array(x0, dtype=float).reshape(self.N, self.n)
            for i, m in enumerate(self.models):
                m.check_state(X[i])
        self._x = tuple(X[:, j].copy() for j in range(self.n))
        if modes is None:
            ms = [m.initial_mode(X[i]) for i, m in enumerate(self.models)]
        else:
            ms = list(modes)
        nm = len(m0.mode_fields)
        self._mode = tuple(np.array([float(mm[j]) for mm in ms]) for j in range(nm))
        self._t = float(t0)
        self.max_step = float(m0.default_max_step if max_step is None else max_step)
        self.event_tol = float(event_tol)
        self.events: List[Event] = []
        self.input_faults = np.zeros(self.N, dtype=int)
        self.pivot_lift_count = np.zeros(self.N, dtype=int)
        self.pivot_lift_time = np.zeros(self.N)
        self._duty = np.zeros(self.N)
        self._last_sw = np.full(self.N, np.nan)
        self._recent: List[List[float]] = [[] for _ in range(self.N)]
        self._h_stab = min(Simulator(m, X[i], mode=ms[i])._h_stab
                           for i, m in enumerate(self.models))

    @property
    def t(self) -> float:
        return self._t

    @property
    def x(self) -> np.ndarray:
        return np.stack(self._x, axis=1)

    @property
    def modes(self) -> List[str]:
        return [self.model.mode_name(tuple(c[i] for c in self._mode)) for i in range(self.N)]

    def mode_state(self, i: int) -> tuple:
        return tuple(float(c[i]) for c in self._mode)

    @property
    def duty(self) -> np.ndarray:
        return self._duty.copy()

    def energy(self) -> np.ndarray:
        X = self.x
        return np.array([m.energy(X[i]) for i, m in enumerate(self.models)])

    def ground_truth(self) -> Dict[str, np.ndarray]:
        """Per-robot observables (same keys as ``Simulator.ground_truth``), as arrays/lists."""
        X = self.x
        rows = [m.observables(X[i], self.mode_state(i), self._duty[i])
                for i, m in enumerate(self.models)]
        out: Dict[str, Any] = {}
        for k in rows[0]:
            vals = [r[k] for r in rows]
            out[k] = np.array(vals) if isinstance(vals[0], (int, float, bool)) else vals
        out['t'] = self._t
        out['input_faults'] = self.input_faults.copy()
        out['pivot_lift_count'] = self.pivot_lift_count.copy()
        out['pivot_lift_time'] = self.pivot_lift_time.copy()
        return out

    # ---- input ----------------------------------------------------------------------------
    def _input(self, u):
        N = self.N
        if callable(u):
            names = self.model.mode_names

            def ufun(t, x, mode):
                X = np.stack(x, axis=1)
                mn = names(mode, N)
                t_arr = np.broadcast_to(np.asarray(t, dtype=float), (N,))
                v, bad = sanitize_duty_array(u(t_arr, X, mn), N)
                self.input_faults += bad
                return v
            return ufun
        v, bad = sanitize_duty_array(u, N)
        self.input_faults += bad
        v = v.copy()
        return lambda t, x, mode: v

    # ---- stepping -------------------------------------------------------------------------
    def step(self, dt: float, u=0.0) -> None:
        dt = _check_dt(dt)
        if dt == 0.0:
            return
        ufun = self._input(u)
        h_max = self.max_step if not callable(u) else min(
            self.max_step, self._stability_step(u))
        if not callable(u):
            h_max = min(h_max, self._h_stab)
        K = self._K
        d = K.deriv

        def f(t, x, mode):
            v = ufun(t, x, mode)
            dx, g = d(t, x, mode, v)
            return dx, g, v
        x_prev, mode_prev = self._x, self._mode
        n_ev = len(self.events)
        try:
            with np.errstate(all='ignore'):
                self._integrate(self._t + dt, f, h_max)
        except SimulationError:
            self._x, self._mode = x_prev, mode_prev
            del self.events[n_ev:]
            raise
        if not all(np.all(np.isfinite(c)) for c in self._x):
            bad = np.where(~np.all(np.isfinite(np.stack(self._x, 1)), axis=1))[0]
            self._x, self._mode = x_prev, mode_prev
            del self.events[n_ev:]
            raise SimulationError(f'robots {bad.tolist()} became non-finite before '
                                  f't={self._t + dt:.6f} s; reduce max_step')
        self._t += dt

    def _stability_step(self, u):
        """Smallest ``2 / rho(J)`` over the robots (see ``Simulator._stability_step``)."""
        x0 = np.stack(self._x, 1)
        mode = self._mode
        d = self._K.deriv
        N, n = self.N, self.n
        t = np.full(N, self._t)
        mn = self.model.mode_names(mode, N)

        def F(X, uu):
            xs = tuple(X[:, j] for j in range(n))
            return np.stack(d(t, xs, mode, uu)[0], 1)

        def U(X):
            v = np.broadcast_to(np.asarray(u(t, X, mn), dtype=float), (N,))
            return np.where(np.isfinite(v), v, 0.0)
        u0 = U(x0)
        uc = np.clip(u0, -100.0, 100.0)
        f0 = F(x0, uc)
        B = (F(x0, uc + 1e-3) - f0) / 1e-3
        J = np.empty((N, n, n))
        for j in range(n):
            e = 1e-6 * np.maximum(1.0, np.abs(x0[:, j]))
            Xp = x0.copy()
            Xp[:, j] += e
            J[:, :, j] = (F(Xp, uc) - f0) / e[:, None] + B * ((U(Xp) - u0) / e)[:, None]
        rho = float(np.max(np.abs(np.linalg.eigvals(J)))) if np.all(np.isfinite(J)) else 0.0
        return 2.0 / rho if rho > 0.0 else math.inf

    def _integrate(self, t_end, f, h_max):
        model = self.model
        N = self.N
        xp = VECTOR
        t0 = self._t
        x = self._x
        mode = self._mode
        T = np.full(N, t0)
        f0, g0, v = f(T, x, mode)
        zero_time = np.zeros(N, dtype=int)
        while True:
            rem = t_end - t0
            if rem <= 1e-15 * max(1.0, abs(t_end)):
                break
            h = rem if rem <= h_max else (rem / math.ceil(rem / h_max) if rem < 2.0 * h_max
                                          else h_max)
            t_sub = t0 + h
            Ts = np.full(N, t0)          # each robot's current time inside this sub-step
            for _round in range(4 * MAX_ZERO_TIME_SWITCHES):
                # immediate switches (guards negative at the robot's current time)
                neg = [gi < 0.0 for gi in g0]
                anyneg = np.logical_or.reduce(neg)
                if anyneg.any():
                    x, mode = self._switch_neg(Ts, x, mode, v, g0, anyneg)
                    zero_time = np.where(anyneg, np.where(Ts == self._last_sw, zero_time + 1, 1),
                                         zero_time)
                    self._last_sw = np.where(anyneg, Ts, self._last_sw)
                    self._check_chatter(anyneg, Ts, zero_time)
                    f0, g0, v = f(Ts, x, mode)
                    continue
                r = t_sub - Ts           # per-robot remaining step (0 for robots done)
                active = r > 0.0
                x1 = _rk4_vec(f, Ts, x, f0, r, mode)
                f1, g1, v1 = f(np.full(N, t_sub), x1, mode)
                fired = [(gi < 0.0) & active for gi in g1]
                ev = np.logical_or.reduce(fired)
                if not ev.any():
                    self._account(mode, r)
                    x, f0, g0, v = x1, f1, g1, v1
                    break
                tau, xe, fe, ge, ve = self._locate(f, Ts, x, f0, g0, x1, f1, g1, r, mode,
                                                   fired, ev)
                self._account(mode, np.where(ev, tau, r))
                Ts = np.where(ev, Ts + tau, t_sub)
                # robots without an event are done with this sub-step at x1
                x = tuple(np.where(ev, a, b) for a, b in zip(xe, x1))
                crossed = [(gi <= 0.0) & fi for gi, fi in zip(ge, fired)]
                anyc = np.logical_or.reduce(crossed)
                crossed = [c | (fi & ev & ~anyc) for c, fi in zip(crossed, fired)]
                x, mode = self._switch(Ts, x, mode, np.where(ev, ve, v1), crossed)
                same = ev & (Ts == self._last_sw)
                zero_time = np.where(ev, np.where(same, zero_time + 1, 1), zero_time)
                self._last_sw = np.where(ev, Ts, self._last_sw)
                self._check_chatter(ev, Ts, zero_time)
                f0, g0, v = f(Ts, x, mode)
            else:
                raise SimulationError('too many event rounds in one step (chattering)')
            t0 = t_sub
        self._x = x
        self._mode = mode
        self._duty = np.asarray(v, dtype=float).copy()

    def _check_chatter(self, mask, T, zero_time):
        if zero_time.max() > MAX_ZERO_TIME_SWITCHES:
            r = int(np.argmax(zero_time))
            raise SimulationError(
                f'robot {r}: more than {MAX_ZERO_TIME_SWITCHES} mode switches at t={T[r]:.9f} s '
                f'without time advancing (chattering)')
        for r in np.where(mask)[0]:
            q = self._recent[r]
            q.append(float(T[r]))
            if len(q) > CHATTER_WINDOW_COUNT:
                q.pop(0)
                if q[-1] - q[0] < CHATTER_WINDOW:
                    raise SimulationError(
                        f'robot {r}: {CHATTER_WINDOW_COUNT} mode switches within '
                        f'{q[-1] - q[0]:.2e} s at t={T[r]:.9f} s (chattering)')

    def _account(self, mode, h):
        if len(mode) == 4:
            self.pivot_lift_time += np.where(mode[3] > 0.5, h, 0.0)

    def _switch_neg(self, T, x, mode, v, g, anyneg):
        """Switch robots with a negative guard: per robot the most negative one."""
        G = np.stack(g, 0)
        G = np.where(G < 0.0, G, np.inf)
        i = np.argmin(G, axis=0)
        fired = [anyneg & (i == j) for j in range(len(g))]
        return self._switch(T, x, mode, v, fired)

    def _switch(self, T, x, mode, v, fired):
        model = self.model
        n_before = [model.mode_name(tuple(c[r] for c in mode)) for r in np.where(
            np.logical_or.reduce(fired))[0]]
        # one guard per robot per call: the first fired in guard order
        taken = np.zeros(self.N, dtype=bool)
        one = []
        for fi in fired:
            one.append(fi & ~taken)
            taken |= fi
        fired = tuple(one)
        if model.robot == 'tapping':
            xs, mode2, kinds = model.transition(VECTOR, self.p, T, x, mode, v, fired, self._K)
        else:
            xs, mode2, kinds = model.transition(VECTOR, self.p, T, x, mode, v, fired)
        mode2 = tuple(np.asarray(c, dtype=float) for c in mode2)
        xs = tuple(np.asarray(c, dtype=float) for c in xs)
        rows = np.where(taken)[0]
        for k, r in enumerate(rows):
            for j, fi in enumerate(fired):
                if fi[r]:
                    kind = model.event_kinds[int(np.asarray(kinds[j])[r])]
                    self.events.append(Event(float(T[r]), kind, n_before[k], model.mode_name(
                        tuple(c[r] for c in mode2)), int(r)))
                    if kind == 'pivot_lift':
                        self.pivot_lift_count[r] += 1
        return xs, mode2

    def _locate(self, f, T, x0, f0, g0, x1, f1, g1, r, mode, fired, ev):
        """Vectorised ``Simulator._locate``: per robot with an event, the earliest crossing."""
        tol = self.event_tol
        N = self.N
        inf = np.inf
        ng = len(fired)

        def phi_of(g):
            out = np.where(fired[0], g[0], inf)
            for j in range(1, ng):
                out = np.minimum(out, np.where(fired[j], g[j], inf))
            return out

        rs = np.where(ev, r, 1.0)
        sg = getattr(self._K, 'state_guards', None)
        comps = getattr(self._K, 'state_guard_components', None) if sg is not None else None
        idx = range(len(x0)) if comps is None else comps

        def herm(tau):
            th = tau / rs
            a = th * th
            b = a * th
            h00 = 2 * b - 3 * a + 1.0
            h10 = (b - 2 * a + th) * rs
            h01 = -2 * b + 3 * a
            h11 = (b - a) * rs
            out = [None] * len(x0)
            for j in idx:
                out[j] = h00 * x0[j] + h10 * f0[j] + h01 * x1[j] + h11 * f1[j]
            return out

        def phi_h(tau):
            if sg is not None:
                return phi_of(sg(T + tau, herm(tau), mode))
            return phi_of(f(T + tau, herm(tau), mode)[1])

        lo = np.zeros(N)
        flo = np.where(ev, phi_of(g0), 1.0)
        hi = rs.copy()
        fhi = np.where(ev, phi_of(g1), -1.0)
        slope0 = (fhi - flo) / rs
        start0 = ev & (flo <= 0.0)
        if start0.any():
            found = ~start0
            closed = ~start0
            for frac in _SURFACE_SAMPLES:
                tj = rs * frac
                pj = phi_h(tj)
                shut = found & ~closed & (pj <= 0.0)
                hi = np.where(shut, tj, hi)
                fhi = np.where(shut, pj, fhi)
                closed |= shut
                take = ~found & (pj > 0.0)
                lo = np.where(take, tj, lo)
                flo = np.where(take, pj, flo)
                found |= take
        live = ev & (flo > 0.0)
        side = np.zeros(N, dtype=int)
        tol_v = np.maximum(tol, 1e-6 * rs)
        for _ in range(100):
            live &= (hi - lo) > tol_v
            if not live.any():
                break
            den = fhi - flo
            tn = np.where(live, hi - fhi * (hi - lo) / np.where(den != 0.0, den, -1.0), hi)
            bad = live & ~((lo < tn) & (tn < hi))
            tn = np.where(bad, 0.5 * (lo + hi), tn)
            pn = phi_h(tn)
            down = live & (pn <= 0.0)
            up = live & ~(pn <= 0.0)
            flo = np.where(down & (side == -1), 0.5 * flo, flo)
            fhi = np.where(up & (side == 1), 0.5 * fhi, fhi)
            hi = np.where(down, tn, hi)
            fhi = np.where(down, pn, fhi)
            lo = np.where(up, tn, lo)
            flo = np.where(up, pn, flo)
            side = np.where(down, -1, np.where(up, 1, side))
        tau = np.where(ev & (flo > 0.0), hi, 0.0)
        tau = np.where(ev, tau, r)
        width = hi - lo
        slope = np.where((width > 0.0) & (fhi < flo),
                         (fhi - flo) / np.where(width > 0.0, width, 1.0), slope0)
        step = np.maximum(tol_v, 1e-14 * max(1.0, float(np.max(np.abs(T)))))
        need = np.ones(N, dtype=bool)
        xe = fe = ge = ve = None
        for _ in range(60):
            xt = _rk4_vec(f, T, x0, f0, tau, mode)
            ft, gt, vt = f(T + tau, xt, mode)
            if xe is None:
                xe, fe, ge, ve = xt, ft, gt, vt
            else:
                xe = tuple(np.where(need, a, b) for a, b in zip(xt, xe))
                fe = tuple(np.where(need, a, b) for a, b in zip(ft, fe))
                ge = tuple(np.where(need, a, b) for a, b in zip(gt, ge))
                ve = np.where(need, vt, ve)
            pe = phi_of(ge)
            ok = ~ev | (pe <= 0.0) | (tau >= rs)
            need = need & ~ok
            if not need.any():
                break
            jump = np.where(slope < 0.0, 1.5 * pe / np.where(slope < 0.0, -slope, 1.0), step)
            tau = np.where(need, np.minimum(rs, tau + np.maximum(jump, step)), tau)
            step = step * 4.0
        return tau, xe, fe, ge, ve


def _rk4_vec(f, T, x, k1, h, mode):
    """RK4 with a per-robot step ``h`` (array; 0 leaves a robot unchanged)."""
    hh = 0.5 * h
    x2 = tuple(a + hh * b for a, b in zip(x, k1))
    k2 = f(T + hh, x2, mode)[0]
    x3 = tuple(a + hh * b for a, b in zip(x, k2))
    k3 = f(T + hh, x3, mode)[0]
    x4 = tuple(a + h * b for a, b in zip(x, k3))
    k4 = f(T + h, x4, mode)[0]
    h6 = h / 6.0
    return tuple(a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4))
