"""``bench_identify``: spinner identification on the bench (thesis 3.2, 6.1).

    ros2 run iajr_bringup bench_identify --omega-d 5 --initial 0,0,0 --out spinner.yaml

With the robot's frame fixed to the table (thesis 6.1; simulator: ``sim_node.clamp_frame``,
emulated Due: ``--clamp``), it drives the running control node (``control_node``) through its
interface only -- parameters ``control_node.identify.omega_d``, ``control_node.identify.lambda``,
``control_node.initial_estimates`` (and ``estimator``, ``gamma1``, ``gamma2`` if given), then the
``control_node/set_mode`` service (``identify``) -- and watches ``iajr/controller_state``:

* progress once a second: the estimates ``a2^, a3^, a4^``, the speed error, the largest change
  of an estimate in the last 10 ms step against the rule;
* stop by the thesis's rule (``identification_run.StopRule``: no estimate changes by more than
  ``--threshold`` = 0.0013 in one 10 ms step, held for ``--hold`` s, after at least
  ``--min-duration`` s of adapting; ``--timeout`` ends an unconverged run), or on Ctrl-C /
  SIGTERM;
* spin-down: mode ``idle`` (0 %), confirmed on ``controller_state`` (and at the driver on
  ``iajr/raw_sensors`` when published), then waits for the spinner to slow down;
* saves the estimates of a converged run with their conditions (omega_d, lambda, gammas,
  estimator, V_b, duration, initial estimates, date, the rule) to ``--out`` -- atomically, so a
  Ctrl-C never leaves a partial file; an interrupted or timed-out run saves nothing (its trace
  CSV is kept for a look).

Several ``--initial`` (e.g. the thesis's table: ``--initial blue --initial orange --initial
green``) run one after the other, each from rest; every run's trace goes to ``--trace-dir``, each
converged run to ``<out stem>.<label>.yaml``, ``--out`` gets the converged run with the smallest
final speed error, and one figure compares them (``--plot``; thesis Figs 6.1-6.3). Exit codes: 0
every run converged, 1 a run timed out or the node refused, 2 usage, 130 interrupted.

The RC dead-man: the control node drives only while it is held (``control_node.rc.required``).
On the bench hold the transmitter's enable switch, or pass ``--no-rc`` to set
``rc.required: false`` for the run (restored afterwards).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from .identification_run import (THESIS_INITIAL_ESTIMATES, THESIS_STEP, THESIS_THRESHOLD,
                                 IdentificationTrace, StopRule, parse_initial, plot_comparison,
                                 save_result)

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
MODE_IDLE, MODE_IDENTIFY = 0, 1


def _say(*parts):
    print(*parts, flush=True)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='bench_identify', description='Spinner identification on the bench (thesis 3.2, '
        '6.1) through the running control node: runs identify mode at omega_d from given '
        'initial estimates, stops by the thesis rule, spins down, saves the estimates.')
    p.add_argument('--omega-d', type=float, default=5.0, help='[rad/s] desired speed (5)')
    p.add_argument('--lambda', dest='lam', type=float, default=None,
                   help="[%%/(rad/s)] gain (default: the node's identify.lambda)")
    p.add_argument('--initial', action='append', default=None,
                   help="initial estimates 'a2,a3,a4' or a thesis colour (blue, orange, green);"
                        ' repeat for several runs (default 0,0,0)')
    p.add_argument('--estimator', choices=('gradient', 'rls'), default=None,
                   help="default: the node's estimator")
    p.add_argument('--gamma1', type=float, default=None)
    p.add_argument('--gamma2', type=float, default=None)
    p.add_argument('--threshold', type=float, default=THESIS_THRESHOLD,
                   help='largest change of an estimate per 10 ms step (thesis: 0.0013)')
    p.add_argument('--hold', type=float, default=1.0,
                   help='[s] the rule must hold this long (0 = one step, as printed; 1)')
    p.add_argument('--min-duration', type=float, default=20.0,
                   help='[s] adapt at least this long (20)')
    p.add_argument('--timeout', type=float, default=600.0,
                   help='[s] end an unconverged run after this long (600)')
    p.add_argument('--out', default='spinner_identification.yaml',
                   help='identification file for the control mode (%(default)s)')
    p.add_argument('--trace-dir', default=None,
                   help='folder for the runs\' trace CSVs (default: next to --out)')
    p.add_argument('--plot', default=None,
                   help='comparison figure (default: <out stem>_runs.png)')
    p.add_argument('--control-node', default='control_node',
                   help='name of the control node (%(default)s)')
    p.add_argument('--no-rc', action='store_true',
                   help='run without the RC dead-man (sets rc.required false for the run)')
    p.add_argument('--spin-down-speed', type=float, default=0.5,
                   help='[rad/s] the spinner counts as stopped below this (0.5)')
    p.add_argument('--spin-down-timeout', type=float, default=15.0,
                   help='[s] longest wait for the spinner to stop (15)')
    p.add_argument('--yes', action='store_true',
                   help='do not ask to confirm that the frame is fixed')
    return p


@dataclass
class RunResult:
    label: str
    initial: Tuple[float, float, float]
    reason: str                       # converged | timeout | interrupted | aborted
    trace: IdentificationTrace
    phi: Optional[Tuple[float, float, float]] = None
    conditions: Dict[str, object] = field(default_factory=dict)
    message: str = ''
    saved: Optional[str] = None


class Bench:
    """The ROS side: the control node's parameters and services, controller_state."""

    def __init__(self, session, args):
        from iajr_msgs.msg import ControllerState
        from .ros_tools import qos_for, raw_sensors_class
        self.s = session
        self.args = args
        self.target = args.control_node
        self.prefix = args.control_node.strip('/').split('/')[-1] + '.'
        self.state = None
        self.n_state = 0
        self.listeners = []
        self.s.node.create_subscription(ControllerState, 'iajr/controller_state',
                                        self._on_state, qos_for('state'))
        self.raw = None
        self.battery: List[float] = []
        raw_cls = raw_sensors_class()
        if raw_cls is not None:
            self.s.node.create_subscription(raw_cls, 'iajr/raw_sensors', self._on_raw,
                                            qos_for('sensor'))
        self.restore: Dict[str, object] = {}

    def _on_state(self, msg):
        self.state = msg
        self.n_state += 1
        for fn in self.listeners:
            fn(msg)

    def _on_raw(self, msg):
        self.raw = msg
        if msg.battery_mv > 0:
            self.battery.append(msg.battery_mv * 1e-3)
            del self.battery[:-1000]

    def p(self, name: str) -> str:
        return self.prefix + name

    def set_mode(self, mode: str, timeout: float = 5.0) -> str:
        from iajr_msgs.srv import SetMode
        from .ros_tools import RemoteError
        res = self.s.call(SetMode, f'{self.target}/set_mode', SetMode.Request(mode=mode),
                          timeout)
        if not res.success:
            raise RemoteError(f'{self.target} refused mode {mode!r}: {res.message}')
        return res.message

    def connect(self, timeout: float = 15.0) -> Dict[str, object]:
        from iajr_msgs.srv import SetMode
        from .ros_tools import RemoteError
        if not self.s.wait_for_service(SetMode, f'{self.target}/set_mode', timeout):
            if self.s.stop_requested is not None:
                raise KeyboardInterrupt
            raise RemoteError(f'no control node: service {self.target}/set_mode not found '
                              f'within {timeout:g} s (start it: ros2 run iajr_control '
                              'control_node --ros-args --params-file config/<robot>.yaml)')
        if not self.s.spin_until(lambda: self.state is not None, timeout):
            if self.s.stop_requested is not None:
                raise KeyboardInterrupt
            raise RemoteError('the control node publishes no iajr/controller_state: is the '
                              'sim node or the bridge running (the loop runs on encoder data)?')
        names = ['robot', 'motor.V_b', self.p('identify.omega_d'), self.p('identify.lambda'),
                 self.p('estimator'), self.p('gamma1'), self.p('gamma2'), self.p('rate_hz'),
                 self.p('rc.required'), self.p('initial_estimates')]
        return self.s.get_parameters(self.target, names)

    def wait_state(self, pred, timeout: float) -> bool:
        return self.s.spin_until(lambda: self.state is not None and pred(self.state), timeout,
                                 ignore_stop=True)

    def spin_down(self) -> bool:
        """Mode idle; True once 0 % is confirmed (controller and, if published, driver)."""
        a = self.args
        self.set_mode('idle')
        n0 = self.n_state
        ok = self.wait_state(lambda st: self.n_state > n0 and st.mode == MODE_IDLE
                             and st.duty == 0.0, 3.0)
        if not ok:
            _say('WARNING: the control node did not confirm 0 % within 3 s')
            return False
        if self.raw is not None:
            ok = self.s.spin_until(lambda: self.raw.duty_applied == 0.0, 2.0, ignore_stop=True)
            if not ok:
                _say(f'WARNING: the driver still reports {self.raw.duty_applied:.1f} %')
                return False
        _say('spin-down: 0 % commanded' + (' and applied at the driver'
                                           if self.raw is not None else ''))
        t0 = time.monotonic()
        stopped = self.wait_state(lambda st: abs(st.spinner_velocity) < a.spin_down_speed,
                                  a.spin_down_timeout)
        speed = self.state.spinner_velocity
        if stopped:
            _say(f'spinner stopped ({speed:+.2f} rad/s after {time.monotonic() - t0:.1f} s)')
        else:
            _say(f'spinner still turning at {speed:+.2f} rad/s after {a.spin_down_timeout:g} s '
                 '(it coasts down on its own; 0 % is applied)')
        return True


