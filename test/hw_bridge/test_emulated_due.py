"""The emulated Due over a real pty, talked to with pyserial + protocol.HostSession only (no
bridge code): it answers as the firmware core does, runs the physics in real time with the
core's output, its watchdog stops the motor within 100 ms, and unplug/replug and the command
line (signals, clean exit, bad config) behave as documented."""
import math
import os
import signal
import subprocess
import sys
import time

import pytest
import serial

from bridge_testing import CONFIG, REPO, basketball, make_due, wait_until  # noqa: F401

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.emulated_due import EmulatedDue


class Host:
    """A minimal host: pyserial port + HostSession, pumped by the test thread."""

    def __init__(self, port):
        self.ser = serial.Serial(port, p.DEFAULT_BAUD, timeout=0, exclusive=True)
        self.ser.reset_input_buffer()
        self.s = p.HostSession()
        self.frames = []
        self.ser.write(self.s.start(self.now()))

    @staticmethod
    def now():
        return time.monotonic_ns() // 1000

    def pump(self, seconds, command=None, period=0.01):
        end = time.monotonic() + seconds
        next_cmd = time.monotonic()
        while time.monotonic() < end:
            data = self.ser.read(4096)
            frames, reply = self.s.receive(data, self.now())
            self.frames += [(time.monotonic(), f) for f in frames]
            self.ser.write(reply + self.s.poll(self.now()))
            if command is not None and self.s.linked and time.monotonic() >= next_cmd:
                self.ser.write(self.s.command(command))
                next_cmd += period
            time.sleep(0.001)

    def wait_linked(self, timeout=3.0):
        """Pump until the session is up (a condition, not a fixed time: the machine may be busy)."""
        deadline = time.monotonic() + timeout
        while not self.s.linked and time.monotonic() < deadline:
            self.pump(0.005)
        assert self.s.linked, "no HELLO reply from the emulated Due"
        return self

    def sensors(self):
        return [(t, f.message) for t, f in self.frames if isinstance(f.message, p.SensorFrame)]

    def close(self):
        self.ser.close()


def test_handshake_streaming_and_commands_move_the_robot(make_due):
    due = make_due()
    host = Host(due.port)
    host.wait_linked()
    try:
        host.pump(0.3)
        assert host.s.linked and host.s.device_hello.name == "iajr-due"
        assert host.s.device_hello.counts_per_rev == 4096
        # at rest on its spring: contact closed, IR distance = body height (eq 5.1), 12.6 V
        rest = host.sensors()[-1][1]
        gt = due.ground_truth()
        ir = basketball().sensors.ir
        assert rest.has(p.SensorFlag.CONTACT) and gt["in_contact"]
        assert ir.b + ir.m / rest.ir_adc == pytest.approx(gt["body_height"], abs=0.001)
        assert rest.battery_mv == 12600 and rest.has(p.SensorFlag.RC_LOST)
        assert rest.duty_cp == 0 and not rest.has(p.SensorFlag.CMD_SEEN)
        host.pump(0.5, command=50.0)
        sensors = host.sensors()
        dt = [(b.t_us - a.t_us) for (_, a), (_, b) in zip(sensors, sensors[1:])]
        assert len(sensors) >= 70 and set(dt) == {10_000}      # the core's exact 10 ms schedule
        last = sensors[-1][1]
        assert last.duty_cp == 5000 and last.has(p.SensorFlag.MOTOR_ACTIVE)
        # the physics runs on the core's output: the spinner turns, the encoder follows it
        gt = due.ground_truth()
        assert gt["duty_applied"] == 50.0 and gt["spinner_velocity"] > 3.0
        assert last.has(p.SensorFlag.INDEX_SEEN)     # powered up on the index (theta = 0)
        assert last.encoder_angle(4096) == pytest.approx(gt["spinner_angle"], abs=0.5)
    finally:
        host.close()


def test_watchdog_brings_the_output_to_zero_within_100_ms_of_the_last_command(make_due):
    due = make_due()
    trace = []
    due.add_tick_hook(lambda d: trace.append((d.t, d.core.motor_duty_cp if d.core else 0,
                                              d.core.status().cmd_accepted if d.core else 0,
                                              d.hw.applied_duty())))
    host = Host(due.port)
    host.wait_linked()
    try:
        host.pump(0.3, command=40.0)
        host.pump(0.3)                      # heartbeats only: they do not feed the watchdog
    finally:
        host.close()
    accepted = [t for (t, _, n, _), (_, _, n0, _) in zip(trace[1:], trace) if n > n0]
    t_last = accepted[-1]
    driving = [(t, cp, u) for t, cp, _, u in trace if t <= t_last]
    assert driving[-1][1] == 4000 and driving[-1][2] == 40.0
    t_zero = next(t for t, cp, _, u in trace if t > t_last and cp == 0 and u == 0.0)
    assert 0.099 <= t_zero - t_last <= 0.1011
    assert all(u == 0.0 for t, _, _, u in trace if t >= t_zero)   # physics sees 0 % too
    assert due.core.status().watchdog_trips >= 1


