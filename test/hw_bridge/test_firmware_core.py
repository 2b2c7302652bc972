"""The firmware's portable core, built for the host and driven through ctypes
(iajr_hw_bridge.firmware_core) with the Python codec on the other end of the line: the command
watchdog, NaN/inf/out-of-range commands, the version handshake, and garbage on the line."""
import math
import random

import pytest

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.firmware_core import FirmwareCore
from iajr_sim.params import EncoderParams
from iajr_sim.sensors import Encoder


class Link:
    """A host talking to one FirmwareCore over an in-memory line."""

    def __init__(self, config=None, **kw):
        self.core = FirmwareCore(config, **kw)
        self.enc = p.FrameEncoder()
        self.dec = p.FrameDecoder()
        self.frames = []

    def send(self, msg, **kw):
        self.core.feed(self.enc.encode(msg, **kw))

    def send_raw(self, data):
        self.core.feed(data)

    def run(self, dt_us, loop_us=1000):
        self.core.advance(dt_us, loop_us)
        self.frames += self.dec.feed(self.core.read())

    def of(self, cls):
        return [f.message for f in self.frames if isinstance(f.message, cls)]

    def faults(self, code):
        return [m for m in self.of(p.Fault) if m.code == code]

    def handshake(self):
        self.send(p.host_hello())
        self.run(1000)
        replies = [h for h in self.of(p.Hello) if h.is_reply]
        assert replies, self.frames
        return replies[-1]


@pytest.fixture
def link(firmware_lib):
    link = Link()
    link.handshake()
    yield link
    link.core.close()


def test_handshake_reply_describes_the_device(firmware_lib):
    link = Link(start_time_us=123, reset_cause=2)
    link.run(0, 0)
    boot = link.of(p.Hello)[0]
    assert not boot.is_reply and boot.role == p.Role.DEVICE and boot.reset_cause_name == "hardware watchdog"
    reply = link.handshake()
    assert reply.counts_per_rev == 4096 and reply.sensor_period_us == 10_000
    assert reply.cmd_timeout_ms == 100 and reply.name == "iajr-due"
    assert link.core.status().state == 1
    link.run(1_000_000 - 1000, 1000)
    link.send(p.Heartbeat())
    link.run(100_000)
    sensors = link.of(p.SensorFrame)
    assert 105 <= len(sensors) <= 111   # 100 Hz over 1.1 s
    assert link.dec.stats.seq_drops == 0 and link.dec.stats.frames_bad == 0


def test_watchdog_brings_pwm_to_zero_within_100ms_after_commands_stop(link):
    for _ in range(20):                  # a running controller: 100 Hz commands
        link.send(p.pwm_command(60.0))
        link.run(10_000)
    assert link.core.motor_duty_percent == 60.0
    t_last = link.core.now_us
    link.send(p.pwm_command(60.0))       # the last command
    link.run(1000)
    # step the clock in 1 ms loop iterations and find when the output went to 0
    t_zero = None
    while link.core.now_us - t_last < 200_000:
        link.run(1000)
        if link.core.motor_duty_cp == 0:
            t_zero = link.core.now_us
            break
    assert t_zero is not None
    assert 90_000 <= t_zero - t_last <= 101_000     # within 100 ms (plus one loop period)
    wd = link.faults(p.FaultCode.WATCHDOG_TIMEOUT)
    assert len(wd) == 1 and wd[0].flags & p.FaultFlag.STOPS_MOTOR
    link.run(20_000)
    last = link.of(p.SensorFrame)[-1]
    assert last.duty_cp == 0 and last.has(p.SensorFlag.WATCHDOG_TRIPPED)
    assert not last.has(p.SensorFlag.MOTOR_ACTIVE)


@pytest.mark.parametrize("bits,name", [(0x7FC00000, "nan"), (0x7F800000, "+inf"),
                                       (0xFF800000, "-inf"), (0x7F800001, "signalling nan")])