def _label(ini, k: int) -> str:
    for name, val in THESIS_INITIAL_ESTIMATES.items():
        if tuple(float(v) for v in val) == tuple(ini):
            return name
    return f'run{k}'


def _run_one(bench: Bench, label: str, ini, args, base: Dict[str, object]) -> RunResult:
    s = bench.s
    params = {bench.p('identify.omega_d'): float(args.omega_d),
              bench.p('initial_estimates'): [float(v) for v in ini]}
    if args.lam is not None:
        params[bench.p('identify.lambda')] = float(args.lam)
    if args.estimator is not None:
        params[bench.p('estimator')] = args.estimator
    for name in ('gamma1', 'gamma2'):
        if getattr(args, name) is not None:
            params[bench.p(name)] = float(getattr(args, name))
    s.set_parameters(bench.target, params)
    got = s.get_parameters(bench.target, [bench.p('identify.lambda'), bench.p('estimator'),
                                          bench.p('gamma1'), bench.p('gamma2')])
    rule = StopRule(threshold=args.threshold, step=THESIS_STEP, min_duration=args.min_duration,
                    hold=args.hold, timeout=args.timeout)
    trace = IdentificationTrace(label=label, initial=tuple(float(v) for v in ini))
    result = RunResult(label, trace.initial, 'aborted', trace)
    info = {'last_report': None, 'left_mode': False, 'started': False}

    def on_state(st):
        from .ros_tools import stamp_seconds
        t = stamp_seconds(st.header.stamp)
        if st.mode != MODE_IDENTIFY:
            if info['started']:
                info['left_mode'] = True
            return
        info['started'] = True
        # estimates that cannot adapt are no evidence of convergence: disabled (dead-man),
        # stale sensors, or a saturated command (the gradient law freezes: anti-windup)
        active = st.enabled and st.sensors_ok and not st.saturated
        trace.add(t, st.a2, st.a3, st.a4, st.tracking_error, st.spinner_velocity, st.duty)
        if active:
            rule.update(t, (st.a2, st.a3, st.a4))
        else:
            rule.pause(t)
        if info['last_report'] is None or t - info['last_report'] >= 1.0:
            info['last_report'] = t
            rt = t - (trace.t0 or t)
            if not active:
                why = ('RC dead-man not held (0 %)' if not st.enabled else
                       'sensors stale (0 %)' if not st.sensors_ok else
                       f'command saturated ({st.duty:+.0f} %)')
                _say(f'  t={rt:6.1f} s  not adapting: {why}')
            else:
                ch = rule.last_change
                _say(f'  t={rt:6.1f} s  a2^={st.a2:8.4f}  a3^={st.a3:8.3f}  a4^={st.a4:8.3f}  '
                     f'e={st.tracking_error:+7.3f} rad/s  duty={st.duty:6.1f} %  '
                     f'change {ch:.5f}/10 ms (rule < {args.threshold:g}, held '
                     f'{rule.quiet_for:.1f}/{args.hold:g} s)')

    bench.listeners = [on_state]
    _say(f'run {label}: omega_d = {args.omega_d:g} rad/s, lambda = {got[bench.p("identify.lambda")]:g}, '
         f'estimator {got[bench.p("estimator")]}, initial estimates a2, a3, a4 = '
         f'{", ".join(f"{v:g}" for v in ini)}')
    t_wall = time.monotonic()
    try:
        msg = bench.set_mode('identify')
        _say(f'  {msg}')
        wall_limit = args.timeout * 3.0 + 30.0      # sim time may run slower than real time
        s.spin_until(lambda: rule.reason is not None or info['left_mode'], wall_limit)
    finally:
        bench.listeners = []
    if s.stop_requested is not None:
        result.reason = 'interrupted'
    elif info['left_mode']:
        result.reason = 'aborted'
        result.message = 'the control node left identify mode (RC loss, or switched by someone)'
    elif rule.reason is None:
        result.reason = 'timeout'
        result.message = f'no convergence decision within {time.monotonic() - t_wall:.0f} s'
    else:
        result.reason = rule.reason
    if trace.rows:
        last = trace.rows[-1]
        result.phi = (last[1], last[2], last[3])
    cond = {
        'omega_d': float(args.omega_d), 'lam': float(got[bench.p('identify.lambda')]),
        'estimator': got[bench.p('estimator')], 'gamma1': float(got[bench.p('gamma1')]),
        'gamma2': float(got[bench.p('gamma2')]), 'rate_hz': base.get(bench.p('rate_hz')),
        'V_b': base.get('motor.V_b'), 'duration': float(trace.duration),
        'adapting_time': float(rule.active), 'initial': [float(v) for v in ini],
        'stop_reason': result.reason,
        'stop_rule': {'threshold': float(args.threshold), 'step': THESIS_STEP,
                      'hold': float(args.hold), 'min_duration': float(args.min_duration),
                      'timeout': float(args.timeout)},
        'final_speed_error_rms': trace.rms_error(2.0), 'label': label,
        'frame': 'fixed (bench)', 'tool': 'iajr_bringup bench_identify'}
    if bench.battery:
        cond['V_b_measured'] = float(np.mean(bench.battery[-200:]))
    result.conditions = cond
    return result


