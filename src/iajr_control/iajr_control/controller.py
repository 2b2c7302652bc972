"""The sampled-data controller: one object the control node wraps (and the studies drive).

    ctl = Controller(cfg, ControllerSettings(mode='control', omega_d=25.7, lam=5.0),
                     identification=load_identification('spinner.yaml'))
    duty, state = ctl.update(SensorSample(t, theta_hat, index_seen, ir_range, contact))

``update`` takes exactly what the node gets from its topics -- the unwrapped encoder angle
``theta_hat`` [rad] (``iajr_msgs/EncoderReading.angle``) and its ``index_seen`` flag, the IR
range [m] (``sensor_msgs/Range.range``), the contact switch (``iajr_msgs/ContactState``) and the
sample time [s] -- and returns the PWM duty [%] (``iajr_msgs/PwmCommand.duty``) and a
``ControllerStatus`` whose fields are those of ``iajr_msgs/ControllerState``.

Per sample:

1. sensors: speed by backward difference of ``theta_hat`` (restarted after a gap longer than
   ``max_sample_gap``, a non-increasing time stamp or an encoder re-reference, when
   ``index_seen`` turns true); ``sensors_ok`` is false (and the duty 0 %) until two good samples
   are in, or when the angle or time is not finite;
2. law (``laws.py``): ``u = a2^ w^ + a3^ sin(theta_ff) + a4^ cos(theta_ff) + lambda (omega_d - w^)
   + (1 - S_c) sp``.  ``theta_ff = theta_hat + w^ (latency + h/2)`` is the mean angle over the
   interval in which this command will be applied (``feedforward_phase='midpoint'``; with
   ``'sample'`` the feed-forward lags and the identified ``a3, a4`` absorb the lag);
3. mode ``identify``: the estimates adapt (``identification.py``: gradient law with the Lemma-1
   sign, or RLS), no compensator; the gradient law freezes while the command saturates
   (anti-windup: the plant did not get ``u``) and ``a3, a4`` freeze until the encoder's index has
   been seen (before it ``theta_hat`` has an arbitrary origin);
4. mode ``control``: estimates fixed; the robot's spring compensator (``compensators.py``) while
   the contact switch is open;
5. the duty is clipped to +/-100 % (``saturated`` reports it); anything non-finite gives 0 %.
   Mode ``idle``, ``enabled=False`` or bad sensors give 0 %.

Gain check: ``lam`` is refused (``sampled.GainError``, message with the bound) beyond the
stability bound of the sampled speed loop at ``rate_hz`` with the given ``latency`` (default one
period: the command of sample ``k`` may take effect up to one period later, as over ROS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Dict, NamedTuple, Optional, Tuple

import numpy as np

from iajr_sim.params import RobotConfig

from . import laws
from .compensators import COMPENSATORS, make_compensator
from .energy import EnergyEstimator, HeldRate
from .identification import (ADAPTATION_LAWS, GradientEstimator, Identification,
                             RLSEstimator)
from .plant import spinner_plant
from .sampled import GainError, SampledBound, check_gain, sampled_bound

__all__ = ['MODES', 'MODE_CODES', 'ESTIMATORS', 'SensorSample', 'ControllerSettings',
           'ControllerStatus', 'ControlOutput', 'Controller', 'GainError']

MODES = ('idle', 'identify', 'control')
MODE_CODES = {'idle': 0, 'identify': 1, 'control': 2}    # iajr_msgs/ControllerState MODE_*
ESTIMATORS = ('gradient', 'rls')


@dataclass(frozen=True)
class SensorSample:
    """One sample of the robot's sensors, in SI units."""

    t: float                        # [s] sample time
    theta_hat: float                # [rad] unwrapped encoder angle (EncoderReading.angle)
    index_seen: bool = True         # EncoderReading.index_seen
    ir_range: float = math.nan      # [m] IR range (sensor_msgs/Range.range); NaN if none
    contact: bool = False           # ContactState.in_contact

    @classmethod
    def coerce(cls, reading, t: Optional[float] = None) -> 'SensorSample':
        """From a ``SensorSample``, an ``iajr_sim.sensor_frame.SensorReading`` or any object with
        ``theta_hat`` (or ``angle``), ``index_seen``, ``ir_range`` (or ``ir_distance``),
        ``contact`` (or ``in_contact``) and ``t`` attributes."""
        if isinstance(reading, cls) and t is None:
            return reading
        g = lambda *names, default=None: next(            # noqa: E731
            (getattr(reading, n) for n in names if hasattr(reading, n)), default)
        tt = g('t') if t is None else t
        return cls(t=_f(tt), theta_hat=_f(g('theta_hat', 'angle')),
                   index_seen=bool(g('index_seen', default=True)),
                   ir_range=_f(g('ir_range', 'ir_distance', default=math.nan)),
                   contact=bool(g('contact', 'in_contact', default=False)))


