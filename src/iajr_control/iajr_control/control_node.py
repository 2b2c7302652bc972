"""``control_node``: the spinner controller on ROS 2 (a thin shell around ``Controller``).

    ros2 run iajr_control control_node --ros-args --params-file config/basketball.yaml

Runs once per sensor frame: on every ``iajr/encoder`` message (the message that closes a frame)
it takes the latest ``iajr/ir_range`` and ``iajr/contact`` (if not older than 2.5 periods),
asks the RC teleop (``teleop.RcTeleop``) whether and how to drive, calls
``Controller.update`` and publishes ``iajr/pwm_cmd`` -- stamped with the encoder message's stamp,
so a lock-stepped simulator (and a latency measurement) knows which frame it answers -- and
``iajr/controller_state`` (built only while someone subscribes).  The duty is always finite and within +/-100 % (the core guarantees
it); it is 0 % in mode ``idle``, while the RC dead-man is not held (``rc.required``), when the
sensors go stale (no encoder message for ``sensor_timeout`` on the node's clock: 0 % is
published at ~10 Hz until data returns) and on shutdown (``safe_stop``).

Modes (``control_node.mode`` parameter, or the ``~/set_mode`` service, iajr_msgs/srv/SetMode):

* ``idle``: 0 %;
* ``identify``: the off-line identification of thesis 3.2 at ``identify.omega_d`` /
  ``identify.lambda`` with the ``estimator`` (``gradient``: the thesis's adaptation law with the
  Lemma-1 sign, gains ``gamma1``/``gamma2``; ``rls``: the faster recursive least squares),
  starting from ``initial_estimates`` [a2, a3, a4] each time the mode is entered; run it with
  the frame clamped (sim: ``sim_node.clamp_frame``).  ``~/save_identification``
  (iajr_msgs/srv/SaveIdentification) writes the estimates to YAML (atomically) and points
  ``identification_file`` at it;
* ``control``: feedback linearization + spring compensator (``compensator``) at ``omega_d`` /
  ``lambda`` with the estimates loaded from ``identification_file`` when the mode is entered
  (the switch is refused if the file cannot be loaded; empty: keep the current estimates).

Every ``control_node.*`` parameter is checked at start (a bad one stops the node with one line
naming it) and, for the run-time ones, in the on-set-parameters callback: a refused change gives
a reason naming the parameter, e.g. ``lambda`` beyond the sampled-data stability bound of the
speed loop at ``rate_hz`` with ``latency`` (``iajr_control.sampled``; the message states the
bound), a speed beyond the spinner's no-load speed, an RC range outside those limits.
``/diagnostics`` at 1 Hz (wall time).  See README "Running the nodes" for the parameter table.
"""

from __future__ import annotations

import collections
import datetime
import math
import sys
import time
from dataclasses import asdict
from typing import Any, Dict, List, Optional, Tuple

from iajr_sim.params import ParameterError
from iajr_sim.ros_interface import (TOPIC_CONTACT, TOPIC_CONTROLLER_STATE, TOPIC_DIAGNOSTICS,
                                    TOPIC_ENCODER, TOPIC_IR_RANGE, TOPIC_PWM_CMD, TOPIC_RC,
                                    command_qos, declare_and_get, declare_robot_config,
                                    diagnostic_status, make_executor, run_node, sensor_qos,
                                    state_qos)

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from .compensators import COMPENSATORS
from .controller import (ESTIMATORS, MODE_CODES, MODES, Controller, ControllerSettings,
                         ControllerStatus, SensorSample)
from .identification import (ADAPTATION_LAWS, Identification, load_identification,
                             save_identification)
from .sampled import GainError, check_gain, sampled_bound
from .teleop import RcTeleop, TeleopConfig, TeleopConfigError

__all__ = ['ControlNode', 'main', 'PREFIX', 'PARAMETERS']

PREFIX = 'control_node.'
FRESH_PERIODS = 2.5          # IR / contact older than this many periods are not used

