#!/usr/bin/env python3
"""Generate test/vectors/protocol_vectors.json, the shared test vectors of the iajr serial
protocol (docs/protocol.md), used by the Python codec tests (test/hw_bridge) and the C++ host
tests of the firmware core (firmware/test).

This script is deliberately an *independent, spec-literal* implementation: it does not import
iajr_hw_bridge. CRC-16/CCITT-FALSE is computed bit by bit straight from its definition (poly
0x1021, init 0xFFFF, no reflection, no final XOR), COBS is the textbook byte-by-byte encoder, and
every message body is packed with `struct` from the layout tables of docs/protocol.md section 4.
The codec (binascii.crc_hqx, a split-based COBS) and the firmware core (C++) are then checked
against these bytes, so three implementations have to agree.

Published reference values are included as such: the CRC check value 0x29B1 for "123456789"
(the CRC catalogue's "check" for CRC-16/CCITT-FALSE) and the COBS examples of Cheshire & Baker's
paper as reproduced on Wikipedia's "Consistent Overhead Byte Stuffing" page.

Run:  python3 test/vectors/make_protocol_vectors.py          (rewrites the JSON)
      python3 test/vectors/make_protocol_vectors.py --check  (exit 1 if the JSON is stale)
"""
import json
import struct
import sys
from pathlib import Path

OUT = Path(__file__).with_name("protocol_vectors.json")
VERSION = 1

# ----------------------------------------------------------------------------- primitives


def crc16_ccitt_false_bitwise(data: bytes) -> int:
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            if crc & 0x8000:
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF
            else:
                crc = (crc << 1) & 0xFFFF
    return crc


def cobs_encode_textbook(data: bytes) -> bytes:
    """Cheshire & Baker's StuffData, byte by byte (without the trailing delimiter); a 254-byte
    block that ends exactly at the end of the data gets no extra code byte (canonical form)."""
    out = bytearray([0])
    code_idx = 0
    code = 1
    n = len(data)
    for i, byte in enumerate(data):
        if byte != 0:
            out.append(byte)
            code += 1
        if byte == 0 or code == 0xFF:
            out[code_idx] = code
            code = 1
            if byte == 0 or i < n - 1:
                code_idx = len(out)
                out.append(0)
            else:
                code_idx = None
    if code_idx is not None:
        out[code_idx] = code
    return bytes(out)


# ----------------------------------------------------------------------------- message layouts
# type name -> (type code, [(field, struct code)]) ; all little-endian (docs/protocol.md s. 4)
LAYOUT = {
    "HELLO": (0x01, [("role", "B"), ("flags", "B"), ("fw_major", "B"), ("fw_minor", "B"),
                     ("fw_patch", "B"), ("reset_cause", "B"), ("counts_per_rev", "H"),
                     ("sensor_period_us", "H"), ("cmd_timeout_ms", "H"), ("name", "8s")]),
    "HEARTBEAT": (0x02, [("t_us", "I"), ("echo_t_us", "I"), ("echo_hold_us", "I"), ("flags", "B")]),
    "SENSOR": (0x10, [("t_us", "I"), ("count", "H"), ("revolutions", "i"), ("ir_adc", "H"),
                      ("battery_mv", "H"), ("rc_us", "6H"), ("duty_cp", "h"),
                      ("last_cmd_seq", "H"), ("flags", "H")]),
    "FAULT": (0x11, [("code", "B"), ("flags", "B"), ("occurrences", "H"), ("detail", "I")]),
    "NACK": (0x12, [("seq", "H"), ("type", "B"), ("reason", "B")]),
    "PWM": (0x20, [("duty_percent", "f")]),
}


def pack_body(type_name: str, fields: dict) -> bytes:
    _, layout = LAYOUT[type_name]
    fmt = "<" + "".join(code for _, code in layout)
    values = []
    for name, code in layout:
        v = fields[name]
        if code == "8s":
            v = v.encode("ascii")
            assert len(v) <= 8
        if code == "6H":
            values.extend(v)
        else:
            values.append(v)
    return struct.pack(fmt, *values)


def raw_frame(type_code: int, seq: int, body: bytes, version: int = VERSION) -> bytes:
    head = struct.pack("<BBH", version, type_code, seq) + body
    return head + struct.pack("<H", crc16_ccitt_false_bitwise(head))


