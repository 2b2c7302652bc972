"""End to end: the basketball robot under the control node over the emulated serial line reaches
a steady jump height within 5 % of the same run with the sim node.

Hardware path, in real time, each in its own process as in use: ``emulated_due`` (iajr_sim
physics + the firmware core behind a pty) <-> ``ros2 run iajr_hw_bridge bridge_node`` <->
``ros2 run iajr_control control_node``. Reference: sim node + control node in this process,
lock-stepped on simulated time (deterministic, fast). Both: config/basketball.yaml, control mode
(FL + spring compensator, thesis 3.3-3.4) with the true spinner coefficients
(iajr_control.plant.spinner_plant) as the identification file, RC not required, 15 s from the
first command. The bridge stamps the frames at the device's sample times; with arrival-time
stamps the controller's speed (d angle / d stamp) is noisy and the apexes scatter by several mm.

Jump height = spring-foot clearance at the apex, y_apex - S_f, from each run's ground truth (the
sim node's iajr/ground_truth; the emulator's --ground-truth CSV, which the bridge never sees);
the steady value is the median over the apexes of the last 3 s. About 20 s, nearly all of it the
real-time run. The subprocesses run in their own process groups, killed in the finalizer, on
this test's ROS domain with discovery limited to localhost.
"""
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS 2 environment (source env.sh)")

from bridge_testing import CONFIG, REPO, basketball  # noqa: E402

from rclpy.context import Context  # noqa: E402

pytestmark = pytest.mark.ros

control_node = pytest.importorskip("iajr_control.control_node",
                                   reason="the control node (iajr_control) is not there yet")
sim_node = pytest.importorskip("iajr_sim.sim_node",
                               reason="the sim node (iajr_sim) is not there yet")

from iajr_control.identification import Identification, save_identification  # noqa: E402
from iajr_control.metrics import apex_sequence  # noqa: E402
from iajr_control.plant import spinner_plant  # noqa: E402

DURATION = 15.0      # [s] the limit cycle has settled by ~12 s
WINDOW = 3.0         # [s] apexes at the end
DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(150, 230))
CONTROL = {"control_node.mode": "control", "control_node.rc.required": False}


def _args(overrides):
    out = ["--ros-args", "--params-file", str(CONFIG)]
    for k, v in overrides.items():
        v = ("true" if v else "false") if isinstance(v, bool) else v
        out += ["-p", f"{k}:={v}"]
    return out


def _clearance(t, y, contact):
    cfg = basketball()
    ap = apex_sequence(np.asarray(t), np.asarray(y), np.asarray(contact, dtype=bool))
    last = ap["t_apex"] >= t[-1] - WINDOW
    return ap["y_apex"][last] - cfg.body.S_f


@pytest.fixture
def ident_file(tmp_path):
    pl = spinner_plant(basketball())
    path = tmp_path / "ident.yaml"
    save_identification(path, Identification(a2=pl.a2, a3=pl.a3, a4=pl.a4, a1=pl.a1,
                                             robot="basketball", estimator="true values"))
    return path


# ---------------------------------------------------------------------- reference: sim node
def run_sim_node(ident_file):
    from iajr_msgs.msg import GroundTruth
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    ctx = Context()
    old = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"      # in-process only: no cross-talk
    try:
        rclpy.init(context=ctx, domain_id=DOMAIN, args=_args({
            **CONTROL, "control_node.identification_file": str(ident_file),
            "sim_node.sim_time": True, "sim_node.lockstep_timeout": 5.0}))
    finally:
        if old is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = old
    nodes = []
    try:
        nodes.append(sim_node.SimNode(context=ctx))
        nodes.append(control_node.ControlNode(context=ctx, parameter_overrides=[
            rclpy.parameter.Parameter("use_sim_time", value=True)]))
        mon = rclpy.create_node("e2e_monitor", context=ctx)
        nodes.append(mon)
        rec = []
        mon.create_subscription(
            GroundTruth, "iajr/ground_truth",
            lambda m: rec.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                  m.body_height, m.in_contact, m.spinner_velocity, m.duty_applied)),
            QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE))
        ex = EventsExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        deadline = time.monotonic() + 120.0
        t0 = None
        while t0 is None or rec[-1][0] < t0 + DURATION:
            assert time.monotonic() < deadline, "sim run stuck"
            ex.spin_once(timeout_sec=0.05)
            if t0 is None and rec and rec[-1][4] != 0.0:
                t0 = rec[-1][0]
        ex.shutdown()
        a = np.array(rec)
        a = a[a[:, 0] >= t0]
        a[:, 0] -= t0
        return a
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