# name, type, default, description, read_only
PARAMETERS: List[Tuple[str, str, Any, str, bool]] = [
    ('mode', 'string', 'idle', 'idle | identify | control', False),
    ('rate_hz', 'double', 100.0, '[Hz] sensor frame rate the loop runs at (stability bound)',
     True),
    ('latency', 'double', 0.002,
     '[s] sensor-to-actuation delay assumed by the bound and the feed-forward phase', True),
    ('omega_d', 'double', 25.7, '[rad/s] desired spinner speed (control)', False),
    ('lambda', 'double', 5.0, '[%/(rad/s)] velocity gain lambda (control, eq 3.16)', False),
    ('compensator', 'string', 'consistent', 'spring compensator: ' + ' | '.join(COMPENSATORS),
     False),
    ('feedforward_phase', 'string', 'midpoint', 'midpoint | sample', False),
    ('identify.omega_d', 'double', 5.0, '[rad/s] desired speed during identification', False),
    ('identify.lambda', 'double', 5.0, '[%/(rad/s)] gain during identification', False),
    ('estimator', 'string', 'rls', 'identification estimator: ' + ' | '.join(ESTIMATORS),
     False),
    ('adaptation_law', 'string', 'lemma1', 'gradient law sign: ' + ' | '.join(ADAPTATION_LAWS),
     False),
    ('gamma1', 'double', 0.02, 'gradient adaptation gain of a2 (thesis 4.1)', False),
    ('gamma2', 'double', 0.2, 'gradient adaptation gain of a3, a4 (thesis 4.1)', False),
    ('rls_memory', 'double', 10.0, '[s] RLS forgetting time constant', False),
    ('rls_filter', 'double', 0.05, '[s] RLS regressor low-pass time constant', False),
    ('initial_estimates', 'double_array', [0.0, 0.0, 0.0],
     'initial estimates [a2, a3, a4] when identification starts', False),
    ('identification_file', 'string', '',
     'YAML the control mode loads and ~/save_identification writes ("" = none)', False),
    ('sensor_timeout', 'double', 0.05, '[s] no encoder message for this long: 0 %', False),
    ('rc.required', 'bool', True, 'drive only while the RC dead-man is held', False),
    ('rc.enable_button', 'integer', 0, 'Joy.buttons index of the dead-man', False),
    ('rc.speed_axis', 'integer', 0, 'Joy.axes index -> omega_d (-1: not mapped)', False),
    ('rc.gain_axis', 'integer', 1, 'Joy.axes index -> lambda (-1: not mapped)', False),
    ('rc.omega_d_min', 'double', 0.0, '[rad/s] speed at axis -1', False),
    ('rc.omega_d_max', 'double', 30.0, '[rad/s] speed at axis +1', False),
    ('rc.lambda_min', 'double', 0.5, '[%/(rad/s)] gain at axis -1', False),
    ('rc.lambda_max', 'double', 5.0, '[%/(rad/s)] gain at axis +1', False),
    ('rc.timeout', 'double', 0.25, '[s] RC loss after this long without a valid Joy', False),
    ('rc.spin_down_time', 'double', 0.5, '[s] ramp of omega_d to 0 on release / loss', False),
    ('rc.rearm_after_loss', 'bool', True, 'after an RC loss, release the dead-man once', False),
]
_CHOICES = {'mode': MODES, 'compensator': COMPENSATORS, 'estimator': ESTIMATORS,
            'adaptation_law': ADAPTATION_LAWS, 'feedforward_phase': ('midpoint', 'sample')}


class _Invalid(Exception):
    def __init__(self, name: str, message: str):
        super().__init__(message)
        self.name = name


def _fail(name: str, msg: str):
    raise _Invalid(name, f"parameter '{PREFIX}{name}': {msg}")


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _percentiles(values, qs=(50.0, 99.0)):
    if not values:
        return [math.nan for _ in qs]
    import numpy as np
    return [float(v) for v in np.percentile(np.asarray(values, dtype=float), qs)]