def wire(raw: bytes) -> bytes:
    return cobs_encode_textbook(raw) + b"\x00"


# ----------------------------------------------------------------------------- vectors

def frame_vector(name, type_name, seq, fields, note=""):
    code, _ = LAYOUT[type_name]
    raw = raw_frame(code, seq, pack_body(type_name, fields))
    v = {"name": name, "type": type_name, "version": VERSION, "seq": seq, "fields": fields,
         "raw_hex": raw.hex(), "wire_hex": wire(raw).hex()}
    if note:
        v["note"] = note
    return v


def build():
    crc = [
        {"ascii": "123456789", "crc": 0x29B1, "source": "CRC catalogue check value (published)"},
        {"ascii": "", "crc": 0xFFFF, "source": "empty input returns the init value (definition)"},
        {"ascii": "A", "crc": crc16_ccitt_false_bitwise(b"A"), "source": "bitwise reference"},
        {"hex": "00", "crc": crc16_ccitt_false_bitwise(b"\x00"), "source": "bitwise reference"},
        {"hex": "ffff", "crc": crc16_ccitt_false_bitwise(b"\xff\xff"), "source": "bitwise reference"},
        {"hex": bytes(range(256)).hex(), "crc": crc16_ccitt_false_bitwise(bytes(range(256))),
         "source": "bitwise reference"},
    ]
    assert crc16_ccitt_false_bitwise(b"123456789") == 0x29B1

    # Wikipedia "Consistent Overhead Byte Stuffing", examples 1-11 (encoded includes delimiter)
    r = bytes(range(1, 256))
    cobs = [
        ("00", "010100"),
        ("0000", "01010100"),
        ("00110000", "0102110101" + "00"),
        ("11220033", "0311220233" + "00"),
        ("11223344", "051122334400"),
        ("11000000", "021101010100"),
        (r[:254].hex(), "ff" + r[:254].hex() + "00"),
        ("00" + r[:254].hex(), "01ff" + r[:254].hex() + "00"),
        (r.hex(), "ff" + r[:254].hex() + "02ff00"),
        (r[1:].hex() + "00", "ff" + r[1:].hex() + "010100"),
        (r[2:].hex() + "0001", "fe" + r[2:].hex() + "020100"),
        ("", "0100"),
    ]
    cobs_vectors = []
    for dec, enc in cobs:
        got = (cobs_encode_textbook(bytes.fromhex(dec)) + b"\x00").hex()
        assert got == enc, (dec, got, enc)
        cobs_vectors.append({"decoded_hex": dec, "encoded_hex": enc,
                             "source": "Wikipedia COBS examples" if dec else "empty input (definition)"})

    frames = [
        frame_vector("hello_device", "HELLO", 0,
                     dict(role=1, flags=1, fw_major=0, fw_minor=1, fw_patch=0, reset_cause=2,
                          counts_per_rev=4096, sensor_period_us=10000, cmd_timeout_ms=100,
                          name="iajr-due")),
        frame_vector("hello_host", "HELLO", 7,
                     dict(role=0, flags=0, fw_major=0, fw_minor=1, fw_patch=0, reset_cause=0,
                          counts_per_rev=0, sensor_period_us=0, cmd_timeout_ms=0, name="iajr-hst")),
        frame_vector("heartbeat_host", "HEARTBEAT", 1,
                     dict(t_us=123456789, echo_t_us=0, echo_hold_us=0, flags=0)),
        frame_vector("heartbeat_echo", "HEARTBEAT", 65535,
                     dict(t_us=4294967295, echo_t_us=123456789, echo_hold_us=17, flags=1),
                     "sequence number at its wrap point, timestamp at 2^32-1"),
        frame_vector("sensor_typical", "SENSOR", 42,
                     dict(t_us=10000, count=1234, revolutions=3, ir_adc=2048, battery_mv=12100,
                          rc_us=[1500, 1500, 1000, 1500, 2000, 1000], duty_cp=2500,
                          last_cmd_seq=41, flags=0x001B)),
        frame_vector("sensor_negative", "SENSOR", 300,
                     dict(t_us=4000000000, count=4095, revolutions=-2, ir_adc=4095, battery_mv=0,
                          rc_us=[0, 0, 0, 0, 0, 0], duty_cp=-10000, last_cmd_seq=0,
                          flags=0x0004),
                     "negative revolutions and duty, RC lost (all channels 0), many zero bytes"),
        frame_vector("sensor_zero", "SENSOR", 0,
                     dict(t_us=0, count=0, revolutions=0, ir_adc=0, battery_mv=0,
                          rc_us=[0, 0, 0, 0, 0, 0], duty_cp=0, last_cmd_seq=0, flags=0),
                     "all-zero body: every byte is COBS-stuffed"),
        frame_vector("fault_watchdog", "FAULT", 9,
                     dict(code=1, flags=1, occurrences=3, detail=100)),
        frame_vector("fault_version", "FAULT", 10,
                     dict(code=6, flags=1, occurrences=1, detail=(2 << 8) | 1)),
        frame_vector("nack_non_finite", "NACK", 11, dict(seq=77, type=0x20, reason=2)),
        frame_vector("pwm_positive", "PWM", 77, dict(duty_percent=12.5)),
        frame_vector("pwm_negative_full", "PWM", 78, dict(duty_percent=-100.0)),
        frame_vector("pwm_zero", "PWM", 256, dict(duty_percent=0.0)),
        frame_vector("pwm_fraction", "PWM", 4660, dict(duty_percent=37.25)),
    ]

    # ------------------------------------------------------------------ invalid frames
    def good_raw(type_name, seq, fields, version=VERSION):
        code, _ = LAYOUT[type_name]
        return raw_frame(code, seq, pack_body(type_name, fields), version)

    pwm_raw = good_raw("PWM", 5, dict(duty_percent=50.0))
    sensor_fields = frames[4]["fields"]
    sensor_raw = good_raw("SENSOR", 42, sensor_fields)

    def flip(raw, index, bit):
        b = bytearray(raw)
        b[index] ^= 1 << bit
        return bytes(b)

    invalid = []

    def add_invalid(name, wire_bytes, verdict, note):
        invalid.append({"name": name, "wire_hex": wire_bytes.hex(), "verdict": verdict, "note": note})

    add_invalid("bad_crc_body_bitflip", wire(flip(pwm_raw, 5, 3)), "bad_crc",
                "PWM frame with one bit of the duty flipped after the CRC was computed")
    add_invalid("bad_crc_crc_bitflip", wire(flip(sensor_raw, len(sensor_raw) - 1, 7)), "bad_crc",
                "SENSOR frame with the top bit of the CRC flipped")
    add_invalid("bad_crc_header_seq", wire(flip(sensor_raw, 2, 0)), "bad_crc",
                "sequence-number bit flipped")
    add_invalid("truncated_last_byte", wire(sensor_raw[:-1]), "bad_crc",
                "SENSOR frame missing its last byte (CRC half gone): CRC cannot match")
    add_invalid("truncated_to_header", wire(sensor_raw[:5]), "too_short",
                "5 bytes: shorter than header + CRC")
    add_invalid("truncated_empty_payload", wire(b"\x01"), "too_short", "1 byte raw frame")
    add_invalid("cobs_code_past_end", bytes([0x05, 0x01, 0x02, 0x00]), "cobs_error",
                "COBS code byte 5 promises 4 data bytes, only 2 follow")
    add_invalid("cobs_code_past_end_long", cobs_encode_textbook(pwm_raw)[:-2] + b"\x00", "cobs_error",
                "valid frame with its last two encoded bytes dropped")
    add_invalid("wrong_version_pwm", wire(good_raw("PWM", 5, dict(duty_percent=50.0), version=2)),
                "wrong_version", "CRC-valid PWM frame of protocol version 2")
    add_invalid("wrong_version_hello", wire(good_raw("HELLO", 0, dict(
        role=1, flags=0, fw_major=9, fw_minor=0, fw_patch=0, reset_cause=0, counts_per_rev=4096,
        sensor_period_us=10000, cmd_timeout_ms=100, name="iajr-due"), version=2)),
        "wrong_version",
        "CRC-valid HELLO of version 2: rejected, but its frozen layout lets the receiver name the peer's version")
    add_invalid("wrong_version_zero", wire(good_raw("PWM", 5, dict(duty_percent=50.0), version=0)),
                "wrong_version", "version byte 0 is never valid")
    unknown = struct.pack("<BBH", VERSION, 0x7F, 3) + b"\x01\x02"
    add_invalid("unknown_type", wire(unknown + struct.pack("<H", crc16_ccitt_false_bitwise(unknown))),
                "unknown_type", "CRC-valid frame of type 0x7F")
    long_body = struct.pack("<BBH", VERSION, 0x10, 3) + pack_body("SENSOR", sensor_fields) + b"\x00"
    add_invalid("bad_length_long", wire(long_body + struct.pack("<H", crc16_ccitt_false_bitwise(long_body))),
                "bad_length", "CRC-valid SENSOR frame with one byte too many")
    short_body = struct.pack("<BBH", VERSION, 0x20, 3) + b"\x00\x00"
    add_invalid("bad_length_short", wire(short_body + struct.pack("<H", crc16_ccitt_false_bitwise(short_body))),
                "bad_length", "CRC-valid PWM frame with a 2-byte body")
    add_invalid("too_long", bytes([0xFF] + [0x11] * 80) + b"\x00", "too_long",
                "81 encoded bytes before the delimiter: longer than any frame (65 bytes max)")

    # ------------------------------------------------------------------ PWM command semantics
    # How the firmware core must treat each received PWM duty (docs/protocol.md s. 6.2).
    # duty_bits: IEEE-754 single, as sent. outcome: "applied" with duty_cp (centi-percent applied at
    # the output), or "refused" with the NACK reason name.
    def pwm_case(name, bits, outcome, duty_cp=None, reason=None, clamped=False):
        d = {"name": name, "duty_bits": "%08x" % bits, "outcome": outcome}
        if duty_cp is not None:
            d["duty_cp"] = duty_cp
        if reason is not None:
            d["reason"] = reason
        d["clamped"] = clamped
        return d

    def bits(x):
        return struct.unpack("<I", struct.pack("<f", x))[0]

    commands = [
        pwm_case("zero", bits(0.0), "applied", 0),
        pwm_case("negative_zero", 0x80000000, "applied", 0),
        pwm_case("half", bits(50.0), "applied", 5000),
        pwm_case("fraction", bits(37.25), "applied", 3725),
        pwm_case("negative_fraction", bits(-63.75), "applied", -6375),
        pwm_case("full_forward", bits(100.0), "applied", 10000),
        pwm_case("full_reverse", bits(-100.0), "applied", -10000),
        pwm_case("rounds_half_away_pos", bits(0.125), "applied", 13),
        pwm_case("rounds_half_away_neg", bits(-0.125), "applied", -13),
        pwm_case("rounds_to_nearest", bits(0.1875), "applied", 19),
        pwm_case("denormal", 0x00000001, "applied", 0),
        pwm_case("over_range", bits(150.0), "applied", 10000, clamped=True),
        pwm_case("just_over_range", bits(100.0078125), "applied", 10000, clamped=True),
        pwm_case("under_range", bits(-1.0e9), "applied", -10000, clamped=True),
        pwm_case("max_float", 0x7F7FFFFF, "applied", 10000, clamped=True),
        pwm_case("quiet_nan", 0x7FC00000, "refused", reason="non_finite"),
        pwm_case("signalling_nan", 0x7F800001, "refused", reason="non_finite"),
        pwm_case("negative_nan", 0xFFC00000, "refused", reason="non_finite"),
        pwm_case("plus_inf", 0x7F800000, "refused", reason="non_finite"),
        pwm_case("minus_inf", 0xFF800000, "refused", reason="non_finite"),
    ]
    for c in commands:
        c["wire_hex"] = wire(raw_frame(0x20, 1, bytes.fromhex(c["duty_bits"])[::-1])).hex()

    return {
        "description": "Shared test vectors of the iajr serial protocol (docs/protocol.md). "
                       "Generated by test/vectors/make_protocol_vectors.py; do not edit by hand.",
        "protocol_version": VERSION,
        "crc16_ccitt_false": crc,
        "cobs": cobs_vectors,
        "frames": frames,
        "invalid": invalid,
        "pwm_commands": commands,
    }


def render() -> str:
    return json.dumps(build(), indent=1, sort_keys=False) + "\n"


if __name__ == "__main__":
    text = render()
    if "--check" in sys.argv:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is stale: run python3 {__file__}", file=sys.stderr)
            sys.exit(1)
        print(f"{OUT} is up to date")
    else:
        OUT.write_text(text)
        print(f"wrote {OUT}")