def test_unplug_powers_off_and_replug_boots_a_fresh_core(make_due):
    due = make_due()
    host = Host(due.port)
    host.wait_linked()
    host.pump(0.3, command=60.0)
    assert due.snapshot()["duty_percent"] == 60.0
    due.unplug()
    assert not os.path.exists(due.link) and due.snapshot()["duty_percent"] == 0.0
    with pytest.raises(serial.SerialException):
        wait_until(lambda: host.ser.read(4096) is None, 1.0)   # what a USB unplug looks like
    host.close()
    assert wait_until(lambda: due.t > 0.5, 2.0)
    due.replug()
    assert os.path.realpath(due.link) == due.device_path
    host = Host(due.port)
    host.wait_linked()
    try:
        host.pump(0.2)
        assert host.s.linked and host.s.device_hello.reset_cause_name == "power-on"
        first = host.sensors()[0][1]
        # a new boot: its clock restarted, no command of the old session survives
        assert first.t_us < 300_000 and not first.has(p.SensorFlag.CMD_SEEN)
        assert first.duty_cp == 0 and due.stats["boots"] == 2
    finally:
        host.close()


def test_unplug_without_power_keeps_the_core_running_until_its_link_timeout(make_due):
    due = make_due()
    host = Host(due.port)
    host.wait_linked()
    host.pump(0.2, command=30.0)
    host.close()
    due.unplug(power_off=False)
    t0 = due.t
    assert wait_until(lambda: due.snapshot()["state"] == "waiting", 2.0)
    assert due.t - t0 < 1.2 and due.snapshot()["duty_percent"] == 0.0
    assert due.stats["boots"] == 1 and due.core.status().link_losses == 1


def test_garbage_from_the_line_reaches_the_host_and_frames_survive(make_due):
    due = make_due()
    host = Host(due.port)
    host.wait_linked()
    try:
        host.pump(0.1)
        for k in range(20):
            due.inject_to_host(bytes([(k * 37 + i * 11) % 256 for i in range(50)]))
            host.pump(0.01)
        n0 = len(host.sensors())
        host.pump(0.2)
        assert host.s.decoder.stats.frames_bad > 0
        assert len(host.sensors()) - n0 >= 15 and host.s.linked
    finally:
        host.close()


def test_constructor_refuses_bad_settings():
    with pytest.raises(ValueError, match="tick_s"):
        EmulatedDue(basketball(), tick_s=0.5)
    with pytest.raises(ValueError, match="RC"):
        EmulatedDue(basketball(), rc_us=[1500] * 5)


# ---------------------------------------------------------------------- command line
def _kill_group(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(5)


@pytest.fixture
def cli(tmp_path, firmware_lib):
    procs = []

    def start(*args):
        proc = subprocess.Popen([sys.executable, "-m", "iajr_hw_bridge.emulated_due", *args],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True, cwd=REPO)
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        _kill_group(proc)


def test_command_line_prints_the_device_unplugs_on_signals_and_exits_cleanly(cli, tmp_path):
    link = str(tmp_path / "due")
    truth = tmp_path / "truth.csv"
    proc = cli("--config", str(CONFIG), "--link", link, "--status-period", "0",
               "--ground-truth", str(truth), "--ros-args", "-p", "x:=1")
    line = proc.stdout.readline()
    assert line.startswith("emulated Due ready on /dev/") and f"pid {proc.pid}" in line
    dev = line.split(" on ")[1].split()[0]
    assert os.path.realpath(link) == dev
    host = Host(link)
    host.wait_linked()
    host.pump(0.1)
    assert host.s.linked
    os.kill(proc.pid, signal.SIGUSR1)
    assert wait_until(lambda: not os.path.lexists(link), 2.0)
    host.close()
    os.kill(proc.pid, signal.SIGUSR2)
    assert wait_until(lambda: os.path.exists(link), 2.0)
    host = Host(link)
    host.wait_linked()
    host.pump(0.1)
    assert host.s.linked
    host.close()
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(5) == 0
    out = proc.stdout.read()
    assert "unplugged" in out and "plugged in" in out and "stopped" in out
    assert not os.path.lexists(link)
    # the ground truth at 100 Hz: the robot at rest on its spring the whole time
    rows = truth.read_text().splitlines()
    assert rows[0] == "t,body_height,in_contact,spinner_angle,spinner_velocity,duty_percent"
    t = [float(r.split(",")[0]) for r in rows[1:]]
    assert len(t) >= 20 and all(abs((b - a) - 0.01) < 1e-6 for a, b in zip(t, t[1:]))
    y = {round(float(r.split(",")[1]), 4) for r in rows[1:]}
    assert y == {round(basketball().body.S_f - 9.81 * 1.8 / 1182.0, 4)}


def test_command_line_refuses_a_bad_config_naming_the_parameter(cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(CONFIG.read_text().replace("k: 1182.0", "k: -5.0"))
    proc = cli("--config", str(bad))
    assert proc.wait(20) == 2
    err = proc.stderr.read()
    assert "body.k" in err and "Traceback" not in err
