"""Codec behaviour beyond the vectors: round trips, command validation, sequence accounting,
resynchronisation, helpers."""
import math
import random

import pytest

from iajr_hw_bridge import protocol as p


def random_message(rng):
    kind = rng.randrange(6)
    if kind == 0:
        return p.Hello(rng.randrange(2), rng.randrange(4), tuple(rng.randrange(256) for _ in range(3)),
                       rng.randrange(5), rng.randrange(65536), rng.randrange(65536),
                       rng.randrange(65536), "".join(rng.choice("abcxyz-0") for _ in range(rng.randrange(9))))
    if kind == 1:
        return p.Heartbeat(rng.getrandbits(32), rng.getrandbits(32), rng.getrandbits(32), rng.randrange(2))
    if kind == 2:
        return p.SensorFrame(rng.getrandbits(32), rng.randrange(4096), rng.randrange(-2**31, 2**31),
                             rng.randrange(4096), rng.randrange(65536),
                             tuple(rng.choice([0, rng.randrange(800, 2201)]) for _ in range(6)),
                             rng.randrange(-10000, 10001), rng.randrange(65536), rng.randrange(512))
    if kind == 3:
        return p.Fault(rng.randrange(1, 12), rng.randrange(8), rng.randrange(65536), rng.getrandbits(32))
    if kind == 4:
        return p.Nack(rng.randrange(65536), rng.randrange(256), rng.randrange(1, 9))
    # a duty exactly representable in single precision, so the round trip is exact
    return p.PwmCommand(rng.randrange(-400, 401) / 4.0)


def test_random_round_trips():
    rng = random.Random(1)
    for _ in range(3000):
        msg = random_message(rng)
        seq = rng.randrange(65536)
        wire = p.encode_frame(msg, seq)
        assert wire.count(0) == 1 and wire[-1] == 0
        assert len(wire) - 1 <= p.MAX_ENCODED_FRAME
        frame = p.decode_frame(wire[:-1])
        assert frame == p.Frame(seq, msg)


def test_wire_sizes_match_the_spec():
    # docs/protocol.md s. 2: frame bytes on the wire including both delimiters
    sizes = {p.Hello(): 29, p.Heartbeat(): 22, p.SensorFrame(): 41, p.Fault(): 17, p.Nack(): 13,
             p.PwmCommand(1.0): 13}
    enc = p.FrameEncoder()
    for msg, n in sizes.items():
        assert len(enc.encode(msg)) == n, type(msg).__name__


@pytest.mark.parametrize("duty,reason", [
    (math.nan, "non_finite"), (math.inf, "non_finite"), (-math.inf, "non_finite"),
    (100.0001, "out_of_range"), (-150, "out_of_range"), (1e300, "out_of_range"),
    ("50", "not_a_number"), (None, "not_a_number"), (True, "not_a_number"),
])
def test_bad_duty_never_reaches_the_wire(duty, reason):
    enc = p.FrameEncoder(first_seq=5)
    with pytest.raises(p.CommandRejected) as e:
        enc.encode(p.PwmCommand(duty))
    assert e.value.reason == reason
    assert "refused" in str(e.value)
    assert enc.seq == 5  # no sequence number consumed
    with pytest.raises(p.CommandRejected):
        p.pwm_command(duty)


@pytest.mark.parametrize("duty", [0, -0.0, 100, -100, 12.5, 99.999, 7])
def test_valid_duties_are_accepted(duty):
    assert p.pwm_command(duty).duty_percent == float(duty)


def test_unchecked_encoding_lets_tests_build_bad_commands():
    wire = p.encode_frame(p.PwmCommand(math.nan), 3, check=False)
    frame = p.decode_frame(wire[:-1])
    assert math.isnan(frame.message.duty_percent)


def test_encoder_sequence_wraps():
    enc = p.FrameEncoder(first_seq=65535)
    dec = p.FrameDecoder()
    frames = dec.feed(enc.encode(p.Heartbeat()) + enc.encode(p.Heartbeat()))
    assert [f.seq for f in frames] == [65535, 0]
    assert dec.stats.seq_drops == 0


def test_decoder_accepts_any_chunking():
    rng = random.Random(2)
    enc = p.FrameEncoder()
    msgs = [random_message(rng) for _ in range(200)]
    stream = b"".join(enc.encode(m) for m in msgs)
    whole = p.FrameDecoder().feed(stream)
    assert [f.message for f in whole] == msgs
    dec = p.FrameDecoder()
    got = []
    i = 0
    while i < len(stream):
        n = rng.randrange(1, 60)
        got += dec.feed(stream[i:i + n])
        i += n
    assert got == whole
    bytewise = p.FrameDecoder()
    assert [f for b in stream for f in bytewise.feed(bytes([b]))] == whole