class ControlNode(Node):
    """The control node (see the module docstring).  ``ControlNode(**node_kwargs)`` passes
    ``context``, ``cli_args``, ``parameter_overrides`` ... to ``rclpy.node.Node``."""

    def __init__(self, node_name: str = 'control_node', **kwargs):
        super().__init__(node_name, **kwargs)
        from diagnostic_msgs.msg import DiagnosticArray
        from iajr_msgs.msg import (ContactState, ControllerState, EncoderReading,
                                   PwmCommand)
        from iajr_msgs.srv import SaveIdentification, SetMode
        from rcl_interfaces.msg import SetParametersResult
        from sensor_msgs.msg import Joy, Range

        self._PwmCommand, self._ControllerState = PwmCommand, ControllerState
        self._DiagnosticArray = DiagnosticArray
        self._SetParametersResult = SetParametersResult

        self.cfg = declare_robot_config(self)
        self._p = self._declare_parameters()
        try:
            self._check_timing(self._p)
            self.bound = sampled_bound(self.cfg, self._p['rate_hz'], self._p['latency'])
            settings, tcfg, ident = self._validate(self._p, None)
        except _Invalid as exc:
            raise ParameterError(str(exc), PREFIX + exc.name) from None
        self.controller = Controller(self.cfg, settings)
        self.teleop = RcTeleop(tcfg)
        self.ident_file_loaded: Optional[str] = None
        if settings.mode == 'identify':
            self._start_identification()
        elif ident is not None:
            self.controller.load_identification(ident)
            self.ident_file_loaded = self._p['identification_file']
            self._check_ident_robot(ident, self.ident_file_loaded)
        elif settings.mode == 'control':
            self.get_logger().warning(
                'control without identification_file: using initial_estimates '
                f'{self._p["initial_estimates"]}')

        # subscriptions: IR and contact before the encoder (processed first when both wait)
        self._ir_sub = self.create_subscription(Range, TOPIC_IR_RANGE, self._on_ir, sensor_qos())
        self._contact_sub = self.create_subscription(ContactState, TOPIC_CONTACT,
                                                     self._on_contact, sensor_qos())
        self._enc_sub = self.create_subscription(EncoderReading, TOPIC_ENCODER,
                                                 self._on_encoder, sensor_qos())
        self._rc_sub = self.create_subscription(Joy, TOPIC_RC, self._on_joy, sensor_qos())
        self._pwm_pub = self.create_publisher(PwmCommand, TOPIC_PWM_CMD, command_qos())
        self._state_pub = self.create_publisher(ControllerState, TOPIC_CONTROLLER_STATE,
                                                state_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, state_qos())
        self._mode_srv = self.create_service(SetMode, '~/set_mode', self._on_set_mode)
        self._save_srv = self.create_service(SaveIdentification, '~/save_identification',
                                             self._on_save)

        # latest IR / contact: (stamp [s], value)
        self._ir: Optional[Tuple[float, float]] = None
        self._contact: Optional[Tuple[float, bool]] = None
        self._last_enc_recv: Optional[float] = None     # node clock [s]
        self._stale = True
        self._stale_pub_t = -math.inf
        self.n_frames = 0
        self.n_stale_events = 0
        self.n_identify_frames = 0
        self._compute = collections.deque(maxlen=2000)   # [s] encoder callback -> publish
        self._stamps = collections.deque(maxlen=200)     # encoder stamps (measured rate)
        self._last_status = None
        self._last_tele = None
        self._stopped = False

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = min(self._p['sensor_timeout'] / 2.0, 0.05)
        self._stale_timer = self.create_timer(period, self._check_stale)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        rc = (f'RC dead-man required (Joy buttons[{tcfg.enable_button}])' if tcfg.required
              else 'RC not required')
        self.get_logger().info(
            f'{self.cfg.robot}: mode {settings.mode}, {self._p["rate_hz"]:g} Hz, lambda bound '
            f'{self.bound.bound:.4g} %/(rad/s) (latency {self._p["latency"] * 1e3:g} ms), {rc}')

    # ================================================================ parameters
    def _declare_parameters(self) -> Dict[str, Any]:
        from rcl_interfaces.msg import ParameterDescriptor, ParameterType
        from rclpy.exceptions import InvalidParameterTypeException
        p: Dict[str, Any] = {}
        for name, ptype, default, desc, ro in PARAMETERS:
            if ptype == 'double_array':
                d = ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                        description=desc, read_only=ro)
                try:
                    self.declare_parameter(PREFIX + name, list(default), d)
                except InvalidParameterTypeException as exc:
                    raise ParameterError(
                        f"parameter '{PREFIX}{name}': expected a list of floats (write "
                        f"[0.0, 0.0, 0.0]): {exc}", PREFIX + name) from None
                p[name] = [float(v) for v in self.get_parameter(PREFIX + name).value]
            else:
                p[name] = declare_and_get(self, PREFIX + name, ptype, default, desc,
                                          read_only=ro)
        return p

    def _settings(self, p: Dict[str, Any], mode: Optional[str] = None) -> ControllerSettings:
        mode = p['mode'] if mode is None else mode
        ident = mode == 'identify'
        return ControllerSettings(
            mode=mode, omega_d=p['identify.omega_d'] if ident else p['omega_d'],
            lam=p['identify.lambda'] if ident else p['lambda'], rate_hz=p['rate_hz'],
            latency=p['latency'], estimator=p['estimator'], gamma1=p['gamma1'],
            gamma2=p['gamma2'], adaptation_law=p['adaptation_law'],
            phi0=tuple(p['initial_estimates']), rls_memory=p['rls_memory'],
            rls_filter=p['rls_filter'], compensator=p['compensator'],
            feedforward_phase=p['feedforward_phase'])

    @staticmethod
    def _teleop_config(p: Dict[str, Any]) -> TeleopConfig:
        return TeleopConfig(**{f: p['rc.' + f] for f in TeleopConfig.FIELDS})

    @staticmethod
    def _check_timing(p: Dict[str, Any]):
        r, lat = p['rate_hz'], p['latency']
        if not (math.isfinite(r) and 0.0 < r <= 2000.0):
            _fail('rate_hz', f'must be in (0, 2000] Hz, got {r!r}')
        if not (math.isfinite(lat) and 0.0 <= lat <= 1.0 / r):
            _fail('latency', f'must be in [0, 1/rate_hz = {1.0 / r:g}] s, got {lat!r}')

    def _validate(self, p: Dict[str, Any], old_mode: Optional[str]):
        """Check a full parameter set; returns ``(settings, teleop config, identification to
        load or None)``; raises ``_Invalid`` naming the parameter."""
        for name, choices in _CHOICES.items():
            if p[name] not in choices:
                _fail(name, f"must be one of {', '.join(choices)}, got {p[name]!r}")
        for name, ptype, _, _, _ in PARAMETERS:
            v = p[name]
            if ptype == 'double' and not math.isfinite(v):
                _fail(name, f'must be a finite number, got {v!r}')
        self._check_timing(p)
        w_max = self.cfg.motor.no_load_speed
        for name in ('omega_d', 'identify.omega_d'):
            if abs(p[name]) >= w_max:
                _fail(name, f'|{p[name]:g}| rad/s cannot be reached: the spinner\'s no-load '
                      f'speed at 100 % duty is {w_max:.4g} rad/s (V_b = '
                      f'{self.cfg.motor.V_b:g} V)')
        for name in ('lambda', 'identify.lambda'):
            try:
                check_gain(p[name], self.bound, what=name)
            except GainError as exc:
                raise _Invalid(name, f"parameter '{PREFIX}{name}': {exc}") from None
        for name in ('gamma1', 'gamma2', 'rls_filter'):
            if p[name] < 0.0:
                _fail(name, f'must be >= 0, got {p[name]!r}')
        for name in ('rls_memory', 'sensor_timeout'):
            if not p[name] > 0.0:
                _fail(name, f'must be > 0, got {p[name]!r}')
        est = p['initial_estimates']
        if len(est) != 3 or not all(math.isfinite(v) for v in est):
            _fail('initial_estimates', f'must be three finite numbers [a2, a3, a4], got {est!r}')
        try:
            tcfg = self._teleop_config(p).validate(lambda_bound=self.bound.bound,
                                                   omega_limit=w_max)
        except TeleopConfigError as exc:
            raise _Invalid(exc.field, str(exc).replace("parameter 'rc.",
                                                       f"parameter '{PREFIX}rc.")) from None
        settings = self._settings(p)
        try:
            settings.validate()
        except ValueError as exc:
            raise _Invalid('mode', f"parameters '{PREFIX}*': {exc}") from None
        ident = None
        path = p['identification_file']
        if p['mode'] == 'control' and path and (old_mode != 'control' or path !=
                                                getattr(self, 'ident_file_loaded', None)):
            try:
                ident = load_identification(path)
            except ValueError as exc:
                _fail('identification_file' if old_mode in (None, 'control') else 'mode',
                      f'cannot enter control with identification_file {path!r}: {exc}')
        return settings, tcfg, ident

    def _on_set_parameters(self, params):
        res = self._SetParametersResult(successful=True)
        new = dict(self._p)
        changed = set()
        for prm in params:
            if not prm.name.startswith(PREFIX):
                continue
            name = prm.name[len(PREFIX):]
            if name not in new:
                continue
            v = prm.value
            if name == 'initial_estimates':
                v = [float(x) for x in v]
            new[name] = v
            changed.add(name)
        if not changed:
            return res
        try:
            settings, tcfg, ident = self._validate(new, self._p['mode'])
        except _Invalid as exc:
            res.successful = False
            res.reason = str(exc)
            self.get_logger().warning(f'refused: {exc}')
            return res
        self._apply(new, settings, tcfg, ident)
        return res

    def _apply(self, new, settings, tcfg, ident):
        old_mode = self._p['mode']
        self._p = new
        self.controller.configure(**{k: v for k, v in asdict(settings).items()})
        self.teleop.reconfigure(tcfg)
        if settings.mode == 'identify' and old_mode != 'identify':
            self._start_identification()
        if ident is not None:
            self.controller.load_identification(ident)
            self.ident_file_loaded = new['identification_file']
            self.get_logger().info(
                f'loaded {new["identification_file"]}: a2 = {ident.a2:.5g}, a3 = '
                f'{ident.a3:.5g}, a4 = {ident.a4:.5g}')
            self._check_ident_robot(ident, new['identification_file'])
        elif settings.mode == 'control' and old_mode != 'control' and \
                not new['identification_file']:
            a2, a3, a4 = self.controller.phi
            self.get_logger().warning(
                f'control without identification_file: using the current estimates a2 = '
                f'{a2:.5g}, a3 = {a3:.5g}, a4 = {a4:.5g}')
        if settings.mode != old_mode:
            self.get_logger().info(f'mode {old_mode} -> {settings.mode}')

    def _check_ident_robot(self, ident, path):
        if ident.robot and ident.robot not in (self.cfg.robot, 'fixed_pivot'):
            self.get_logger().warning(
                f'{path} was identified on the {ident.robot} robot, this is the '
                f'{self.cfg.robot} robot: check the spinner and motor are the same')

    def _start_identification(self):
        a2, a3, a4 = self._p['initial_estimates']
        self.controller.load_identification(Identification(a2=a2, a3=a3, a4=a4))
        self.n_identify_frames = 0

    # ================================================================ services
    def _on_set_mode(self, request, response):
        from rclpy.parameter import Parameter
        mode = request.mode.strip()
        old = self._p['mode']
        r = self.set_parameters([Parameter(PREFIX + 'mode', Parameter.Type.STRING, mode)])[0]
        response.success = bool(r.successful)
        if r.successful:
            a2, a3, a4 = self.controller.phi
            response.message = (f'mode {old} -> {mode}; estimates a2 = {a2:.5g}, a3 = {a3:.5g},'
                                f' a4 = {a4:.5g}')
        else:
            response.message = r.reason
        return response

    def _on_save(self, request, response):
        from rclpy.parameter import Parameter
        path = request.path.strip() or self._p['identification_file']
        response.path = ''
        if not path:
            response.success = False
            response.message = (f'no path: give one in the request or set '
                                f'{PREFIX}identification_file')
            return response
        if self.n_identify_frames == 0:
            response.success = False
            response.message = "nothing identified yet: run mode 'identify' first"
            return response
        s = self._settings(self._p, 'identify')
        ident = self.controller.identification(
            omega_d=s.omega_d, lam=s.lam, frames=int(self.n_identify_frames),
            duration=float(self.n_identify_frames / self._p['rate_hz']),
            saved=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
            node=self.get_fully_qualified_name())
        try:
            path = save_identification(path, ident)       # atomic
        except (OSError, ValueError) as exc:
            response.success = False
            response.message = f'cannot write {path}: {getattr(exc, "strerror", None) or exc}'
            return response
        response.success = True
        response.path = path
        response.message = (f'saved a2 = {ident.a2:.6g}, a3 = {ident.a3:.6g}, a4 = '
                            f'{ident.a4:.6g} ({ident.estimator}, {self.n_identify_frames} '
                            f'frames) to {path}')
        if path != self._p['identification_file']:
            r = self.set_parameters([Parameter(PREFIX + 'identification_file',
                                               Parameter.Type.STRING, path)])[0]
            if not r.successful:
                response.message += f' (identification_file not updated: {r.reason})'
        self.get_logger().info(response.message)
        return response

    # ================================================================ sensors
    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_ir(self, msg):
        self._ir = (_stamp_s(msg.header.stamp), float(msg.range))

    def _on_contact(self, msg):
        self._contact = (_stamp_s(msg.header.stamp), bool(msg.in_contact))

    def _on_joy(self, msg):
        if not self.teleop.on_joy(self._now_s(), msg.axes, msg.buttons):
            self.get_logger().warning(f'refusing RC message: {self.teleop.last_error}',
                                      throttle_duration_sec=1.0)

    def _fresh(self, item, t: float):
        if item is None:
            return None
        ts, v = item
        if abs(t - ts) > FRESH_PERIODS / self._p['rate_hz']:
            return None
        return v

    def _on_encoder(self, msg):
        w0 = time.perf_counter()
        now = self._now_s()
        self._last_enc_recv = now
        if self._stale:
            self._stale = False
            if self.n_frames:
                self.get_logger().info('sensor data back')
        self.n_frames += 1
        t = _stamp_s(msg.header.stamp)
        self._stamps.append(t)
        ir = self._fresh(self._ir, t)
        contact = self._fresh(self._contact, t)
        p = self._p
        mode = p['mode']
        ident = mode == 'identify'
        tele = self.teleop.update(now, p['identify.omega_d'] if ident else p['omega_d'],
                                  p['identify.lambda'] if ident else p['lambda'],
                                  use_axes=mode == 'control')
        if self._last_tele is None or tele.state != self._last_tele.state:
            self._log_rc(tele)
        self._last_tele = tele
        s = self.controller.settings
        if mode != 'idle' and (tele.omega_d != s.omega_d or tele.lam != s.lam):
            try:
                self.controller.configure(omega_d=tele.omega_d, lam=tele.lam)
            except ValueError as exc:     # cannot happen with validated RC ranges
                self.get_logger().error(f'RC setting refused: {exc}',
                                        throttle_duration_sec=1.0)
        sample = SensorSample(t=t, theta_hat=float(msg.angle), index_seen=bool(msg.index_seen),
                              ir_range=math.nan if ir is None else ir,
                              contact=True if contact is None else contact)
        duty, st = self.controller.update(sample, enabled=tele.enabled)
        if ident and st.sensors_ok and tele.enabled:
            self.n_identify_frames += 1
        if tele.message and not st.message:
            st.message = tele.message
        self._publish(msg.header.stamp, duty, st)
        self._compute.append(time.perf_counter() - w0)

    def _log_rc(self, tele):
        if not self.teleop.config.required:
            return
        log = self.get_logger()
        if tele.state == 'active':
            log.info(f'RC: dead-man held, driving (omega_d {tele.omega_d:g} rad/s, lambda '
                     f'{tele.lam:g})')
        elif tele.state in ('lost', 'disarmed'):
            log.warning(f'RC: {tele.message}')
        elif tele.state in ('spinning_down', 'released'):
            log.info(f'RC: {tele.message or tele.state}')

    def _publish(self, stamp, duty: float, st):
        cmd = self._PwmCommand()
        cmd.header.stamp = stamp
        cmd.duty = float(duty) if math.isfinite(duty) else 0.0
        self._pwm_pub.publish(cmd)
        self._last_status = st
        if not self._state_pub.get_subscription_count():
            return                      # nobody listens: skip building the state message
        m = self._ControllerState()
        m.header.stamp = stamp
        for k, v in st.msg_fields().items():
            setattr(m, k, v)
        self._state_pub.publish(m)

    def _check_stale(self):
        if self._stopped:
            return
        now = self._now_s()
        if self._last_enc_recv is not None and now - self._last_enc_recv <= \
                self._p['sensor_timeout']:
            return
        if self._last_enc_recv is None:
            return                       # never had data: nothing to stop yet
        if not self._stale:
            self._stale = True
            self.n_stale_events += 1
            self.get_logger().warning(
                f'no encoder message for {now - self._last_enc_recv:.3f} s (> sensor_timeout '
                f'{self._p["sensor_timeout"]:g} s): commanding 0 %')
        if now - self._stale_pub_t >= 0.1 or now < self._stale_pub_t:
            self._stale_pub_t = now
            st = ControllerStatus(mode=MODE_CODES[self._p['mode']], mode_name=self._p['mode'],
                                  message='sensors stale: 0 %')
            st.omega_d = self.controller.settings.omega_d
            st.gain = self.controller.settings.lam
            st.a2, st.a3, st.a4 = (float(v) for v in self.controller.phi)
            st.mechanical_energy = math.nan
            self._publish(self.get_clock().now().to_msg(), 0.0, st)

    # ================================================================ diagnostics, stop
    def _publish_diagnostics(self):
        st = self._last_status
        tele = self._last_tele
        c50, c99 = _percentiles(list(self._compute))
        stamps = list(self._stamps)
        rate = ((len(stamps) - 1) / (stamps[-1] - stamps[0])
                if len(stamps) > 2 and stamps[-1] > stamps[0] else math.nan)
        a2, a3, a4 = (float(v) for v in self.controller.phi)
        s = self.controller.settings
        values = {
            'robot': self.cfg.robot, 'mode': self._p['mode'],
            'enabled': bool(tele.enabled) if tele else False,
            'rc_state': tele.state if tele else 'n/a',
            'rc_age_s': tele.rc_age if tele else math.inf,
            'rc_refused': self.teleop.n_refused, 'rc_losses': self.teleop.n_losses,
            'sensors_ok': bool(st.sensors_ok) if st else False,
            'sensors_stale': self._stale, 'stale_events': self.n_stale_events,
            'frames': self.n_frames, 'sensor_rate_hz': rate,
            'omega_d': s.omega_d, 'lambda': s.lam, 'lambda_bound': self.bound.bound,
            'a2': a2, 'a3': a3, 'a4': a4,
            'duty': st.duty if st else 0.0, 'saturated_frames': self.controller.n_saturated,
            'compute_p50_ms': c50 * 1e3, 'compute_p99_ms': c99 * 1e3,
            'identification_file': self._p['identification_file'],
        }
        level, msg = 0, st.message if st and st.message else 'running'
        if self.n_frames == 0:
            level, msg = 1, 'waiting for sensor data'
        elif self._stale:
            level, msg = 1, 'sensors stale: 0 %'
        elif math.isfinite(rate) and abs(rate / self._p['rate_hz'] - 1.0) > 0.05:
            level = 1
            msg = f'sensor rate {rate:.1f} Hz differs from rate_hz {self._p["rate_hz"]:g}'
        elif tele is not None and tele.state in ('lost', 'disarmed') and \
                self._p['mode'] != 'idle':
            level, msg = 1, tele.message
        arr = self._DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diagnostic_status(f'{self.get_name()}: controller',
                                        f'iajr_control/{self.cfg.robot}', level, msg, values)]
        self._diag_pub.publish(arr)

    def safe_stop(self):
        """Publish 0 % (and wait briefly for it to be delivered) before the node goes away."""
        from rclpy.duration import Duration
        self._stopped = True
        cmd = self._PwmCommand()
        cmd.header.stamp = self.get_clock().now().to_msg()
        cmd.duty = 0.0
        self._pwm_pub.publish(cmd)
        try:
            self._pwm_pub.wait_for_all_acked(Duration(seconds=0.5))
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass
        self.get_logger().info('stopped: 0 % commanded')


def main(args=None):
    return run_node(ControlNode, 'control_node', args=args, executor_factory=make_executor)


if __name__ == '__main__':
    sys.exit(main())
