"""The main demo (``scripts/demo``): the basketball robot identified and jumping, through ROS.

Starts the two nodes users run, as real processes with ``ros2 run`` and the default params
file, on simulated time (the sim node publishes ``/clock`` and runs lock-step with the
controller, several times faster than real time):

1. **identification** -- the frame clamped (``sim_node.clamp_frame``: the robot's spinner and
   motor on a fixed pivot, the bench set-up of thesis 3.2 / 6.1), the control node in mode
   ``identify`` (the configured estimator, RLS by default) from zero estimates;
2. **save** -- mode ``idle``, ``~/save_identification`` writes the estimates to
   ``<out>/spinner_identification.yaml``;
3. **control** -- the frame released (the robot reset to rest on its springs), mode
   ``control`` loads that file and runs feedback linearization + the spring compensator at the
   config's ``omega_d`` / ``lambda``;

then prints the identified spinner parameters next to the true ones (from the params file,
``iajr_control.plant.spinner_plant``) and the steady jump height (apex clearance of the spring
foot, ``metrics`` conventions), writes ``<out>/demo.png`` and ``<out>/summary.yaml``, and stops
the nodes with Ctrl-C (SIGINT), checking they exit cleanly.  The nodes' logs go to
``<out>/sim_node.log`` and ``<out>/control_node.log``.  The RC dead-man is switched off for the
demo (``control_node.rc.required:=false``): nobody holds a transmitter.

    python -m iajr_control.demo [--robot basketball] [--out out/demo] [--identify 15]
                                [--control 20]
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

import numpy as np

from iajr_sim.params import load_config

from . import metrics as M
from .identification import load_identification
from .plant import spinner_plant

__all__ = ['main', 'run_demo']

STEADY_WINDOW = 5.0       # [s] the steady jump height is taken over the last seconds


class _Proc:
    def __init__(self, name: str, cmd: List[str], log_path: str):
        self.name = name
        self.cmd = cmd
        self.log_path = log_path
        self.log = open(log_path, 'w', encoding='utf-8')
        self.popen = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT,
                                      start_new_session=True,
                                      env=dict(os.environ, PYTHONUNBUFFERED='1'))

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, sig=signal.SIGINT, grace: float = 5.0) -> Optional[int]:
        rc = self.popen.poll()
        if rc is None:
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass
            try:
                rc = self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                rc = None
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)   # whatever is left in the group
        except (ProcessLookupError, PermissionError):
            pass
        try:
            self.popen.wait(2)
        except subprocess.TimeoutExpired:
            pass
        self.log.close()
        return rc

    def tail(self, n: int = 15) -> str:
        try:
            with open(self.log_path, encoding='utf-8') as fh:
                return ''.join(fh.readlines()[-n:])
        except OSError:
            return ''


class _Monitor:
    """A node in the demo process: records ground truth and controller state, calls services,
    sets parameters."""

    def __init__(self):
        import rclpy
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from iajr_msgs.msg import ControllerState, GroundTruth
        from iajr_sim.ros_interface import make_executor
        rclpy.init(args=None)
        self.node = Node('iajr_demo', parameter_overrides=[Parameter('use_sim_time',
                                                                      value=True)])
        q = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        self.gt: List[tuple] = []
        self.st: List[tuple] = []
        self.node.create_subscription(GroundTruth, 'iajr/ground_truth', self._on_gt, q)
        self.node.create_subscription(ControllerState, 'iajr/controller_state', self._on_st, q)
        self.ex = make_executor()
        self.ex.add_node(self.node)

    def _on_gt(self, m):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.gt.append((t, m.body_height, float(m.in_contact), m.spinner_velocity,
                        m.duty_applied, m.com_height, m.mode))

    def _on_st(self, m):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.st.append((t, m.mode, m.omega_d, m.spinner_velocity, m.a2, m.a3, m.a4, m.duty,
                        m.u_spring_compensator, float(m.sensors_ok)))

    @property
    def t(self) -> float:
        return self.gt[-1][0] if self.gt else 0.0

    def spin_until(self, pred, timeout: float, what: str, procs=()):
        end = time.monotonic() + timeout
        while not pred():
            for p in procs:
                if not p.alive():
                    raise RuntimeError(f'{p.name} exited ({p.popen.returncode}) while waiting '
                                       f'for {what}:\n{p.tail()}')
            if time.monotonic() > end:
                raise RuntimeError(f'timed out after {timeout:g} s waiting for {what}')
            self.ex.spin_once(timeout_sec=0.05)

    def call(self, srv_type, name: str, request, timeout: float = 20.0, procs=()):
        cli = self.node.create_client(srv_type, name)
        try:
            self.spin_until(cli.service_is_ready, timeout, f'service {name}', procs)
            fut = cli.call_async(request)
            self.spin_until(fut.done, timeout, f'the answer of {name}', procs)
            return fut.result()
        finally:
            self.node.destroy_client(cli)

    def set_parameter(self, node: str, name: str, value, procs=()):
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, node)
        self.spin_until(client.services_are_ready, 20.0, f'parameter services of {node}',
                        procs)
        fut = client.set_parameters([Parameter(name, value=value)])
        self.spin_until(fut.done, 20.0, f'setting {name}', procs)
        r = fut.result().results[0]
        if not r.successful:
            raise RuntimeError(f'{node} refused {name} = {value!r}: {r.reason}')

    def close(self):
        import rclpy
        try:
            self.ex.shutdown()
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown()


def _say(msg: str):
    print(f'[demo] {msg}', flush=True)


def run_demo(robot: str = 'basketball', out: str = 'out/demo', t_identify: float = 15.0,
             t_control: float = 20.0, root: Optional[str] = None) -> Dict:
    root = root or os.environ.get('IAJR_ROOT') or os.getcwd()
    params = os.path.join(root, 'config', f'{robot}.yaml')
    cfg = load_config(params)
    if cfg.robot != 'basketball':
        raise SystemExit('the demo runs the basketball robot (config/basketball.yaml)')
    os.makedirs(out, exist_ok=True)
    ident_path = os.path.abspath(os.path.join(out, 'spinner_identification.yaml'))
    if os.path.exists(ident_path):
        os.unlink(ident_path)
    from iajr_msgs.srv import SaveIdentification, SetMode

    t_wall0 = time.monotonic()
    _say(f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}: watch with e.g. '
         f'`ros2 topic echo /iajr/controller_state` in that domain')
    mon = _Monitor()
    procs: List[_Proc] = []
    result: Dict = {}
    try:
        ctl = _Proc('control_node', [
            'ros2', 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file', params,
            '-p', 'use_sim_time:=true', '-p', 'control_node.mode:=identify',
            '-p', 'control_node.rc.required:=false',
            '-p', f'control_node.identification_file:={ident_path}'],
            os.path.join(out, 'control_node.log'))
        procs.append(ctl)
        sim = _Proc('sim_node', [
            'ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file', params,
            '-p', 'sim_node.sim_time:=true', '-p', 'sim_node.clamp_frame:=true',
            '-p', 'sim_node.wait_for_controller:=true', '-p', 'sim_node.lockstep_timeout:=0.5'],
            os.path.join(out, 'sim_node.log'))
        procs.append(sim)
        _say(f'started `ros2 run iajr_sim sim_node` and `ros2 run iajr_control control_node` '
             f'with {os.path.relpath(params, root)} (simulated time, lock-step)')

        # ---- 1. identification ----------------------------------------------------------
        mon.spin_until(lambda: len(mon.st) > 0, 60.0, 'the first controller state', procs)
        wd_id = None
        _say(f'identification: frame clamped, mode identify, {t_identify:g} s simulated')
        next_report = 0.0
        w0 = time.monotonic()
        while mon.t < t_identify:
            mon.spin_until(lambda: mon.t >= min(next_report, t_identify), 120.0,
                           'simulated time', procs)
            if mon.st:
                s = mon.st[-1]
                wd_id = s[2]
                _say(f'  t = {s[0]:5.1f} s  speed {s[3]:6.2f} rad/s (omega_d {s[2]:g})  '
                     f'a2 = {s[4]:.4f}  a3 = {s[5]:.4f}  a4 = {s[6]:+.4f}')
            next_report += 3.0
        rtf_id = t_identify / max(time.monotonic() - w0, 1e-9)

        # ---- 2. save ----------------------------------------------------------------------
        r = mon.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='idle'),
                     procs=procs)
        if not r.success:
            raise RuntimeError(f'set_mode idle refused: {r.message}')
        r = mon.call(SaveIdentification, '/control_node/save_identification',
                     SaveIdentification.Request(path=''), procs=procs)
        if not r.success:
            raise RuntimeError(f'save_identification failed: {r.message}')
        _say(f'saved: {r.message}')
        ident = load_identification(r.path)

        # ---- 3. control -------------------------------------------------------------------
        mon.set_parameter('/sim_node', 'sim_node.clamp_frame', False, procs)
        t_release = mon.t
        r = mon.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='control'),
                     procs=procs)
        if not r.success:
            raise RuntimeError(f'set_mode control refused: {r.message}')
        t_ctl0 = mon.t
        _say(f'control: frame released at t = {t_release:.2f} s, mode control from t = '
             f'{t_ctl0:.2f} s with the saved estimates, {t_control:g} s simulated')
        t_end = t_ctl0 + t_control
        next_report = t_ctl0 + 4.0
        w0 = time.monotonic()
        while mon.t < t_end:
            mon.spin_until(lambda: mon.t >= min(next_report, t_end), 120.0,
                           'simulated time', procs)
            a = np.array([g[:6] for g in mon.gt if g[0] >= t_ctl0])
            ap = M.apex_sequence(a[:, 0], a[:, 1], a[:, 2] > 0.5)
            last = (f'last apex clearance {(ap["y_apex"][-1] - cfg.body.S_f) * 1e3:.1f} mm'
                    if len(ap['y_apex']) else 'no jump yet')
            _say(f'  t = {mon.t:5.1f} s  speed {mon.gt[-1][3]:6.2f} rad/s  '
                 f'{len(ap["y_apex"])} jumps, {last}')
            next_report += 4.0
        rtf_ctl = t_control / max(time.monotonic() - w0, 1e-9)
        mon.call(SetMode, '/control_node/set_mode', SetMode.Request(mode='idle'), procs=procs)

        # ---- stop the nodes -------------------------------------------------------------
        codes = {p.name: p.stop(signal.SIGINT) for p in procs}
        procs = []
        clean = all(c == 0 for c in codes.values())
        _say('nodes stopped with Ctrl-C (SIGINT): ' + ', '.join(
            f'{k} exit {v}' for k, v in codes.items()) + (' (clean)' if clean else ''))

        # ---- results ----------------------------------------------------------------------
        result = _results(cfg, mon, ident, t_ctl0, t_end, wd_id)
        result.update(real_time_factor_identify=rtf_id, real_time_factor_control=rtf_ctl,
                      clean_exit=clean, exit_codes=codes,
                      wall_time_s=time.monotonic() - t_wall0,
                      identification_file=ident_path)
        _report(result)
        png = os.path.join(out, 'demo.png')
        _plot(png, cfg, mon, result, t_ctl0, t_end)
        result['plot'] = png
        _write_summary(os.path.join(out, 'summary.yaml'), result)
        _say(f'plot: {png}; summary: {os.path.join(out, "summary.yaml")}; node logs in {out}/')
        _say(f'done in {result["wall_time_s"]:.1f} s wall time')
        return result
    finally:
        for p in procs:
            p.stop(signal.SIGINT, grace=3.0)
        mon.close()


def _results(cfg, mon, ident, t_ctl0, t_end, wd_id) -> Dict:
    true = spinner_plant(cfg)
    est = {'a2': ident.a2, 'a3': ident.a3, 'a4': ident.a4}
    tru = {'a2': true.a2, 'a3': true.a3, 'a4': true.a4}
    scale = {'a2': abs(true.a2), 'a3': true.gravity_amplitude, 'a4': true.gravity_amplitude}
    err = {k: (est[k] - tru[k]) / scale[k] for k in est}
    a = np.array([g[:6] for g in mon.gt if g[0] >= t_ctl0])
    t, y, contact, w = a[:, 0], a[:, 1], a[:, 2] > 0.5, a[:, 3]
    ap = M.apex_sequence(t, y, contact)
    steady = ap['t_apex'] >= t_end - STEADY_WINDOW
    clear = ap['y_apex'][steady] - cfg.body.S_f
    tl = ap['t_liftoff'][ap['t_liftoff'] >= t_end - STEADY_WINDOW]
    sel = t >= t_end - STEADY_WINDOW
    st = np.array([s[:9] for s in mon.st if s[0] >= t_ctl0])
    return {
        'robot': cfg.robot,
        'identified': est, 'true': tru, 'error_relative': err,
        'estimator': ident.estimator, 'identify_omega_d': wd_id,
        'delta_theta': {'identified': ident.delta_theta, 'true': true.delta_theta},
        'gravity_amplitude': {'identified': ident.gravity_amplitude,
                              'true': true.gravity_amplitude},
        'omega_d': float(st[-1, 2]) if len(st) else math.nan,
        'jumps_total': int(len(ap['y_apex'])),
        'jumps_steady': int(steady.sum()),
        'steady_clearance_mean_m': float(np.mean(clear)) if len(clear) else math.nan,
        'steady_clearance_min_m': float(np.min(clear)) if len(clear) else math.nan,
        'steady_clearance_max_m': float(np.max(clear)) if len(clear) else math.nan,
        'jump_period_s': float(np.mean(np.diff(tl))) if len(tl) > 1 else math.nan,
        'steady_mean_spinner_speed': float(np.mean(w[sel])),
        'max_abs_duty': float(np.max(np.abs(st[:, 7]))) if len(st) else math.nan,
    }


def _report(r: Dict):
    _say('identified spinner parameters (u = a2 theta\' + a3 sin(theta_hat) + a4 '
         'cos(theta_hat), thesis eq 3.4):')
    units = {'a2': '%/(rad/s)', 'a3': '%', 'a4': '%'}
    for k in ('a2', 'a3', 'a4'):
        _say(f'  {k} = {r["identified"][k]:+.5f} {units[k]:<10} true {r["true"][k]:+.5f}   '
             f'error {r["error_relative"][k] * 100:+.3f} %'
             + (' of the gravity amplitude' if k != 'a2' else ''))
    _say(f'  ({r["estimator"]} estimator at omega_d = {r["identify_omega_d"]:g} rad/s; '
         f'encoder offset delta_theta = {r["delta_theta"]["identified"]:+.4f} rad, true '
         f'{r["delta_theta"]["true"]:+.4f})')
    c = r['steady_clearance_mean_m']
    _say(f'steady jump height (spring-foot clearance at the apex, last {STEADY_WINDOW:g} s): '
         f'{c * 100:.2f} cm  (min {r["steady_clearance_min_m"] * 100:.2f}, max '
         f'{r["steady_clearance_max_m"] * 100:.2f} cm over {r["jumps_steady"]} jumps, period '
         f'{r["jump_period_s"]:.3f} s) at omega_d = {r["omega_d"]:g} rad/s, mean speed '
         f'{r["steady_mean_spinner_speed"]:.2f} rad/s')
    _say(f'simulated time ran at {r["real_time_factor_identify"]:.1f}x / '
         f'{r["real_time_factor_control"]:.1f}x real time (identification / control)')


def _plot(path, cfg, mon, r, t_ctl0, t_end):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    g = np.array([x[:6] for x in mon.gt])
    s = np.array([x[:10] for x in mon.st])
    fig, ax = plt.subplots(4, 1, figsize=(9, 11))
    idm = s[:, 0] < t_ctl0
    for i, (k, c) in enumerate((('a2', 'C0'), ('a3', 'C1'), ('a4', 'C2'))):
        ax[0].plot(s[idm, 0], s[idm, 4 + i], color=c, lw=1.2, label=f'{k}^')
        ax[0].axhline(r['true'][k], color=c, ls='--', lw=0.8)
    ax[0].set_title('identification (frame clamped): estimates, true values dashed')
    ax[0].set_xlabel('t [s]')
    ax[0].legend(loc='lower right')
    ax[1].plot(g[:, 0], g[:, 3], lw=0.6, label="spinner speed theta' (truth)")
    ax[1].plot(s[:, 0], s[:, 2], lw=1.0, color='k', ls='--', label='omega_d')
    ax[1].axvline(t_ctl0, color='grey', lw=0.8)
    ax[1].set_ylabel('[rad/s]')
    ax[1].set_xlabel('t [s]')
    ax[1].legend(loc='lower right', fontsize=8)
    ax[1].set_title('spinner speed: identification, then control')
    m = g[:, 0] >= t_ctl0
    ax[2].plot(g[m, 0], (g[m, 1] - cfg.body.S_f) * 100, lw=0.8, label='y_m - S_f')
    ap = M.apex_sequence(g[m, 0], g[m, 1], g[m, 2] > 0.5)
    ax[2].plot(ap['t_apex'], (ap['y_apex'] - cfg.body.S_f) * 100, 'r.', ms=4, label='apexes')
    ax[2].axhline(0.0, color='k', lw=0.6)
    ax[2].axvspan(t_end - STEADY_WINDOW, t_end, color='C2', alpha=0.1, label='steady window')
    ax[2].set_ylabel('foot clearance [cm]')
    ax[2].set_xlabel('t [s]')
    ax[2].set_title(f'control (omega_d = {r["omega_d"]:g} rad/s): steady jump height '
                    f'{r["steady_clearance_mean_m"] * 100:.2f} cm')
    ax[2].legend(loc='lower right', fontsize=8)
    mm = s[:, 0] >= t_ctl0
    ax[3].plot(s[mm, 0], s[mm, 7], lw=0.6, label='duty')
    ax[3].plot(s[mm, 0], s[mm, 8], lw=0.6, label='spring compensator term')
    ax[3].set_ylabel('[%]')
    ax[3].set_xlabel('t [s]')
    ax[3].legend(loc='lower right', fontsize=8)
    ax[3].set_title('PWM command (iajr/controller_state)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write_summary(path, r):
    import yaml

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (np.floating, float)):
            return float(v)
        if isinstance(v, (np.integer,)):
            return int(v)
        return v
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('# iajr demo results (python -m iajr_control.demo)\n')
        yaml.safe_dump(clean(r), fh, sort_keys=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='iajr-demo', description=__doc__.split('\n\n')[0])
    ap.add_argument('--robot', default='basketball')
    ap.add_argument('--out', default='out/demo', help='output directory (default out/demo)')
    ap.add_argument('--identify', type=float, default=15.0,
                    help='identification time [s simulated] (default 15)')
    ap.add_argument('--control', type=float, default=20.0,
                    help='control time [s simulated] (default 20)')
    a = ap.parse_args(argv)
    if a.identify <= 0 or a.control <= STEADY_WINDOW:
        ap.error(f'--identify must be > 0 and --control > {STEADY_WINDOW:g} s')

    def on_term(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    try:
        r = run_demo(a.robot, a.out, a.identify, a.control)
    except KeyboardInterrupt:
        _say('interrupted: nodes stopped')
        return 130
    except RuntimeError as exc:
        _say(f'FAILED: {exc}')
        return 1
    return 0 if r.get('clean_exit') else 1


if __name__ == '__main__':
    sys.exit(main())