def _f(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


@dataclass(frozen=True)
class ControllerSettings:
    """Settings of ``Controller`` (all SI / thesis units)."""

    mode: str = 'idle'               # idle | identify | control
    omega_d: float = 5.0             # [rad/s] desired spinner speed
    lam: float = 1.0                 # [%/(rad/s)] velocity gain lambda (eqs 3.9, 3.16)
    rate_hz: float = 100.0           # [Hz] control rate (the sensor frame rate)
    latency: Optional[float] = None  # [s] sample-to-actuation delay; None = one period
    estimator: str = 'gradient'      # gradient (thesis 3.2) | rls (faster, beyond the thesis)
    gamma1: float = 0.02             # adaptation gain of a2 (thesis 4.1)
    gamma2: float = 0.2              # adaptation gain of a3, a4 (thesis 4.1)
    adaptation_law: str = 'lemma1'   # lemma1 (converges) | printed (eq 3.14, diverges)
    phi0: Tuple[float, float, float] = (0.0, 0.0, 0.0)   # initial (a2^, a3^, a4^)
    rls_memory: float = 10.0         # [s] RLS forgetting time constant
    rls_filter: float = 0.05         # [s] RLS regressor low-pass time constant
    compensator: str = 'consistent'  # none | consistent | printed | printed_sign
    feedforward_phase: str = 'midpoint'   # midpoint | sample
    max_sample_gap: float = 0.05     # [s] longer gaps restart the speed estimate
    energy_form: str = 'model'       # model | thesis (energy.py)
    check_gain: bool = True          # False: accept any lambda (studies of instability only)

    def validate(self) -> 'ControllerSettings':
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got "
                             f"{self.estimator!r}")
        if self.adaptation_law not in ADAPTATION_LAWS:
            raise ValueError(f"adaptation_law must be one of {', '.join(ADAPTATION_LAWS)}, "
                             f"got {self.adaptation_law!r}")
        if self.compensator not in COMPENSATORS:
            raise ValueError(f"compensator must be one of {', '.join(COMPENSATORS)}, got "
                             f"{self.compensator!r}")
        if self.feedforward_phase not in ('midpoint', 'sample'):
            raise ValueError(f"feedforward_phase must be midpoint or sample, got "
                             f"{self.feedforward_phase!r}")
        for name in ('omega_d', 'rate_hz', 'gamma1', 'gamma2', 'max_sample_gap', 'rls_memory',
                     'rls_filter'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f'{name} must be a finite number, got {v!r}')
        if self.rate_hz <= 0.0:
            raise ValueError(f'rate_hz must be > 0, got {self.rate_hz!r}')
        if self.latency is not None and not (0.0 <= self.latency <= 1.0 / self.rate_hz):
            raise ValueError(f'latency must be in [0, 1/rate_hz = {1.0 / self.rate_hz:g}] s, '
                             f'got {self.latency!r}')
        if len(tuple(self.phi0)) != 3 or not all(math.isfinite(float(v)) for v in self.phi0):
            raise ValueError(f'phi0 must be three finite numbers (a2, a3, a4), got {self.phi0!r}')
        return self

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def latency_s(self) -> float:
        return self.period if self.latency is None else float(self.latency)