def main(argv=None) -> int:
    from .ros_tools import RemoteError, RosSession, split_ros_args
    own, full = split_ros_args(argv)
    parser = _parser()
    args = parser.parse_args(own)
    try:
        initials = [parse_initial(x) for x in (args.initial or ['0,0,0'])]
        StopRule(threshold=args.threshold, min_duration=args.min_duration, hold=args.hold,
                 timeout=args.timeout)
    except ValueError as exc:
        parser.error(str(exc))
    if not (math.isfinite(args.omega_d) and args.omega_d > 0):
        parser.error('--omega-d must be a positive speed [rad/s]')
    out = os.path.abspath(args.out)
    stem = os.path.splitext(out)[0]
    trace_dir = args.trace_dir or os.path.dirname(out)
    plot_path = args.plot or stem + '_runs.png'
    if not args.yes:
        _say(f'The spinner will run at {args.omega_d:g} rad/s. The robot\'s frame must be fixed '
             'to the table (thesis 6.1), nothing in the spinner\'s path.')
        _say('> Press Enter to start (Ctrl-C to cancel).')
        try:
            if sys.stdin.readline() == '':
                _say('no confirmation: not started')
                return EXIT_USAGE
        except KeyboardInterrupt:
            _say('cancelled')
            return EXIT_INTERRUPTED
    results: List[RunResult] = []
    exit_code = EXIT_OK
    with RosSession('bench_identify', full) as s:
        bench = Bench(s, args)
        try:
            base = bench.connect()
        except RemoteError as exc:
            _say(f'error: {exc}')
            return EXIT_FAILED
        except KeyboardInterrupt:
            _say('interrupted before start')
            return EXIT_INTERRUPTED
        _say(f'control node {args.control_node}: robot {base.get("robot")}, V_b = '
             f'{base.get("motor.V_b")} V, rate {base.get(bench.p("rate_hz"))} Hz')
        try:
            if args.no_rc and base.get(bench.p('rc.required')):
                bench.restore[bench.p('rc.required')] = True
                s.set_parameters(bench.target, {bench.p('rc.required'): False})
            for k, ini in enumerate(initials, 1):
                if s.stop_requested is not None:
                    break
                if k > 1 or (bench.state is not None and bench.state.mode != MODE_IDLE):
                    bench.spin_down()
                res = _run_one(bench, _label(ini, k), ini, args, base)
                results.append(res)
                phi = res.phi or (math.nan,) * 3
                _say(f'run {res.label}: {res.reason} after {res.trace.duration:.1f} s: '
                     f'a2 = {phi[0]:.5g}, a3 = {phi[1]:.5g}, a4 = {phi[2]:.5g}'
                     + (f' ({res.message})' if res.message else ''))
        except RemoteError as exc:
            _say(f'error: {exc}')
            exit_code = EXIT_FAILED
        except KeyboardInterrupt:           # a second Ctrl-C: still spin down below
            s.stop_requested = s.stop_requested or signal.SIGINT
        finally:
            try:
                down = bench.spin_down()
            except (RemoteError, KeyboardInterrupt) as exc:
                down = False
                _say(f'ERROR: could not switch the control node to idle ({exc}). The Due\'s '
                     'watchdog stops the motor 100 ms after commands stop: stop the control '
                     'node (Ctrl-C) if the spinner still turns.')
            if bench.restore:
                try:
                    s.set_parameters(bench.target, bench.restore)
                except RemoteError as exc:
                    _say(f'warning: could not restore {list(bench.restore)}: {exc}')
            if not down:
                exit_code = EXIT_FAILED
    # ---- results (no ROS needed any more)
    interrupted = any(r.reason == 'interrupted' for r in results) or s.stop_requested
    converged = [r for r in results if r.reason == 'converged']
    os.makedirs(trace_dir, exist_ok=True)
    for r in results:
        if r.trace.rows:
            path = os.path.join(trace_dir, f'{os.path.basename(stem)}.{r.label}.csv')
            r.trace.write_csv(path)
            _say(f'trace {r.label}: {path}')
    robot = str(base.get('robot') or '')
    for r in converged:
        if len(initials) > 1:
            r.saved = save_result(f'{stem}.{r.label}.yaml', *r.phi, robot=robot,
                                  estimator=str(r.conditions['estimator']),
                                  conditions=r.conditions)
    if converged:
        best = min(converged, key=lambda r: (r.conditions['final_speed_error_rms']
                                             if math.isfinite(r.conditions['final_speed_error_rms'])
                                             else math.inf))
        save_result(out, *best.phi, robot=robot, estimator=str(best.conditions['estimator']),
                    conditions=best.conditions)
        _say(f'saved {out} (run {best.label}): load it in the control mode with '
             f'-p {args.control_node.strip("/").split("/")[-1]}.identification_file:={out}')
        if len(converged) > 1:
            a = np.array([r.phi for r in converged])
            spread = (a.max(axis=0) - a.min(axis=0)) / np.maximum(np.abs(a.mean(axis=0)), 1e-9)
            _say('runs agree within ' + ', '.join(f'{n} {100 * v:.1f} %' for n, v in
                                                  zip(('a2', 'a3', 'a4'), spread)))
    else:
        _say('no run converged: nothing saved' + (' (interrupted)' if interrupted else ''))
    if any(r.trace.rows for r in results):
        try:
            _say(f'plot: {plot_comparison([r.trace for r in results], plot_path)}')
        except OSError as exc:
            _say(f'warning: could not write the plot: {exc}')
    if interrupted:
        return EXIT_INTERRUPTED
    if exit_code == EXIT_OK and len(converged) < len(initials):
        exit_code = EXIT_FAILED
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
