"""``sim_node``: the simulated robot on ROS 2, publishing exactly what the hardware bridge does.

    ros2 run iajr_sim sim_node --ros-args --params-file config/basketball.yaml

The robot (``robot``, ``spinner.*``, ``motor.*``, ``body.*``, ``sensors.*`` from the params
file) runs in ``SimulatedHardware`` -- physics, sensors and the firmware's command handling (the
last PWM command is held; 0 % once no command has come for ``sim_node.watchdog_s``) -- which
yields one ``RawSensorFrame`` per period.  Each frame is decoded by the same ``SensorDecoder``
the bridge uses and published through ``ros_interface.sensor_messages`` in the order

    /clock (sim time only), iajr/raw_sensors, iajr/ir_range, iajr/contact, iajr/encoder,
    iajr/ground_truth

all with the frame's sample time as header stamp: **the encoder message closes a frame** (a
controller runs on it with the latest IR and contact; the ground truth, for evaluation only,
follows so that it does not delay the sensors; ``iajr/raw_sensors`` is the undecoded frame for
bring-up, as the bridge publishes it).  Ground truth and raw frames are only built while
someone subscribes to them (they cost a third of the node's CPU).  PWM commands (``iajr/pwm_cmd``) are
applied when they arrive and held; NaN/inf commands are refused (logged, counted) and set the
motor to 0 % at once, as the firmware and the bridge do; out-of-range ones are clamped to +/-100 %.

Time.  ``sim_node.sim_time: false`` (default): real time.  A thread of its own (the "sensor
clock", as the Due's hardware timer is on the robot) publishes frame k at ``start + k / rate_hz``
on the monotonic clock, sleeping to each deadline (with an rclpy timer instead, the p99 publish
period error was 1.0-1.9 ms here; with the thread, the next frame built ahead, 0.3-0.7 ms:
bench/bench_nodes.py).  The physics of period k -> k+1 is computed, and its messages built, as
soon as the command answering frame k arrives (that command held from frame k's time, as
below), so at the deadline there is only publishing left; a frame left unanswered is computed
at its deadline with the command held before.  Stamps are ROS (system) time on the frame
schedule (re-anchored after a stall longer than two periods, counted as an overrun).

``sim_time: true``: the node publishes ``/clock`` and runs **lock-step**: after publishing
frame k it waits for the PWM command that answers it (the control node stamps its command with
the frame's stamp), applies it and advances at once to frame k+1 -- as fast as the controller
answers, deterministically.  An unanswered frame is advanced after ``lockstep_timeout`` seconds
of wall time (counted);
``real_time_factor`` > 0 additionally paces the simulation to at most that multiple of real
time (1.0: real time on simulated time, e.g. for teleop by hand).  Other nodes use it with
``-p use_sim_time:=true``.  A command answering frame k takes effect at frame k's time in both
modes (the ~1 ms round trip is not simulated; the firmware does the same on hardware).

Options: ``sim_node.clamp_frame`` puts this robot's spinner and motor on a fixed pivot (the
bench identification set-up of thesis 3.2 / 6.1; changing it at run time resets the robot);
``sim_node.wait_for_controller`` (sim time) holds frame 0 until a PWM publisher and an encoder
subscriber are matched, so a run is reproducible from t = 0.

Services: ``~/reset`` (std_srvs/Trigger): the robot back to rest (static equilibrium, motor off,
encoder index not yet seen, like a power cycle); time goes on.  ``/diagnostics`` at 1 Hz (wall
time): frames, commands, refusals, watchdog trips, lock-step waits, the round trip from encoder
publish to the answering command (p50/p99) and the publish-period jitter.
"""

from __future__ import annotations

import collections
import math
import sys
import threading
import time
from typing import Any, Dict, NamedTuple, Optional

from .hardware import SimulatedHardware, WATCHDOG_S
from .motor import sanitize_duty
from .params import ParameterError, RobotConfig, config_from_parameters, config_to_parameters
from .ros_interface import (FRAME_BODY, TOPIC_CONTACT, TOPIC_DIAGNOSTICS, TOPIC_ENCODER,
                            TOPIC_GROUND_TRUTH, TOPIC_IR_RANGE, TOPIC_PWM_CMD,
                            TOPIC_RAW_SENSORS, command_qos, declare_and_get,
                            declare_robot_config, diagnostic_status, make_executor,
                            raw_sensors_message, run_node, sensor_messages, sensor_qos,
                            state_qos)
from .sensor_frame import SensorDecoder

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