def test_non_finite_command_is_refused_and_stops_the_motor(link, bits, name):
    link.send(p.pwm_command(45.0))
    link.run(2000)
    assert link.core.motor_duty_cp == 4500
    raw = p.encode_raw(p.PwmCommand(0.0), link.enc.seq)
    raw = raw[:4] + bits.to_bytes(4, "little")
    raw += p.crc16(raw).to_bytes(2, "little")
    link.enc.seq += 1
    link.send_raw(b"\x00" + p.cobs_encode(raw) + b"\x00")
    link.run(2000)
    assert link.core.motor_duty_cp == 0, name
    nacks = link.of(p.Nack)
    assert [(n.type, n.reason) for n in nacks] == [(p.MsgType.PWM, p.NackReason.NON_FINITE)]
    assert link.faults(p.FaultCode.BAD_COMMAND)
    assert link.core.status().cmd_refused == 1


@pytest.mark.parametrize("duty,expected_cp", [(150.0, 10000), (-1e9, -10000), (100.5, 10000)])
def test_out_of_range_command_is_clamped_by_the_firmware(link, duty, expected_cp):
    # the bridge refuses these (CommandRejected); a host that sends one anyway gets +/-100 %
    link.send(p.PwmCommand(duty), check=False)
    link.run(20_000)
    assert link.core.motor_duty_cp == expected_cp
    assert link.of(p.SensorFrame)[-1].has(p.SensorFlag.DUTY_CLAMPED)
    assert link.faults(p.FaultCode.DUTY_CLAMPED)


def test_bridge_side_refuses_bad_commands_before_the_wire(link):
    before = link.core.status().rx_good
    for bad in (math.nan, math.inf, -math.inf, 100.01, -300):
        with pytest.raises(p.CommandRejected):
            link.send(p.PwmCommand(bad))
    link.run(5000)
    assert link.core.status().rx_good == before
    assert link.core.motor_duty_cp == 0


@pytest.mark.parametrize("i", range(20))
def test_pwm_command_vectors_on_the_core(firmware_lib, vectors, i):
    v = vectors["pwm_commands"][i]
    link = Link()
    link.handshake()
    link.send_raw(bytes.fromhex(v["wire_hex"]))
    link.run(1000)
    if v["outcome"] == "applied":
        assert link.core.motor_duty_cp == v["duty_cp"], v["name"]
        assert not link.of(p.Nack)
        assert bool(link.core.status().flags & p.SensorFlag.DUTY_CLAMPED) == v["clamped"]
    else:
        assert link.core.motor_duty_cp == 0
        assert [n.reason_name.lower() for n in link.of(p.Nack)] == [v["reason"]]
    link.core.close()


def test_host_of_another_version_is_refused_with_both_versions_named(firmware_lib):
    link = Link()
    link.send(p.host_hello(), version=2)
    link.run(1000)
    assert link.core.status().state == 0 and link.core.status().peer_version == 2
    refused = [h for h in link.of(p.Hello) if h.is_refused]
    assert len(refused) == 1
    vm = link.faults(p.FaultCode.VERSION_MISMATCH)
    assert vm and vm[0].detail == (2 << 8) | 1 and vm[0].flags & p.FaultFlag.STOPS_MOTOR
    link.send(p.pwm_command(50.0))      # without a session nothing moves
    link.run(1000)
    assert link.core.motor_duty_cp == 0
    assert link.of(p.Nack)[-1].reason == p.NackReason.NOT_LINKED


def test_device_of_another_version_gives_a_clear_host_error():
    dec = p.FrameDecoder()
    device_hello = p.Hello(role=p.Role.DEVICE, fw_version=(1, 4, 0), counts_per_rev=4096,
                           name="iajr-due")
    assert dec.feed(b"\x00" + p.encode_frame(device_hello, 0, version=3)) == []
    err = dec.version_mismatch.error()
    assert isinstance(err, p.ProtocolVersionError)
    msg = str(err)
    assert "protocol v3" in msg and "speaks v1" in msg and "1.4.0" in msg and "0 %" in msg