# ---------------------------------------------------------------------- hardware path
class Proc:
    """A process in its own session; stdout+stderr lines collected by a thread."""

    def __init__(self, cmd, env):
        self.popen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, env=env, cwd=REPO, start_new_session=True)
        self.lines = []
        self.cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.popen.stdout:
            with self.cond:
                self.lines.append(line.rstrip("\n"))
                self.cond.notify_all()

    def wait_for(self, text, timeout):
        deadline = time.monotonic() + timeout
        with self.cond:
            while not any(text in ln for ln in self.lines):
                left = deadline - time.monotonic()
                assert left > 0 and self.popen.poll() is None, \
                    f"{text!r} not seen:\n" + "\n".join(self.lines[-20:])
                self.cond.wait(left)

    def stop(self, sig=signal.SIGINT, grace=5.0):
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, sig)
                self.popen.wait(grace)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.popen.wait(5)
        return self.popen.returncode


@pytest.fixture
def procs():
    started = []
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")

    def start(cmd):
        p = Proc(cmd, env)
        started.append(p)
        return p
    yield start
    for p in reversed(started):
        p.stop(signal.SIGKILL, 0.0)


def _covered(truth, seconds):
    """The ground-truth CSV (written as the emulator goes) spans ``seconds`` of control."""
    t0 = None
    try:
        lines = truth.read_text().splitlines()[1:]
    except OSError:
        return False
    for ln in lines:
        f = ln.split(",")
        if len(f) == 6 and t0 is None and float(f[5]) != 0.0:
            t0 = float(f[0])
        if t0 is not None and len(f) == 6 and float(f[0]) >= t0 + seconds:
            return True
    return False


def run_over_serial(ident_file, tmp_path, procs):
    link = str(tmp_path / "due")
    truth = tmp_path / "truth.csv"
    due = procs([sys.executable, "-m", "iajr_hw_bridge.emulated_due", "--config", str(CONFIG),
                 "--link", link, "--ground-truth", str(truth), "--status-period", "0"])
    due.wait_for("emulated Due ready on ", 20.0)
    bridge = procs(["ros2", "run", "iajr_hw_bridge", "bridge_node",
                    *_args({"bridge_node.port": link})])
    bridge.wait_for("linked to 'iajr-due'", 20.0)
    ctl = procs(["ros2", "run", "iajr_control", "control_node",
                 *_args({**CONTROL, "control_node.identification_file": str(ident_file)})])
    # the real-time run: until the emulator's record covers DURATION from the first command
    deadline = time.monotonic() + DURATION + 20.0
    while not _covered(truth, DURATION + 0.2):
        assert time.monotonic() < deadline, "the run did not get going:\n" + "\n".join(
            ctl.lines[-20:])
        time.sleep(0.2)
    assert ctl.stop() == 0            # SIGINT: the controller's safe stop (0 %)
    assert bridge.stop() == 0         # SIGINT: 0 % to the device, port closed
    assert due.stop(signal.SIGTERM) == 0
    log = "\n".join(bridge.lines)
    a = np.loadtxt(truth, delimiter=",", skiprows=1)
    driven = np.nonzero(a[:, 5] != 0.0)[0]
    t0, t_last = a[driven[0], 0], a[driven[-1], 0]
    assert t_last >= t0 + DURATION, "the controller stopped before the run was over"
    a = a[(a[:, 0] >= t0) & (a[:, 0] <= t0 + DURATION)]
    a[:, 0] -= t0
    return a, log


@pytest.mark.slow      # ~20 s: 15 s of real time for the limit cycle to settle (see above)
def test_jump_height_over_emulated_serial_matches_the_sim_node_within_5_percent(
        ident_file, tmp_path, procs, firmware_lib):
    sim = run_sim_node(ident_file)
    h_sim = _clearance(sim[:, 0], sim[:, 1], sim[:, 2] > 0.5)
    hw, bridge_log = run_over_serial(ident_file, tmp_path, procs)
    h_hw = _clearance(hw[:, 0], hw[:, 1], hw[:, 2] > 0.5)
    # both runs jump and have settled: a dozen apexes in the window, alike
    assert len(h_sim) >= 8 and len(h_hw) >= 8
    sim_h, hw_h = np.median(h_sim), np.median(h_hw)
    assert sim_h > 0.01 and np.ptp(h_sim) < 0.05 * sim_h
    q25, q75 = np.percentile(h_hw, [25, 75])
    rel = abs(hw_h - sim_h) / sim_h
    print(f"steady clearance (median of {len(h_sim)}/{len(h_hw)} apexes): sim node "
          f"{sim_h * 1000:.2f} mm, over emulated serial {hw_h * 1000:.2f} mm ({rel * 100:.2f} %, "
          f"IQR {(q75 - q25) * 1000:.2f} mm)")
    assert rel <= 0.05
    assert q75 - q25 < 0.15 * hw_h
    # the spinner tracked omega_d in both (the controller saw the same robot)
    w_sim = sim[sim[:, 0] > DURATION - WINDOW, 3].mean()
    w_hw = hw[hw[:, 0] > DURATION - WINDOW, 4].mean()
    assert w_hw == pytest.approx(w_sim, rel=0.02)
    # one session all the way; the bridge sent 0 % on its way out
    assert bridge_log.count("linked to 'iajr-due'") == 1
    assert "serial link on" not in bridge_log and "handshaking again" not in bridge_log
    assert "sent 0 % to the device before closing the port" in bridge_log
