"""The Python codec against the shared test vectors (test/vectors/protocol_vectors.json), which
an independent spec-literal generator produced (bitwise CRC, textbook COBS, struct layouts)."""
import importlib.util
import struct

import pytest

from iajr_hw_bridge import protocol as p

from hw_bridge_paths import REPO, VECTORS_PATH

MESSAGE_OF_TYPE = {"HELLO": p.Hello, "HEARTBEAT": p.Heartbeat, "SENSOR": p.SensorFrame,
                   "FAULT": p.Fault, "NACK": p.Nack, "PWM": p.PwmCommand}


def message_from_fields(type_name, f):
    if type_name == "HELLO":
        return p.Hello(f["role"], f["flags"], (f["fw_major"], f["fw_minor"], f["fw_patch"]),
                       f["reset_cause"], f["counts_per_rev"], f["sensor_period_us"],
                       f["cmd_timeout_ms"], f["name"])
    if type_name == "SENSOR":
        return p.SensorFrame(f["t_us"], f["count"], f["revolutions"], f["ir_adc"], f["battery_mv"],
                             tuple(f["rc_us"]), f["duty_cp"], f["last_cmd_seq"], f["flags"])
    return MESSAGE_OF_TYPE[type_name](**f)


def test_vectors_file_is_what_the_generator_produces():
    spec = importlib.util.spec_from_file_location(
        "make_protocol_vectors", REPO / "test" / "vectors" / "make_protocol_vectors.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert VECTORS_PATH.read_text() == gen.render(), "run test/vectors/make_protocol_vectors.py"


def test_published_crc_check_value():
    assert p.crc16(b"123456789") == 0x29B1


def test_crc_vectors(vectors):
    assert len(vectors["crc16_ccitt_false"]) >= 5
    for v in vectors["crc16_ccitt_false"]:
        data = v["ascii"].encode() if "ascii" in v else bytes.fromhex(v["hex"])
        assert p.crc16(data) == v["crc"], v


@pytest.mark.parametrize("i", range(12))
def test_cobs_vectors(vectors, i):
    v = vectors["cobs"][i]
    dec, enc = bytes.fromhex(v["decoded_hex"]), bytes.fromhex(v["encoded_hex"])
    assert enc[-1] == 0
    assert p.cobs_encode(dec) == enc[:-1]
    assert p.cobs_decode(enc[:-1]) == dec


def test_frame_vectors_decode_to_their_fields(vectors):
    assert len(vectors["frames"]) >= 10
    for v in vectors["frames"]:
        wire = bytes.fromhex(v["wire_hex"])
        frame = p.decode_frame(wire[:-1])
        assert frame.version == v["version"] == p.PROTOCOL_VERSION
        assert frame.seq == v["seq"]
        assert frame.type.name == v["type"]
        assert frame.message == message_from_fields(v["type"], v["fields"]), v["name"]
        # and the streaming decoder agrees
        dec = p.FrameDecoder()
        assert dec.feed(wire) == [frame]


def test_frame_vectors_encode_to_their_bytes(vectors):
    for v in vectors["frames"]:
        msg = message_from_fields(v["type"], v["fields"])
        assert p.encode_raw(msg, v["seq"]).hex() == v["raw_hex"], v["name"]
        assert p.encode_frame(msg, v["seq"]).hex() == v["wire_hex"], v["name"]


def test_invalid_vectors_are_rejected_with_their_verdict(vectors):
    assert len(vectors["invalid"]) >= 10
    for v in vectors["invalid"]:
        wire = bytes.fromhex(v["wire_hex"])
        with pytest.raises(p.FrameError) as e:
            p.decode_frame(wire[:-1])
        assert e.value.verdict.value == v["verdict"], v["name"]
        dec = p.FrameDecoder()
        assert dec.feed(wire) == [], v["name"]
        assert dec.stats.frames_bad == 1
        assert dec.stats.count(p.Verdict(v["verdict"])) == 1


def test_wrong_version_hello_names_both_versions(vectors):
    v = next(x for x in vectors["invalid"] if x["name"] == "wrong_version_hello")
    dec = p.FrameDecoder()
    assert dec.feed(bytes.fromhex(v["wire_hex"])) == []
    mm = dec.version_mismatch
    assert mm is not None and mm.peer_version == 2 and mm.own_version == 1
    assert mm.peer_hello.fw_version == (9, 0, 0)
    msg = str(mm.error())
    assert "v2" in msg and "v1" in msg and "iajr-due" in msg and "9.0.0" in msg


def test_pwm_command_vectors_carry_the_stated_bits(vectors):
    """The PWM semantics vectors (used on the firmware core) are well-formed PWM frames."""
    for v in vectors["pwm_commands"]:
        encoded = bytes.fromhex(v["wire_hex"])[:-1]
        frame = p.decode_frame(encoded)
        assert isinstance(frame.message, p.PwmCommand)
        raw = p.cobs_decode(encoded)
        assert struct.unpack("<I", raw[4:8])[0] == int(v["duty_bits"], 16), v["name"]