def test_link_timeout_ends_the_session_and_reconnect_starts_clean(link):
    link.send(p.pwm_command(30.0))
    link.run(50_000)
    link.run(1_000_000)                                  # host silent for a second
    st = link.core.status()
    assert st.state == 0 and st.link_losses == 1 and link.core.motor_duty_cp == 0
    assert link.faults(p.FaultCode.LINK_LOST)
    n_sensor = len(link.of(p.SensorFrame))
    link.run(600_000)
    assert len(link.of(p.SensorFrame)) == n_sensor       # no streaming without a session
    assert any(not h.is_reply for h in link.of(p.Hello)[-2:])  # announcing itself again
    link.handshake()
    link.run(20_000)
    s = link.of(p.SensorFrame)[-1]
    assert s.duty_cp == 0 and not s.has(p.SensorFlag.CMD_SEEN)   # no stale command replayed


def test_heartbeat_round_trip(link):
    link.send(p.Heartbeat(t_us=1_000_000))
    link.run(1000)
    echo = [h for h in link.of(p.Heartbeat) if h.is_echo]
    assert len(echo) == 1 and echo[0].echo_t_us == 1_000_000
    assert p.heartbeat_rtt_us(1_002_500, echo[0]) == 2500 - echo[0].echo_hold_us


def test_garbage_on_the_line_never_moves_the_motor_and_valid_commands_get_through(firmware_lib):
    rng = random.Random(3)
    link = Link({"warning_period_us": 100_000})
    link.handshake()
    accepted_duties = []
    for k in range(300):
        link.send_raw(rng.randbytes(rng.randrange(0, 400)))
        duty = rng.randrange(-100, 101)
        link.send(p.pwm_command(duty))
        accepted_duties.append(duty * 100)
        link.run(3000, 500)
        assert link.core.motor_duty_cp == duty * 100
    st = link.core.status()
    assert st.cmd_accepted == 300 and st.state == 1
    assert st.rx_crc_errors + st.rx_too_long > 100
    assert link.faults(p.FaultCode.CRC_ERRORS)


def test_encoder_model_and_core_give_back_the_angle(firmware_lib):
    """iajr_sim's encoder model in its quadrature view (raw counter, index pulses, latch) fed to
    the core: the core reports exactly the count and revolutions the model's sample() gives (the
    sim node's view), i.e. the angle measured from the index, and needs no drift correction."""
    cpr = 4096
    link = Link({"contact_debounce_us": 0})
    link.handshake()
    index_angle = 2 * math.pi * 300 / cpr
    seen = Encoder(EncoderParams(counts_per_rev=cpr), delta_theta=index_angle, theta0=0.0)
    raw = Encoder(EncoderParams(counts_per_rev=cpr), delta_theta=index_angle, theta0=0.0)
    for k in range(400):
        theta = 3.0 * math.sin(k * 0.05) + 0.02 * k          # back and forth, drifting up
        link.core.set_encoder(*raw.quadrature(theta))
        link.send(p.Heartbeat())                             # keeps the session up
        link.run(10_000)
        s = link.of(p.SensorFrame)[-1]
        count, revs, index_seen = seen.sample(theta)
        assert (s.count, s.revolutions, s.has(p.SensorFlag.INDEX_SEEN)) == (count, revs, index_seen)
        if index_seen:
            assert s.encoder_angle(cpr) == pytest.approx(theta - index_angle, abs=2 * math.pi / cpr * 1.01)
    assert raw.index_count > 5
    st = link.core.status()
    assert st.state == 1 and st.encoder_corrections == 0   # a perfect encoder needs none


def test_unknown_setting_is_a_clear_error(firmware_lib):
    with pytest.raises(ValueError, match="unknown firmware core setting"):
        FirmwareCore({"cmd_timeout": 5})