@dataclass
class ControllerStatus:
    """The fields of ``iajr_msgs/ControllerState`` (same names, same units) plus extras."""

    mode: int = 0
    enabled: bool = False
    sensors_ok: bool = False
    omega_d: float = 0.0
    tracking_error: float = 0.0
    gain: float = 0.0
    spinner_velocity: float = 0.0
    a2: float = 0.0
    a3: float = 0.0
    a4: float = 0.0
    u_feedforward: float = 0.0
    u_feedback: float = 0.0
    u_spring_compensator: float = 0.0
    u_unsaturated: float = 0.0
    duty: float = 0.0
    saturated: bool = False
    mechanical_energy: float = 0.0
    in_contact: bool = False
    # extras (not in the message)
    t: float = 0.0
    mode_name: str = 'idle'
    ir_ok: bool = False
    message: str = ''

    MSG_FIELDS = ('mode', 'enabled', 'sensors_ok', 'omega_d', 'tracking_error', 'gain',
                  'spinner_velocity', 'a2', 'a3', 'a4', 'u_feedforward', 'u_feedback',
                  'u_spring_compensator', 'u_unsaturated', 'duty', 'saturated',
                  'mechanical_energy', 'in_contact')

    def msg_fields(self) -> Dict[str, Any]:
        """Exactly the ``ControllerState`` fields (for ``msg.<name> = value``); non-finite
        floats are reported as NaN-free zeros except ``mechanical_energy`` (NaN = unknown)."""
        d = {k: getattr(self, k) for k in self.MSG_FIELDS}
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v) and k != 'mechanical_energy':
                d[k] = 0.0
        return d


class ControlOutput(NamedTuple):
    duty: float
    state: ControllerStatus