__all__ = ['SimNode', 'main', 'fixed_pivot_config', 'PREFIX']

PREFIX = 'sim_node.'
MAX_RATE_HZ = 2000.0


def fixed_pivot_config(cfg: RobotConfig) -> RobotConfig:
    """``cfg``'s spinner, motor and sensors on a fixed pivot (the frame clamped to a table)."""
    if cfg.robot == 'fixed_pivot':
        return cfg
    flat = {k: v for k, v in config_to_parameters(cfg).items() if not k.startswith('body.')}
    flat['robot'] = 'fixed_pivot'
    return config_from_parameters(flat)


class _Outgoing(NamedTuple):
    """One frame's messages, in publishing order (``None``: not published)."""
    frame: Any
    ns: int
    clock: Any
    raw: Any
    ir: Any
    contact: Any
    encoder: Any
    ground_truth: Any


def _percentiles(values, qs=(50.0, 99.0)):
    if not values:
        return [math.nan for _ in qs]
    import numpy as np
    return [float(v) for v in np.percentile(np.asarray(values, dtype=float), qs)]


class SimNode(Node):
    """The simulated robot (see the module docstring).  ``SimNode(**node_kwargs)`` passes
    ``context``, ``cli_args``, ``parameter_overrides`` ... to ``rclpy.node.Node``."""

    def __init__(self, node_name: str = 'sim_node', **kwargs):
        super().__init__(node_name, **kwargs)
        from iajr_msgs.msg import (ContactState, EncoderReading, GroundTruth, PwmCommand,
                                   RawSensors)
        from sensor_msgs.msg import Range
        from diagnostic_msgs.msg import DiagnosticArray
        from std_srvs.srv import Trigger
        from rcl_interfaces.msg import SetParametersResult

        self._SetParametersResult = SetParametersResult
        self._DiagnosticArray = DiagnosticArray
        self._GroundTruth = GroundTruth

        self.robot_cfg = declare_robot_config(self)
        p = self._declare_parameters()
        self.rate_hz = p['rate_hz']
        self.period = 1.0 / self.rate_hz
        self.watchdog_s = p['watchdog_s']
        self.sim_time = p['sim_time']
        self.lockstep_timeout = p['lockstep_timeout']
        self.real_time_factor = p['real_time_factor']
        self.clamp_frame = p['clamp_frame']
        self.publish_ground_truth = p['publish_ground_truth']
        self.wait_for_controller = p['wait_for_controller']

        s = self.robot_cfg.sensors
        self._cpr = s.encoder.counts_per_rev
        self._ir_min, self._ir_max = s.ir.min_range, s.ir.max_range

        # publishers (a frame is published as clock, raw, IR, contact, encoder, ground truth)
        self._clock_pub = None
        if self.sim_time:
            from rosgraph_msgs.msg import Clock as ClockMsg
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            self._ClockMsg = ClockMsg
            self._clock_pub = self.create_publisher(
                ClockMsg, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self._gt_pub = self.create_publisher(GroundTruth, TOPIC_GROUND_TRUTH, state_qos())
        self._raw_pub = self.create_publisher(RawSensors, TOPIC_RAW_SENSORS, sensor_qos())
        self._ir_pub = self.create_publisher(Range, TOPIC_IR_RANGE, sensor_qos())
        self._contact_pub = self.create_publisher(ContactState, TOPIC_CONTACT, sensor_qos())
        self._enc_pub = self.create_publisher(EncoderReading, TOPIC_ENCODER, sensor_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, state_qos())
        self._pwm_sub = self.create_subscription(PwmCommand, TOPIC_PWM_CMD, self._on_pwm,
                                                 command_qos())
        self._reset_srv = self.create_service(Trigger, '~/reset', self._on_reset)

        # counters and statistics
        self.n_frames = 0
        self.n_commands = 0
        self.n_refused = 0
        self.n_clamped = 0
        self.n_watchdog_trips = 0
        self.n_lockstep_timeouts = 0
        self.n_overruns = 0
        self.n_resets = 0
        self._rtt = collections.deque(maxlen=2000)         # [s] encoder publish -> answer
        self._intervals = collections.deque(maxlen=2000)   # [s] between encoder publishes
        self._pending_ns: Dict[int, float] = {}            # stamp -> perf_counter at publish
        self._last_pub_wall: Optional[float] = None
        self._was_tripped = False
        self._diag_last = (time.perf_counter(), 0.0, 0)   # wall, sim t, frames

        self._make_hardware()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._system = Clock(clock_type=ClockType.SYSTEM_TIME)
        self._awaiting_ns: Optional[int] = None   # stamp of the frame waiting for its answer
        self._ignore_ns: Optional[int] = None     # answer to the frame in flight at a reset
        self._answered = False
        self._t_published = time.perf_counter()
        self._started = False
        self._next_wall = 0.0
        self._anchor_ns = 0
        self._timer = None
        # Real time: the sensor clock thread publishes; the executor thread runs the callbacks.
        # The lock keeps the robot (self.hw) and the statistics consistent between the two.
        self._lock = threading.RLock()
        self._ready: Optional[_Outgoing] = None    # the next frame, built ahead (real time)
        self._last_frame_us: Optional[int] = None
        self._mono_anchor_ns = 0
        self._destroyed = threading.Event()
        self._clock_thread: Optional[threading.Thread] = None
        if self.sim_time:
            self._make_sim_timer()
        else:
            self._clock_thread = threading.Thread(target=self._sensor_clock,
                                                  name='iajr_sim_sensor_clock', daemon=True)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        model = 'fixed pivot (frame clamped)' if self.clamp_frame else self.robot_cfg.robot
        clock = ('simulated time on /clock, lock-step' + (
            f', at most {self.real_time_factor:g}x real time' if self.real_time_factor > 0
            else ', as fast as the controller answers') if self.sim_time else 'real time')
        self.get_logger().info(
            f'simulating the {model} robot at {self.rate_hz:g} Hz, {clock}; watchdog '
            f'{self.watchdog_s * 1e3:.0f} ms')
        if self._clock_thread is not None:
            self._clock_thread.start()          # the node is complete: frames from now on

    # ---- parameters ---------------------------------------------------------------------------
    def _declare_parameters(self) -> Dict[str, Any]:
        d = {}
        spec = [
            ('rate_hz', 'double', 100.0, '[Hz] sensor frame rate', True),
            ('watchdog_s', 'double', WATCHDOG_S,
             '[s] firmware command watchdog: 0 % after this long without a command', True),
            ('sim_time', 'bool', False,
             'publish /clock and run lock-step on simulated time (faster than real time)', True),
            ('lockstep_timeout', 'double', 0.1,
             '[s wall] sim time: advance an unanswered frame after this long', False),
            ('real_time_factor', 'double', 0.0,
             'sim time: at most this multiple of real time (0: as fast as lock-step allows)',
             False),
            ('clamp_frame', 'bool', False,
             "this robot's spinner and motor on a fixed pivot (bench identification)", False),
            ('publish_ground_truth', 'bool', True, 'publish iajr/ground_truth', False),
            ('wait_for_controller', 'bool', False,
             'sim time: hold frame 0 until a controller is connected', True),
        ]
        for name, ptype, default, desc, ro in spec:
            d[name] = declare_and_get(self, PREFIX + name, ptype, default, desc, read_only=ro)
        for name in d:
            err = self._check(name, d[name])
            if err:
                raise ParameterError(f"parameter '{PREFIX}{name}': {err}", PREFIX + name)
        return d

    @staticmethod
    def _check(name: str, v) -> str:
        if name == 'rate_hz' and not (math.isfinite(v) and 0.0 < v <= MAX_RATE_HZ):
            return f'must be in (0, {MAX_RATE_HZ:g}] Hz, got {v!r}'
        if name == 'watchdog_s' and not (math.isfinite(v) and v > 0.0):
            return f'must be > 0 s, got {v!r}'
        if name == 'lockstep_timeout' and not (math.isfinite(v) and 0.0 < v <= 60.0):
            return f'must be in (0, 60] s, got {v!r}'
        if name == 'real_time_factor' and not (math.isfinite(v) and v >= 0.0):
            return f'must be >= 0 (0: unpaced), got {v!r}'
        return ''

    def _on_set_parameters(self, params):
        res = self._SetParametersResult(successful=True)
        changes = {}
        for prm in params:
            if not prm.name.startswith(PREFIX):
                continue
            name = prm.name[len(PREFIX):]
            err = self._check(name, prm.value)
            if err:
                res.successful = False
                res.reason = f"parameter '{prm.name}': {err}"
                return res
            changes[name] = prm.value
        if 'real_time_factor' in changes and self.sim_time:
            if (changes['real_time_factor'] > 0.0) != (self.real_time_factor > 0.0):
                res.successful = False
                res.reason = (f"parameter '{PREFIX}real_time_factor': switching between paced "
                              '(> 0) and unpaced (0) needs a restart')
                return res
        for name, v in changes.items():
            if name == 'clamp_frame' and v != self.clamp_frame:
                self.clamp_frame = v
                self._reset_robot('clamp_frame changed')
            elif name in ('lockstep_timeout', 'real_time_factor', 'publish_ground_truth'):
                setattr(self, name, v)
        if self.sim_time and ({'lockstep_timeout', 'real_time_factor'} & set(changes)):
            self._make_sim_timer()
        return res

    # ---- the robot ----------------------------------------------------------------------------
    def _make_hardware(self, t0: float = 0.0):
        cfg = fixed_pivot_config(self.robot_cfg) if self.clamp_frame else self.robot_cfg
        self.cfg = cfg
        self.hw = SimulatedHardware(cfg, rate_hz=self.rate_hz, watchdog_s=self.watchdog_s,
                                    t0=t0)
        self.decoder = SensorDecoder.from_config(cfg)
        self._was_tripped = False

    def _reset_robot(self, why: str) -> str:
        with self._lock:
            return self._reset_robot_locked(why)

    def _reset_robot_locked(self, why: str) -> str:
        # time goes on from the last published frame (real time: the robot may already have
        # been computed one period ahead, for the old robot)
        t = self.hw.t if self._ready is None else self._last_frame_us * 1e-6
        self._ready = None
        self._make_hardware(t0=t)
        # the answer to the frame in flight was computed for the robot before the reset
        self._ignore_ns = self._awaiting_ns
        self.n_resets += 1
        what = 'fixed pivot (frame clamped)' if self.clamp_frame else self.robot_cfg.robot
        msg = f'{what} robot reset to rest at t = {t:.3f} s ({why})'
        self.get_logger().info(msg)
        return msg

    def _on_reset(self, request, response):
        response.message = self._reset_robot('reset service')
        response.success = True
        return response

    # ---- commands -----------------------------------------------------------------------------
    def _on_pwm(self, msg):
        if self._destroyed.is_set():
            return          # destroyed: an event the executor had queued before (EventsExecutor)
        with self._lock:
            self._on_pwm_locked(msg)

    def _on_pwm_locked(self, msg):
        self.n_commands += 1
        st = msg.header.stamp
        ns = st.sec * 1_000_000_000 + st.nanosec
        v, bad = sanitize_duty(msg.duty)
        if ns == self._ignore_ns:
            self._ignore_ns = None           # answers a frame of the robot before the reset
        elif bad:
            # As the firmware does (docs/protocol.md) and the bridge: refuse, and go to the safe
            # state at once rather than holding the previous duty until the watchdog.
            self.n_refused += 1
            self.hw.command(msg.duty)        # a non-finite command forces 0 % (command_fault)
            self.get_logger().warning(
                f'refusing PWM command duty={msg.duty!r}: not a finite number; motor set to 0 %',
                throttle_duration_sec=1.0)
        else:
            if v != msg.duty:
                self.n_clamped += 1
                self.get_logger().warning(
                    f'PWM command duty={msg.duty:g} % outside +/-100 %: clamped to {v:g} %',
                    throttle_duration_sec=1.0)
            self.hw.command(v)
        t_pub = self._pending_ns.pop(ns, None)
        if t_pub is not None:
            self._rtt.append(time.perf_counter() - t_pub)
        if (not self.sim_time and self._ready is None and self._awaiting_ns is not None
                and ns == self._awaiting_ns):
            # real time: the answer to the newest frame is in, so the next frame can be computed
            # now; the sensor clock only publishes it at its deadline
            self._ready = self._build_frame(self.hw.step())
        if self.sim_time and self._awaiting_ns is not None and ns == self._awaiting_ns:
            self._answered = True
            if self.real_time_factor <= 0.0:
                self._advance()

    # ---- time ---------------------------------------------------------------------------------
    def _stamp_ns(self, frame) -> int:
        return self._anchor_ns + int(frame.timestamp_us) * 1000

    def _sim_tick(self):
        if self._destroyed.is_set():
            return                  # destroyed (see _on_pwm)
        now = time.perf_counter()
        if not self._started:
            if self.wait_for_controller and not self._controller_connected():
                return
            self._started = True
            self._next_wall = now
            self._publish_frame(self.hw.frame())
            return
        paced = self.real_time_factor > 0.0
        if paced and now < self._next_wall - 1e-4:
            return
        if self._answered:
            self._advance()
        elif now - self._t_published >= self.lockstep_timeout:
            self.n_lockstep_timeouts += 1
            self._advance()

    def _make_sim_timer(self):
        """Sim time: a steady-clock timer that paces (``real_time_factor`` > 0: one tick per
        frame at that speed) or checks for lock-step timeouts (unpaced)."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
        tick = (self.period / self.real_time_factor if self.real_time_factor > 0.0
                else max(1e-3, min(0.05, self.lockstep_timeout / 4.0)))
        self._timer = self.create_timer(tick, self._sim_tick, clock=self._steady)

    def _controller_connected(self) -> bool:
        return (self._enc_pub.get_subscription_count() > 0
                and self._pwm_sub.get_publisher_count() > 0)

    def _advance(self):
        self._answered = False
        if self.real_time_factor > 0.0:
            self._next_wall = max(self._next_wall + self.period / self.real_time_factor,
                                  time.perf_counter() - self.period / self.real_time_factor)
        self._publish_frame(self.hw.step())

    def _sensor_clock(self):
        """Real time: publish frame k at its deadline ``start + k / rate_hz`` (monotonic clock;
        thread ``iajr_sim_sensor_clock``) until ``destroy_node``."""
        # a callback holding the GIL must not hold the clock up for the default 5 ms
        sys.setswitchinterval(min(sys.getswitchinterval(), 5e-4))
        period_ns = int(round(self.period * 1e9))
        try:
            with self._lock:
                frame = self.hw.frame()
                t_us = int(frame.timestamp_us)
                self._anchor_ns = self._system.now().nanoseconds - t_us * 1000
                self._mono_anchor_ns = time.monotonic_ns() - t_us * 1000
                self._started = True
                self._publish_frame(frame)
            while not self._destroyed.is_set():
                with self._lock:
                    deadline = self._mono_anchor_ns + self._last_frame_us * 1000 + period_ns
                wait = (deadline - time.monotonic_ns()) * 1e-9
                if wait > 0.0:
                    time.sleep(wait)
                if self._destroyed.is_set():
                    break
                with self._lock:
                    self._rt_frame(period_ns)
        except Exception as exc:  # noqa: BLE001 - the thread must say why it stopped
            if not self._destroyed.is_set():
                self.get_logger().error(f'sensor clock stopped: {type(exc).__name__}: {exc}')

    def _rt_frame(self, period_ns: int):
        out, self._ready = self._ready, None
        if out is None:                             # unanswered: the command held before
            out = self._build_frame(self.hw.step())
        lag = time.monotonic_ns() - (self._mono_anchor_ns + int(out.frame.timestamp_us) * 1000)
        if lag > 2 * period_ns:                     # stalled: carry on from now
            self.n_overruns += 1
            self._anchor_ns += lag
            self._mono_anchor_ns += lag
            self._pending_ns.clear()
            out = self._build_frame(out.frame)      # stamped on the new schedule
        self._send_frame(out)

    def destroy_node(self):
        """Stops the sensor clock thread (real time) before the node goes."""
        self._destroyed.set()
        th = self._clock_thread
        if th is not None and th is not threading.current_thread():
            th.join(timeout=2.0)
        return super().destroy_node()

    # ---- publishing ---------------------------------------------------------------------------
    def _publish_frame(self, frame):
        self._send_frame(self._build_frame(frame))

    def _build_frame(self, frame) -> '_Outgoing':
        """The messages of one frame, stamped with its sample time (real time: built ahead, when
        the answer to the frame before comes in, so that the deadline only publishes)."""
        from builtin_interfaces.msg import Time
        ns = self._stamp_ns(frame)
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        reading = self.decoder.decode(frame)
        enc, rng, con = sensor_messages(reading, frame, stamp, self._cpr, self._ir_min,
                                        self._ir_max)
        clock = self._ClockMsg(clock=stamp) if self._clock_pub is not None else None
        raw = (raw_sensors_message(frame, stamp)          # built only when someone listens
               if self._raw_pub.get_subscription_count() else None)
        gt = (self._ground_truth_msg(stamp)               # the robot as of this frame
              if self.publish_ground_truth and self._gt_pub.get_subscription_count() else None)
        return _Outgoing(frame, ns, clock, raw, rng, con, enc, gt)

    def _send_frame(self, out: '_Outgoing'):
        frame, ns = out.frame, out.ns
        self._last_frame_us = int(frame.timestamp_us)
        if frame.watchdog_tripped and not self._was_tripped:
            self.n_watchdog_trips += 1
        self._was_tripped = frame.watchdog_tripped
        if out.clock is not None:
            self._clock_pub.publish(out.clock)
        if out.raw is not None:
            self._raw_pub.publish(out.raw)
        self._ir_pub.publish(out.ir)
        self._contact_pub.publish(out.contact)
        now = time.perf_counter()
        if len(self._pending_ns) > 64:
            self._pending_ns.clear()
        self._pending_ns[ns] = now
        self._awaiting_ns = ns
        self._t_published = now
        self._enc_pub.publish(out.encoder)      # closes the frame
        if self._last_pub_wall is not None and not self.sim_time:
            self._intervals.append(now - self._last_pub_wall)
        self._last_pub_wall = now
        self.n_frames += 1
        if out.ground_truth is not None:
            self._gt_pub.publish(out.ground_truth)   # evaluation only: last

    def _ground_truth_msg(self, stamp):
        g = self.hw.ground_truth()
        m = self._GroundTruth()
        m.header.stamp = stamp
        m.header.frame_id = FRAME_BODY
        m.robot = str(g['robot'])
        m.mode = str(g['mode'])
        m.coordinate_names = [str(c) for c in g['coordinate_names']]
        m.position = [float(v) for v in g['position']]
        m.velocity = [float(v) for v in g['velocity']]
        for k in ('spinner_angle', 'spinner_velocity', 'body_height', 'foot_clearance',
                  'com_height', 'body_x', 'body_tilt', 'mechanical_energy', 'motor_torque',
                  'duty_applied'):
            setattr(m, k, float(g.get(k, math.nan)))
        m.in_contact = bool(g['in_contact'])
        return m

    def _publish_diagnostics(self):
        if self._destroyed.is_set():
            return                  # destroyed (see _on_pwm)
        with self._lock:
            self._publish_diagnostics_locked()

    def _publish_diagnostics_locked(self):
        now = time.perf_counter()
        w0, t0, f0 = self._diag_last
        rtf = (self.hw.t - t0) / (now - w0) if now > w0 else math.nan
        self._diag_last = (now, self.hw.t, self.n_frames)
        rtt50, rtt99 = _percentiles(list(self._rtt))
        values = {
            'robot': self.robot_cfg.robot,
            'model': self.cfg.robot,
            'hybrid_mode': self.hw.sim.mode,
            'sim_time_s': self.hw.t,
            'clock': 'sim (lock-step)' if self.sim_time else 'real time',
            'rate_hz': self.rate_hz,
            'real_time_factor': rtf,
            'frames': self.n_frames,
            'commands': self.n_commands,
            'commands_refused': self.n_refused,
            'commands_clamped': self.n_clamped,
            'duty_applied': self.hw.applied_duty(),
            'watchdog_trips': self.n_watchdog_trips,
            'lockstep_timeouts': self.n_lockstep_timeouts,
            'overruns': self.n_overruns,
            'resets': self.n_resets,
            'round_trip_p50_ms': rtt50 * 1e3,
            'round_trip_p99_ms': rtt99 * 1e3,
            'round_trip_samples': len(self._rtt),
        }
        if not self.sim_time:
            iv = list(self._intervals)
            err = [abs(x - self.period) for x in iv]
            j50, j99 = _percentiles(err)
            values.update(period_error_p50_ms=j50 * 1e3, period_error_p99_ms=j99 * 1e3,
                          period_samples=len(iv))
        level, msg = 0, 'running'
        if self._was_tripped:
            level, msg = 1, (f'no PWM command for > {self.watchdog_s * 1e3:.0f} ms: '
                             'motor output 0 % (watchdog)')
        if not self._started:
            level, msg = 1, 'waiting for a controller (wait_for_controller)'
        arr = self._DiagnosticArray()
        arr.header.stamp = self._stamp_now()
        arr.status = [diagnostic_status(f'{self.get_name()}: simulated {self.robot_cfg.robot}',
                                        f'iajr_sim/{self.cfg.robot}', level, msg, values)]
        self._diag_pub.publish(arr)

    def _stamp_now(self):
        from builtin_interfaces.msg import Time
        if self.sim_time:
            ns = int(round(self.hw.t * 1e9))
        else:
            ns = self._system.now().nanoseconds
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def safe_stop(self):
        """Nothing to drive: the simulated motor stops with the process."""
        return None


def main(args=None):
    return run_node(SimNode, 'sim_node', args=args, executor_factory=make_executor)


if __name__ == '__main__':
    sys.exit(main())