def test_sequence_drops_and_reorders_are_counted():
    dec = p.FrameDecoder()
    hb = p.Heartbeat()
    for seq in [10, 11, 12, 15, 16, 14, 17, 20]:
        dec.feed(p.encode_frame(hb, seq))
    assert dec.stats.frames_good == 8
    assert dec.stats.seq_drops == 2 + 2   # 13, 14 missing; 18, 19 missing (14 came late)
    assert dec.stats.seq_reorders == 1


def test_hello_resets_the_sequence_expectation():
    dec = p.FrameDecoder()
    dec.feed(p.encode_frame(p.Heartbeat(), 500))
    dec.feed(p.encode_frame(p.Hello(role=p.Role.DEVICE), 0))  # the device rebooted
    dec.feed(p.encode_frame(p.Heartbeat(), 1))
    assert dec.stats.seq_drops == 0 and dec.stats.seq_reorders == 0


def test_over_long_input_is_dropped_up_to_the_next_delimiter():
    dec = p.FrameDecoder()
    frame = p.FrameEncoder().encode(p.PwmCommand(10.0))
    # 500 non-zero bytes arrive in pieces, then the delimiter, then a good frame
    for _ in range(10):
        assert dec.feed(b"\x7f" * 50) == []
    got = dec.feed(b"\x00" + frame)
    assert [f.message for f in got] == [p.PwmCommand(10.0)]
    assert dec.stats.count(p.Verdict.TOO_LONG) == 1
    assert len(dec._buf) == 0


def test_idle_delimiters_are_not_frames():
    dec = p.FrameDecoder()
    assert dec.feed(b"\x00" * 100) == []
    assert dec.stats.frames_bad == 0 and dec.stats.frames_good == 0


def test_decoder_reset_drops_a_partial_frame():
    frame = p.encode_frame(p.PwmCommand(10.0), 1)
    dec = p.FrameDecoder()
    dec.feed(frame[:5])
    dec.reset()
    assert dec.feed(frame[5:]) == []       # the tail alone is garbage
    assert dec.stats.frames_bad == 1
    assert len(dec.feed(frame)) == 1


def test_heartbeat_rtt_handles_wrap():
    echo = p.Heartbeat(t_us=5, echo_t_us=0xFFFFFF00, echo_hold_us=30, flags=p.HeartbeatFlag.ECHO)
    assert p.heartbeat_rtt_us(0x100, echo) == 0x200 - 30


def test_micros_unwrapper():
    u = p.MicrosUnwrapper()
    seq = [0xFFFFFF00, 0xFFFFFFF0, 0x10, 0x2000]
    assert [u.update(t) for t in seq] == [0xFFFFFF00, 0xFFFFFFF0, 2**32 + 0x10, 2**32 + 0x2000]
    u.reset()
    assert u.update(7) == 7


def test_sensor_frame_angle_and_flags():
    s = p.SensorFrame(count=1024, revolutions=-2, flags=p.SensorFlag.INDEX_SEEN | p.SensorFlag.CONTACT,
                      duty_cp=-2550)
    assert s.encoder_angle(4096) == pytest.approx(2 * math.pi * (-2 + 0.25))
    assert s.has(p.SensorFlag.CONTACT) and not s.has(p.SensorFlag.RC_LOST)
    assert s.duty_percent == -25.5


def test_fault_description_names_the_code():
    f = p.Fault(p.FaultCode.WATCHDOG_TIMEOUT, p.FaultFlag.STOPS_MOTOR, 3, 100)
    assert f.describe() == "WATCHDOG_TIMEOUT raised (detail 100, 3x, motor stopped)"
    assert p.Fault(99).code_name == "UNKNOWN_99"
    assert p.FaultCode.RC_LOST not in p.FAULT_STOPS_MOTOR


def test_field_ranges_are_checked_on_encode():
    with pytest.raises(ValueError):
        p.encode_frame(p.SensorFrame(count=70000), 0)
    with pytest.raises(ValueError):
        p.encode_frame(p.Hello(name="much-too-long"), 0)
    with pytest.raises(ValueError):
        p.encode_frame(p.Heartbeat(), 70000)