class Controller:
    """Sampled-data spinner controller (identification and FL + spring compensator)."""

    def __init__(self, cfg: RobotConfig, settings: ControllerSettings = ControllerSettings(),
                 identification: Optional[Identification] = None):
        if not isinstance(cfg, RobotConfig):
            raise TypeError(f'cfg must be an iajr_sim RobotConfig, got {type(cfg).__name__}')
        self.cfg = cfg
        self.plant = spinner_plant(cfg)
        self._settings = settings.validate()
        self.bound: SampledBound = sampled_bound(cfg, settings.rate_hz, settings.latency_s)
        if settings.check_gain:
            check_gain(settings.lam, self.bound)
        self.compensator = make_compensator(cfg, settings.compensator)
        self.energy_estimator = EnergyEstimator(cfg, settings.energy_form)
        ir = cfg.sensors.ir
        self._ir_offset = ir.mount_dz if cfg.robot == 'basketball' else 0.0
        self._ir_limits = (ir.min_range, ir.max_range)
        self._ir_rate = HeldRate(stale=2.5 / ir.refresh_hz)
        phi = settings.phi0
        if identification is not None:
            phi = (identification.a2, identification.a3, identification.a4)
        self._phi0 = tuple(float(v) for v in phi)
        self.reset()

    # ---- settings -------------------------------------------------------------------------
    @property
    def settings(self) -> ControllerSettings:
        return self._settings

    def configure(self, **changes) -> None:
        """Change settings (e.g. ``mode``, ``omega_d``, ``lam``, ``compensator``); a gain beyond
        the bound raises ``GainError`` and leaves the controller unchanged."""
        new = replace(self._settings, **changes).validate()
        bound = self.bound
        if (new.rate_hz, new.latency_s) != (self._settings.rate_hz, self._settings.latency_s):
            bound = sampled_bound(self.cfg, new.rate_hz, new.latency_s)
        if new.check_gain:
            check_gain(new.lam, bound)
        estimator_changed = (new.estimator != self._settings.estimator
                             or new.adaptation_law != self._settings.adaptation_law
                             or new.gamma1 != self._settings.gamma1
                             or new.gamma2 != self._settings.gamma2)
        self._settings, self.bound = new, bound
        if new.compensator != self.compensator_variant:
            self.compensator = make_compensator(self.cfg, new.compensator)
        if estimator_changed:
            self._make_estimator(self.phi)

    def set_mode(self, mode: str) -> None:
        self.configure(mode=mode)

    def set_gain(self, lam: float) -> None:
        self.configure(lam=float(lam))

    @property
    def compensator_variant(self) -> str:
        return getattr(self.compensator, 'variant', 'none') if self.compensator else 'none'

    # ---- estimates ------------------------------------------------------------------------
    def _make_estimator(self, phi):
        s = self._settings
        if s.estimator == 'gradient':
            self.estimator = GradientEstimator(s.gamma1, s.gamma2, phi, s.adaptation_law)
        else:
            self.estimator = RLSEstimator(phi, memory=s.rls_memory, filter_tc=s.rls_filter)

    @property
    def phi(self) -> np.ndarray:
        """Current estimates ``(a2^, a3^, a4^)``."""
        return np.array(self.estimator.phi, dtype=float)

    def load_identification(self, ident: Identification) -> None:
        self._phi0 = (float(ident.a2), float(ident.a3), float(ident.a4))
        self._make_estimator(self._phi0)

    def identification(self, **conditions) -> Identification:
        """The current estimates as an ``Identification`` (for saving)."""
        s = self._settings
        a2, a3, a4 = (float(v) for v in self.phi)
        cond = dict(omega_d=s.omega_d, lam=s.lam, rate_hz=s.rate_hz, estimator=s.estimator,
                    gamma1=s.gamma1, gamma2=s.gamma2, V_b=self.cfg.motor.V_b,
                    duration=self._t_last - self._t_first if self._t_first is not None else 0.0,
                    form='sampled')
        cond.update(conditions)
        a1 = self.estimator.a1 if isinstance(self.estimator, RLSEstimator) else None
        return Identification(a2=a2, a3=a3, a4=a4, a1=a1, robot=self.cfg.robot,
                              estimator=s.estimator, conditions=cond)

    # ---- run ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the sensor history and go back to the initial (or loaded) estimates."""
        self._make_estimator(self._phi0)
        self._t_prev: Optional[float] = None
        self._th_prev = 0.0
        self._idx_prev: Optional[bool] = None
        self._w = 0.0
        self._n_good = 0
        self._u_hist = [0.0, 0.0]      # commands of the last two samples (latest last)
        self._t_first: Optional[float] = None
        self._t_last = 0.0
        self._ir_rate.reset()
        self.n_saturated = 0
        self.n_updates = 0
        self._last_saturated = False

    def _applied_over_last_interval(self) -> float:
        """Duty the motor saw (on average) over the interval that just ended."""
        frac = self._settings.latency_s / self._settings.period
        return frac * self._u_hist[-2] + (1.0 - frac) * self._u_hist[-1]

    def update(self, reading, t: Optional[float] = None, enabled: bool = True) -> ControlOutput:
        """Process one sensor sample; returns ``(duty [%], ControllerStatus)``."""
        s = self._settings
        smp = SensorSample.coerce(reading, t)
        st = ControllerStatus(mode=MODE_CODES[s.mode], mode_name=s.mode, enabled=bool(enabled),
                              omega_d=float(s.omega_d), gain=float(s.lam), t=smp.t,
                              in_contact=bool(smp.contact))
        a2, a3, a4 = (float(v) for v in self.phi)
        st.a2, st.a3, st.a4 = a2, a3, a4
        self.n_updates += 1

        # 1. sensors -> speed
        ok_in = math.isfinite(smp.t) and math.isfinite(smp.theta_hat)
        restart = (not ok_in or self._t_prev is None or smp.t <= self._t_prev
                   or smp.t - self._t_prev > s.max_sample_gap)
        reref = (self._idx_prev is not None and bool(smp.index_seen) != self._idx_prev)
        th_prev, t_prev = self._th_prev, self._t_prev
        if ok_in and not restart and not reref:
            self._w = (smp.theta_hat - th_prev) / (smp.t - t_prev)
            self._n_good += 1
        elif ok_in and reref and not restart:
            pass                           # encoder re-referenced: keep the last speed
        else:
            self._n_good = 0
            if isinstance(self.estimator, RLSEstimator):
                self.estimator.reset_history()
        if ok_in:
            self._th_prev, self._t_prev, self._idx_prev = smp.theta_hat, smp.t, bool(
                smp.index_seen)
            if self._t_first is None:
                self._t_first = smp.t
            self._t_last = smp.t
        sensors_ok = ok_in and self._n_good >= 1 and math.isfinite(self._w)
        w = self._w if sensors_ok else 0.0
        st.sensors_ok = bool(sensors_ok)
        st.spinner_velocity = float(w)
        st.tracking_error = float(w - s.omega_d)

        # IR: body height (basketball) / spring length (tapping)
        ir = self._ir_saturated(smp.ir_range) - self._ir_offset
        st.ir_ok = bool(math.isfinite(ir))
        vy = self._ir_rate.update(smp.t, ir) if st.ir_ok else 0.0
        theta = smp.theta_hat + math.atan2(a4, a3) if (a3 or a4) else smp.theta_hat + \
            self.cfg.spinner.delta_theta
        st.mechanical_energy = float(self.energy_estimator.energy(theta, w, ir, vy)) \
            if sensors_ok else math.nan

        if s.mode == 'idle' or not enabled or not sensors_ok:
            st.message = ('idle' if s.mode == 'idle' else
                          'disabled' if not enabled else 'waiting for sensor data')
            return self._finish(st, 0.0, 0.0, 0.0, 0.0)

        # 2. identification update (uses the interval that just ended)
        if s.mode == 'identify':
            e = w - s.omega_d
            if isinstance(self.estimator, GradientEstimator):
                if self._last_saturated:
                    pass                   # anti-windup: the plant did not get u
                else:
                    self.estimator.update(e, w, smp.theta_hat, smp.t - t_prev,
                                          adapt_gravity=bool(smp.index_seen))
            elif not reref:
                self.estimator.update(self._applied_over_last_interval(), th_prev,
                                      smp.theta_hat, w, smp.t - t_prev)
            a2, a3, a4 = (float(v) for v in self.phi)
            st.a2, st.a3, st.a4 = a2, a3, a4

        # 3. law
        th_ff = smp.theta_hat
        if s.feedforward_phase == 'midpoint':
            th_ff = smp.theta_hat + w * (s.latency_s + 0.5 * s.period)
        u_ff = float(laws.feedforward(a2, a3, a4, th_ff, w))
        u_fb = float(laws.feedback(s.lam, s.omega_d, w))
        u_sp = 0.0
        if s.mode == 'control' and self.compensator is not None and self.compensator.variant \
                != 'none' and not smp.contact:
            if st.ir_ok:
                th_sp = th_ff + math.atan2(a4, a3)
                u_sp = float(self.compensator(th_sp, ir, False))
            else:
                st.message = 'IR range not available: spring compensator off'
        return self._finish(st, u_ff, u_fb, u_sp, u_ff + u_fb + u_sp)

    def _ir_saturated(self, r: float) -> float:
        """[m] the IR range as the sensor saturates it: REP 117's -inf / +inf (below / above
        the range, what the nodes receive in ``sensor_msgs/Range``) become the range limits,
        and a decoded distance just outside them (``SensorReading.ir_distance``, what the
        ROS-free sampled loop feeds) is clipped to them, so both see the same number. NaN (no
        reading) stays NaN: the compensator is then off."""
        lo, hi = self._ir_limits
        if math.isnan(r):
            return r
        return min(max(r, lo), hi)

    def _finish(self, st: ControllerStatus, u_ff, u_fb, u_sp, u) -> ControlOutput:
        duty, sat = laws.saturate(u)
        if not all(math.isfinite(v) for v in (u_ff, u_fb, u_sp, u)):
            st.message = 'non-finite command refused: 0 %'
            duty, sat = 0.0, True
        st.u_feedforward, st.u_feedback, st.u_spring_compensator = (
            _finite(u_ff), _finite(u_fb), _finite(u_sp))
        st.u_unsaturated = _finite(u)
        st.duty = duty
        st.saturated = bool(sat)
        if sat:
            self.n_saturated += 1
        self._last_saturated = bool(sat)
        self._u_hist = [self._u_hist[-1], duty]
        return ControlOutput(duty, st)


def _finite(v: float) -> float:
    return float(v) if math.isfinite(v) else 0.0

