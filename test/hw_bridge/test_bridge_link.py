"""The bridge's serial link (iajr_hw_bridge.link, no rclpy) against the emulated Due over a real
pty: streaming, commands, unplug/replug with no stale data and no replayed commands, refused
duties never on the wire, garbage and a silent device, mismatches, safe stop."""
import math
import os
import time

import pytest

from bridge_testing import host_duties, make_due, make_link, wait_until  # noqa: F401

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.link import LinkConfig, LinkConfigError, LinkState, health


def linked(link):
    return link.state is LinkState.LINKED


def test_link_streams_at_100_hz_and_commands_drive_the_motor(make_due, make_link):
    due = make_due()
    link, rec = make_link(due.link)
    assert link.wait_for(linked, 2.0)
    assert rec.wait(lambda r: r.count("sensor") >= 30, 2.0)
    assert link.command(35.0) == (True, None)
    assert wait_until(lambda: due.snapshot()["duty_percent"] == 35.0, 0.5)
    assert rec.wait(lambda r: r.sensors()[-1].duty_cp == 3500, 0.5)
    # device timestamps unwrapped, 10 ms apart; the session came before any sensor frame (the
    # device may report a fault, e.g. "RC lost" with no transmitter, before the host's hello)
    kinds = [e[0] for e in rec.events]
    before = kinds[:kinds.index("session")]
    assert set(before) <= {"fault"} and "lost" not in kinds
    assert all(e[2].code == p.FaultCode.RC_LOST for e in rec.of("fault")[:len(before)])
    t_dev = [e[2][1] for e in rec.of("sensor")]
    assert {b - a for a, b in zip(t_dev, t_dev[1:])} == {10_000}
    d = link.diagnostics()
    assert d["frames_bad"] == 0 and d["seq_drops"] == 0 and d["sessions"] == 1
    assert d["device"] == "iajr-due" and d["counts_per_rev"] == 4096
    assert d["rtt_ms"] is not None and 0.0 <= d["rtt_ms"] < 50.0
    assert d["last_sensor_age_s"] < 0.1 and d["battery_v"] == 12.6
    assert health(d) == (1, "linked to iajr-due: RC signal lost")     # no transmitter here
    assert link.hardware_id == f"iajr-due fw 0.1.0 @ {due.link}"


def test_unplug_replug_reports_publishes_nothing_stale_and_streams_again_within_1_s(
        make_due, make_link):
    due = make_due(record_host_bytes=True)
    link, rec = make_link(due.link, reconnect_period_s=0.2)
    assert link.wait_for(linked, 2.0)
    link.command(50.0)
    assert rec.wait(lambda r: r.sensors() and r.sensors()[-1].duty_cp == 5000, 1.0)
    due.unplug()
    assert link.wait_for(lambda l: l.state is LinkState.DISCONNECTED, 1.0)
    n_before = rec.count("sensor")
    d = link.diagnostics()
    assert d["link_state"] == "disconnected" and d["disconnects"] == 1
    assert health(d)[0] == 2 and "not connected" in health(d)[1]
    # commands while the device is away are refused at once, and never replayed later
    assert link.command(80.0) == (False, "not_linked")
    assert wait_until(lambda: due.t > 1.0, 2.0) and rec.count("sensor") == n_before
    host_bytes_before = len(due.host_bytes)
    t_plug = time.monotonic()
    due.replug()
    assert rec.wait(lambda r: r.count("sensor") > n_before, 1.0)
    t_first = [e[1] for e in rec.of("sensor")][n_before]
    assert t_first - t_plug < 1.0
    # order: lost, then a new session, then only its frames; the first one is fresh
    kinds = [e[0] for e in rec.events]
    i_lost = kinds.index("lost")
    assert kinds[i_lost + 1] == "session" and rec.of("session")[1][2][1] == 2
    first = rec.sensors()[n_before]
    assert first.t_us < 500_000 and not first.has(p.SensorFlag.CMD_SEEN) and first.duty_cp == 0
    assert not [d for d in host_duties(due.host_bytes[host_bytes_before:])]   # nothing replayed
    assert due.snapshot()["duty_percent"] == 0.0
    d = link.diagnostics()
    assert d["link_state"] == "linked" and d["sessions"] == 2 and d["connects"] == 2
    assert d["commands_dropped_not_linked"] == 1


def test_refused_duties_never_reach_the_wire_and_zero_is_sent_instead(make_due, make_link):
    due = make_due(record_host_bytes=True)
    link, rec = make_link(due.link)
    assert link.wait_for(linked, 2.0)
    link.command(45.0)
    assert wait_until(lambda: due.snapshot()["duty_percent"] == 45.0, 0.5)
    for bad, reason in ((math.nan, "non_finite"), (math.inf, "non_finite"),
                        (-math.inf, "non_finite"), (100.01, "out_of_range"),
                        (-250.0, "out_of_range"), ("12", "not_a_number"), (None, "not_a_number")):
        assert link.command(bad) == (False, reason)
        assert wait_until(lambda: due.snapshot()["duty_percent"] == 0.0, 0.5), bad
        link.command(45.0)
        assert wait_until(lambda: due.snapshot()["duty_percent"] == 45.0, 0.5)
    duties = host_duties(due.host_bytes)
    assert duties and all(math.isfinite(x) and abs(x) <= 100.0 for x in duties)
    assert duties.count(0.0) == 7
    st = due.core.status()
    assert st.cmd_refused == 0 and st.cmd_clamped == 0     # the device never saw one
    c = link.counters
    assert c["commands_refused"] == 7 and c["refused_non_finite"] == 3
    assert c["refused_out_of_range"] == 2 and c["refused_not_a_number"] == 2


