"""End to end: the basketball robot under the control node over the emulated serial line
(emulated Due with the firmware core -> pty -> bridge node -> control node -> bridge -> pty)
reaches a steady jump height within 5 % of the same run with the sim node.

Both runs: config/basketball.yaml, control mode (FL + spring compensator, thesis 3.3-3.4) with
the true spinner coefficients (iajr_control.plant.spinner_plant) as the identification file, RC
not required, 15 s from rest. The sim run is lock-stepped on simulated time (deterministic,
fast); the hardware-path run is in real time, as it must be. Jump height = spring-foot clearance
at the apex, y_apex - S_f, from each run's ground truth (the emulator's physics, the sim node's
iajr/ground_truth), averaged over the apexes of the last 3 s. About 17 s, nearly all of it the
real-time run.
"""
import math
import os
import random
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS 2 environment (source env.sh)")

from bridge_testing import CONFIG, basketball, make_due  # noqa: E402,F401

from rclpy.context import Context  # noqa: E402

pytestmark = pytest.mark.ros

control_node = pytest.importorskip("iajr_control.control_node",
                                   reason="the control node (iajr_control) is not there yet")
sim_node = pytest.importorskip("iajr_sim.sim_node",
                               reason="the sim node (iajr_sim) is not there yet")

from iajr_control.identification import Identification, save_identification  # noqa: E402
from iajr_control.metrics import apex_sequence  # noqa: E402
from iajr_control.plant import spinner_plant  # noqa: E402
from iajr_hw_bridge.bridge_node import BridgeNode  # noqa: E402

DURATION = 15.0      # [s] the limit cycle has settled by ~12 s
WINDOW = 3.0         # [s] apexes averaged at the end
DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(150, 230))


def _context(args):
    ctx = Context()
    old = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"      # in-process only: no cross-talk
    try:
        rclpy.init(context=ctx, domain_id=DOMAIN, args=args)
    finally:
        if old is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = old
    return ctx


def _args(overrides):
    out = ["--ros-args", "--params-file", str(CONFIG)]
    for k, v in overrides.items():
        v = ("true" if v else "false") if isinstance(v, bool) else v
        out += ["-p", f"{k}:={v}"]
    return out


def _executor(ctx):
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=ctx)


def _clearance(t, y, contact):
    cfg = basketball()
    ap = apex_sequence(np.asarray(t), np.asarray(y), np.asarray(contact, dtype=bool))
    last = ap["t_apex"] >= t[-1] - WINDOW
    return ap["y_apex"][last] - cfg.body.S_f, ap


@pytest.fixture
def ident_file(tmp_path):
    pl = spinner_plant(basketball())
    path = tmp_path / "ident.yaml"
    save_identification(path, Identification(a2=pl.a2, a3=pl.a3, a4=pl.a4, a1=pl.a1,
                                             robot="basketball", estimator="true values"))
    return path


CONTROL = {"control_node.mode": "control", "control_node.rc.required": False}


def run_sim_node(ident_file):
    from iajr_msgs.msg import GroundTruth
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    ctx = _context(_args({**CONTROL, "control_node.identification_file": str(ident_file),
                          "sim_node.sim_time": True, "sim_node.lockstep_timeout": 5.0}))
    nodes = []
    try:
        sim = sim_node.SimNode(context=ctx)
        nodes.append(sim)
        ctl = control_node.ControlNode(context=ctx, parameter_overrides=[
            rclpy.parameter.Parameter("use_sim_time", value=True)])
        nodes.append(ctl)
        mon = rclpy.create_node("e2e_monitor", context=ctx)
        nodes.append(mon)
        rec = []
        mon.create_subscription(
            GroundTruth, "iajr/ground_truth",
            lambda m: rec.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                  m.body_height, m.in_contact, m.spinner_velocity)),
            QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE))
        ex = _executor(ctx)
        for n in nodes:
            ex.add_node(n)
        deadline = time.monotonic() + 120.0
        while not rec or rec[-1][0] < DURATION:
            assert time.monotonic() < deadline, "sim run stuck"
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        return np.array(rec)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def run_over_serial(ident_file, due):
    rec = []
    due.add_tick_hook(lambda d: rec.append((d.t, d.hw.sim.x[0], d.hw.sim.mode == "contact",
                                            d.hw.sim.x[3])))
    ctx = _context(_args({**CONTROL, "control_node.identification_file": str(ident_file),
                          "bridge_node.port": due.link}))
    nodes = []
    try:
        bridge = BridgeNode(context=ctx)
        nodes.append(bridge)
        ex = _executor(ctx)
        ex.add_node(bridge)
        deadline = time.monotonic() + 3.0
        while bridge.link.state.value != "linked":
            assert time.monotonic() < deadline, "bridge did not link"
            ex.spin_once(timeout_sec=0.01)
        t0 = due.t
        ctl = control_node.ControlNode(context=ctx)
        nodes.append(ctl)
        ex.add_node(ctl)
        while due.t < t0 + DURATION:
            ex.spin_once(timeout_sec=0.05)
        diag = bridge.link.diagnostics()
        ex.shutdown()
        a = np.array([r for r in list(rec) if r[0] >= t0])
        a[:, 0] -= t0
        return a, diag, bridge.latency_ns
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_jump_height_over_emulated_serial_matches_the_sim_node_within_5_percent(
        ident_file, make_due):
    sim = run_sim_node(ident_file)
    h_sim, ap_sim = _clearance(sim[:, 0], sim[:, 1], sim[:, 2] > 0.5)
    due = make_due()
    hw, diag, latency = run_over_serial(ident_file, due)
    h_hw, ap_hw = _clearance(hw[:, 0], hw[:, 1], hw[:, 2] > 0.5)
    # both runs jump and have settled: several apexes in the window, all alike
    assert len(h_sim) >= 8 and len(h_hw) >= 8
    assert h_sim.mean() > 0.01
    assert np.ptp(h_sim) < 0.05 * h_sim.mean() and np.ptp(h_hw) < 0.1 * h_hw.mean()
    rel = abs(h_hw.mean() - h_sim.mean()) / h_sim.mean()
    print(f"steady clearance: sim node {h_sim.mean() * 1000:.2f} mm, over emulated serial "
          f"{h_hw.mean() * 1000:.2f} mm ({rel * 100:.2f} %); link {diag['frames_good']} frames, "
          f"{diag['frames_bad']} bad, {diag['seq_drops']} drops")
    assert rel <= 0.05
    # the spinner tracked omega_d in both (the controller saw the same robot)
    w_sim = sim[sim[:, 0] > DURATION - WINDOW, 3].mean()
    w_hw = hw[hw[:, 0] > DURATION - WINDOW, 3].mean()
    assert w_hw == pytest.approx(w_sim, rel=0.02)
    # a healthy link all the way
    assert diag["frames_bad"] == 0 and diag["sessions"] == 1
    assert diag["commands_sent"] > 0.9 * DURATION * 100
