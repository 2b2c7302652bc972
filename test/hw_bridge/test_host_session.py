"""protocol.HostSession (the bridge's I/O-free session logic) against the firmware core."""
import pytest

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.firmware_core import FirmwareCore


class Wire:
    """HostSession <-> FirmwareCore with a shared clock, in 1 ms steps."""

    def __init__(self, **session_kw):
        self.core = FirmwareCore(start_time_us=0)
        self.s = p.HostSession(**session_kw)
        self.now = 0
        self.frames = []
        self.core.feed(self.s.start(self.now))

    def run(self, ms, command=None):
        for _ in range(ms):
            self.now += 1000
            self.core.advance(1000, 1000)
            frames, reply = self.s.receive(self.core.read(), self.now)
            self.frames += frames
            self.core.feed(reply + self.s.poll(self.now))
            if command is not None and self.now % 10_000 == 0:
                self.core.feed(self.s.command(command))


def test_session_links_streams_and_measures_rtt(firmware_lib):
    w = Wire(expected_counts_per_rev=4096)
    w.run(300, command=25.0)
    assert w.s.linked and w.s.sessions == 1
    assert w.core.motor_duty_percent == 25.0
    d = w.s.diagnostics(w.now)
    assert d["frames_bad"] == 0 and d["seq_drops"] == 0 and d["device"] == "iajr-due"
    assert d["rtt_ms"] is not None and 0 <= d["rtt_ms"] <= 2.0   # one loop period here
    assert d["last_seen_age_s"] <= 0.011
    assert "counts_per_rev_mismatch" not in d
    sensors = [f for f in w.frames if isinstance(f.message, p.SensorFrame)]
    assert len(sensors) >= 29


def test_session_recovers_after_the_device_dropped_the_link(firmware_lib):
    w = Wire()
    w.run(50, command=40.0)
    # the host stops talking for 1.2 s (e.g. a stalled process): the device ends the session
    for _ in range(1200):
        w.now += 1000
        w.core.advance(1000, 1000)
    assert w.core.status().state == 0 and w.core.motor_duty_cp == 0
    w.run(700)                          # the device's HELLO announce is answered
    assert w.s.linked and w.s.sessions == 2 and w.core.status().state == 1
    assert w.core.motor_duty_cp == 0    # nothing stale replayed
    w.run(30, command=-10.0)
    assert w.core.motor_duty_percent == -10.0


def test_session_refuses_bad_commands_and_sends_none_before_linking(firmware_lib):
    s = p.HostSession()
    assert s.command(10.0) == b""       # not linked yet
    with pytest.raises(p.CommandRejected):
        s.command(float("nan"))


def test_counts_per_rev_mismatch_is_reported(firmware_lib):
    w = Wire(expected_counts_per_rev=2000)
    w.run(20)
    assert "device 4096, configured 2000" in w.s.diagnostics(w.now)["counts_per_rev_mismatch"]


def test_version_mismatch_stops_the_session_with_a_clear_error():
    s = p.HostSession()
    s.start(0)
    device = p.Hello(role=p.Role.DEVICE, flags=p.HelloFlag.REFUSED, fw_version=(2, 0, 0),
                     name="iajr-due")
    frames, reply = s.receive(b"\x00" + p.encode_frame(device, 0, version=2), 1000)
    assert frames == [] and reply == b"" and not s.linked
    assert "v2" in str(s.error) and "v1" in str(s.error)
    assert s.poll(10_000_000) == b""    # no HELLO storm towards a mismatched device
    assert "error" in s.diagnostics(1000)