def test_garbage_on_the_line_is_counted_and_streaming_goes_on(make_due, make_link):
    due = make_due()
    link, rec = make_link(due.link)
    assert link.wait_for(linked, 2.0)
    import random
    rng = random.Random(5)
    n0 = rec.count("sensor")
    for _ in range(30):
        due.inject_to_host(rng.randbytes(rng.randrange(1, 200)))
        link.command(20.0)
        time.sleep(0.01)
    assert rec.wait(lambda r: r.count("sensor") >= n0 + 30, 1.0)
    d = link.diagnostics()
    assert d["frames_bad"] > 10 and d["link_state"] == "linked" and d["sessions"] == 1
    assert health(d, {"frames_bad": 0, "seq_drops": 0})[0] == 1    # growing errors warn
    assert due.snapshot()["duty_percent"] == 20.0


def test_a_silent_device_is_detected_and_handshaken_again(make_due, make_link):
    due = make_due()
    link, rec = make_link(due.link, stale_timeout_s=0.1)
    assert link.wait_for(linked, 2.0)
    link.command(30.0)
    assert wait_until(lambda: due.snapshot()["duty_percent"] == 30.0, 0.5)
    due.set_muted(True)                      # the TX wire breaks, the port stays open
    assert link.wait_for(lambda l: l.state is LinkState.CONNECTING, 1.0)
    n = rec.count("sensor")
    assert link.command(30.0) == (False, "not_linked")
    # the device's own watchdog stops the motor (heartbeats and HELLOs do not feed it)
    assert wait_until(lambda: due.snapshot()["duty_percent"] == 0.0, 0.5)
    assert rec.count("sensor") == n
    due.set_muted(False)
    assert link.wait_for(linked, 1.0)
    assert link.counters["stalls"] == 1 and link.counters["sessions"] == 2
    assert rec.wait(lambda r: r.count("sensor") > n, 0.5)


def test_counts_per_rev_mismatch_is_an_error_with_no_data_and_no_commands(make_due, make_link):
    due = make_due()
    link, rec = make_link(due.link, expected_counts_per_rev=2000)
    assert link.wait_for(lambda l: l.state is LinkState.ERROR, 2.0)
    assert link.command(10.0) == (False, "not_linked")
    # the device streams (the host session is up on its side); none of it is passed on
    assert wait_until(lambda: due.core.status().tx_frames >= 20, 1.0)
    assert rec.count("sensor") == 0 and due.snapshot()["duty_percent"] == 0.0
    level, msg = health(link.diagnostics())
    assert level == 2 and "4096" in msg and "2000" in msg and "counts_per_rev" in msg


def test_a_second_opener_is_refused_by_the_lock(make_due, make_link):
    due = make_due()
    link, _ = make_link(due.link)
    assert link.wait_for(linked, 2.0)
    other, rec2 = make_link(due.link)
    assert wait_until(lambda: "last_error" in other.diagnostics(), 1.0)
    assert "lock" in other.diagnostics()["last_error"]
    assert other.state is LinkState.DISCONNECTED and rec2.count("sensor") == 0


def test_stop_sends_zero_before_closing(make_due, make_link):
    due = make_due(record_host_bytes=True)
    link, rec = make_link(due.link)
    assert link.wait_for(linked, 2.0)
    link.command(-40.0)
    assert wait_until(lambda: due.snapshot()["duty_percent"] == -40.0, 0.5)
    link.stop()
    assert link.state is LinkState.STOPPED and rec.of("lost")[-1][2] == "link stopped"
    assert wait_until(lambda: due.snapshot()["duty_percent"] == 0.0, 0.1)
    assert host_duties(due.host_bytes)[-1] == 0.0


@pytest.mark.parametrize("kw, name", [
    ({"baud": 1200}, "baud"), ({"baud": 0}, "baud"), ({"port": ""}, "port"),
    ({"reconnect_period_s": 0.0}, "reconnect_period_s"),
    ({"stale_timeout_s": math.nan}, "stale_timeout_s"),
    ({"expected_counts_per_rev": 0}, "expected_counts_per_rev")])
def test_link_config_refuses_bad_settings_by_name(kw, name):
    kw.setdefault("port", "/dev/null")
    with pytest.raises(LinkConfigError) as e:
        LinkConfig(**kw)
    assert e.value.name == name
    if kw.get("baud") == 1200:
        assert "erase" in str(e.value)


def test_no_device_at_all_keeps_retrying_quietly(tmp_path, make_link):
    link, rec = make_link(str(tmp_path / "nothing"), reconnect_period_s=0.05)
    assert wait_until(lambda: "last_error" in link.diagnostics(), 1.0)
    assert link.state is LinkState.DISCONNECTED and link.command(1.0) == (False, "not_linked")
    assert not os.path.exists(tmp_path / "nothing") and rec.events == []
