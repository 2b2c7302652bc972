"""Helpers for the node-graph tests: sim + control nodes in one process, one executor, on
simulated time (the sim node publishes /clock and runs lock-step), plus a monitor node that
records what a user would see.  Also subprocess helpers for the end-to-end test.

Isolation: a fresh ``rclpy.Context`` per graph, ``domain_id`` from ``ROS_DOMAIN_ID`` (the
test runner sets a random one) and DDS discovery switched OFF while the context is created
(in-process only, so another ROS graph on this machine cannot cross-talk).
"""
from __future__ import annotations

import contextlib
import math
import os
import random
import re
import signal
import subprocess
import threading
import time
from typing import Dict, List, Optional

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
CONFIG = os.path.join(ROOT, 'config')
_DOMAIN = os.environ.get('ROS_DOMAIN_ID') or str(random.randint(1, 100))


def domain_id() -> int:
    return int(os.environ.get('ROS_DOMAIN_ID', _DOMAIN))


@contextlib.contextmanager
def _env(**kv):
    old = {k: os.environ.get(k) for k in kv}
    os.environ.update({k: str(v) for k, v in kv.items()})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def new_context() -> Context:
    ctx = Context()
    with _env(ROS_AUTOMATIC_DISCOVERY_RANGE='OFF'):
        rclpy.init(context=ctx, domain_id=domain_id())
    return ctx


def ros_args(robot: str, overrides: Dict[str, object]) -> List[str]:
    args = ['--ros-args', '--params-file', os.path.join(CONFIG, f'{robot}.yaml')]
    for k, v in overrides.items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            v = '[' + ', '.join(repr(float(x)) for x in v) + ']'
        elif isinstance(v, str) and v == '':
            v = '""'
        args += ['-p', f'{k}:={v}']
    return args


def make_executor(context):
    from iajr_sim.ros_interface import make_executor as node_executor
    return node_executor(context=context)


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class Graph:
    """sim_node + control_node (+ a monitor) on simulated time in one process/executor."""

    def __init__(self, robot: str = 'basketball', sim: Optional[dict] = None,
                 control: Optional[dict] = None, with_control: bool = True,
                 monitor_sim_time: bool = True):
        from iajr_control.control_node import ControlNode
        from iajr_sim.sim_node import SimNode
        self.ctx = new_context()
        self.robot = robot
        self.nodes = []
        try:
            so = {'sim_node.sim_time': True, 'sim_node.lockstep_timeout': 5.0}
            so.update(sim or {})
            self.sim = SimNode(context=self.ctx, cli_args=ros_args(robot, so))
            self.nodes.append(self.sim)
            self.ctl = None
            if with_control:
                co = {'use_sim_time': True, 'control_node.rc.required': False}
                co.update(control or {})
                self.ctl = ControlNode(context=self.ctx, cli_args=ros_args(robot, co))
                self.nodes.append(self.ctl)
            self.mon = Node('test_monitor', context=self.ctx, parameter_overrides=[
                Parameter('use_sim_time', value=monitor_sim_time)])
            self.nodes.append(self.mon)
        except Exception:
            self.close()
            raise
        self.gt: List[tuple] = []
        self.state: List[object] = []
        self.pwm: List[tuple] = []
        from iajr_msgs.msg import ControllerState, GroundTruth, PwmCommand
        q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.mon.create_subscription(GroundTruth, 'iajr/ground_truth', self._on_gt, q)
        self.mon.create_subscription(ControllerState, 'iajr/controller_state',
                                     self.state.append, q)
        self.mon.create_subscription(PwmCommand, 'iajr/pwm_cmd', lambda m: self.pwm.append(
            (stamp_s(m.header.stamp), m.duty)), q)
        self.ex = make_executor(self.ctx)
        for n in self.nodes:
            self.ex.add_node(n)

    def joy(self, axes=None, buttons=None, period: float = 0.02):
        """Publish ``sensor_msgs/Joy`` on iajr/rc every ``period`` s of the monitor's clock
        (simulated time); ``joy(None)`` stops (an RC loss).  Returns the sent-times list."""
        from sensor_msgs.msg import Joy
        from iajr_sim.ros_interface import sensor_qos
        if not hasattr(self, '_joy_pub'):
            self._joy_pub = self.mon.create_publisher(Joy, 'iajr/rc', sensor_qos())
            self._joy_msg = None
            self.joy_sent: List[float] = []

            def tick():
                if self._joy_msg is not None:
                    self._joy_msg.header.stamp = self.mon.get_clock().now().to_msg()
                    self._joy_pub.publish(self._joy_msg)
                    self.joy_sent.append(self.mon.get_clock().now().nanoseconds * 1e-9)
            self._joy_timer = self.mon.create_timer(period, tick)
        if axes is None:
            self._joy_msg = None
        else:
            self._joy_msg = Joy(axes=[float(a) for a in axes],
                                buttons=[int(b) for b in buttons])
        return self.joy_sent

    def _on_gt(self, m):
        self.gt.append((stamp_s(m.header.stamp), m.body_height, m.in_contact,
                        m.spinner_velocity, m.duty_applied, m.spinner_angle, m.mode))

    # ---- running ---------------------------------------------------------------------------
    def spin(self, seconds: float = 0.05):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def run_until(self, t: float, wall_timeout: float = 90.0):
        """Spin until the simulation has reached ``t`` [s] and the monitor has its frame."""
        end = time.monotonic() + wall_timeout
        while self.sim.hw.t < t - 1e-9 or not self.gt or self.gt[-1][0] < t - 1e-6:
            if time.monotonic() > end:
                raise AssertionError(f'simulation stuck at t = {self.sim.hw.t:.3f} s '
                                     f'(wanted {t} s; lock-step timeouts '
                                     f'{self.sim.n_lockstep_timeouts})')
            self.ex.spin_once(timeout_sec=0.05)
        # let the controller's state for the last frame arrive too
        for _ in range(20):
            if self.ctl is None or (self.state and stamp_s(self.state[-1].header.stamp)
                                    >= self.gt[-1][0] - 1e-6):
                break
            self.ex.spin_once(timeout_sec=0.01)

    def until(self, predicate, wall_timeout: float = 10.0):
        end = time.monotonic() + wall_timeout
        while not predicate():
            if time.monotonic() > end:
                raise AssertionError('condition not met in time')
            self.ex.spin_once(timeout_sec=0.02)

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        cli = self.mon.create_client(srv_type, name)
        try:
            end = time.monotonic() + timeout
            while not cli.service_is_ready():
                if time.monotonic() > end:
                    raise AssertionError(f'service {name} not available')
                self.ex.spin_once(timeout_sec=0.02)
            fut = cli.call_async(request)
            self.until(fut.done, timeout)
            return fut.result()
        finally:
            self.mon.destroy_client(cli)

    def set_parameters(self, node_name: str, params: List[Parameter], timeout: float = 10.0):
        """Through the node's parameter service, as ``ros2 param set`` would."""
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.mon, node_name)
        end = time.monotonic() + timeout
        while not client.services_are_ready():
            if time.monotonic() > end:
                raise AssertionError(f'parameter services of {node_name} not available')
            self.ex.spin_once(timeout_sec=0.02)
        fut = client.set_parameters(params)
        self.until(fut.done, timeout)
        return fut.result().results

    def close(self):
        ex = getattr(self, 'ex', None)
        if ex is not None:
            ex.shutdown()
        for n in getattr(self, 'nodes', []):
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        rclpy.try_shutdown(context=self.ctx)

    # ---- records ---------------------------------------------------------------------------
    def gt_arrays(self):
        import numpy as np
        a = np.array([r[:6] for r in self.gt], dtype=float)
        return {'t': a[:, 0], 'y': a[:, 1], 'contact': a[:, 2] > 0.5, 'w': a[:, 3],
                'duty': a[:, 4], 'theta': a[:, 5]}


# ---- subprocesses (end-to-end test) ---------------------------------------------------------
def kill_group(proc: subprocess.Popen, grace: float = 5.0) -> Optional[int]:
    """SIGINT the process group, SIGKILL what is left after ``grace`` s; returns the leader's
    exit code (None if it had to be killed)."""
    rc = proc.poll()
    if rc is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        try:
            rc = proc.wait(grace)
        except subprocess.TimeoutExpired:
            rc = None
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(2)
    return rc


class Proc:
    """A process in its own session with stdout+stderr collected by a thread."""

    def __init__(self, cmd, env=None):
        self.cmd = cmd
        self.popen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, env=env, cwd=ROOT, start_new_session=True,
                                      bufsize=1)
        self.lines: List[str] = []
        self._cond = threading.Condition()
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        for line in self.popen.stdout:
            with self._cond:
                self.lines.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for(self, pattern: str, timeout: float = 20.0, count: int = 1) -> List[str]:
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                hits = [ln for ln in self.lines if rx.search(ln)]
                if len(hits) >= count:
                    return hits
                left = end - time.monotonic()
                if left <= 0 or (self.popen.poll() is not None and not self._t.is_alive()):
                    raise AssertionError(f'{pattern!r} x{count} not seen within {timeout} s '
                                         f'from {self.cmd}:\n' + '\n'.join(self.lines[-30:]))
                self._cond.wait(min(left, 0.2))

    def stop(self, grace: float = 5.0) -> Optional[int]:
        rc = kill_group(self.popen, grace)
        self._t.join(3)
        return rc

    @property
    def output(self) -> str:
        return '\n'.join(self.lines)


__all__ = ['Graph', 'Proc', 'kill_group', 'ros_args', 'new_context', 'domain_id', 'stamp_s',
           'make_executor', 'ROOT', 'CONFIG', 'math']
