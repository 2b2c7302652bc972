"""Codec of the iajr serial protocol between the host and the Arduino Due (docs/protocol.md).

Pure Python, no rclpy: framing (COBS with a 0x00 delimiter), CRC-16/CCITT-FALSE on every frame,
the message types as frozen dataclasses, an encoder and a streaming decoder that accepts byte
chunks of any size, never raises on bad input, counts good and bad frames and sequence drops, and
resynchronises on the next delimiter after garbage.

The same layouts are implemented in C++ by the firmware core (firmware/core/iajr_protocol.*);
both are checked against the shared vectors in test/vectors/protocol_vectors.json.

COBS is written here (some 30 lines) rather than taken from the `cobs` package: that package is a
C extension without wheels for every platform we care about, and we need the framing limits
(maximum frame length, resynchronisation) in the decoder anyway.

Typical host use::

    enc = FrameEncoder()
    dec = FrameDecoder()
    port.write(enc.encode(host_hello()))          # 0x00 + COBS frame + 0x00
    for frame in dec.feed(port.read(4096)):
        if isinstance(frame.message, SensorFrame): ...
    if dec.version_mismatch: raise dec.version_mismatch.error()
"""
from __future__ import annotations

import binascii
import math
import numbers
import struct
from dataclasses import dataclass, field
from enum import Enum, IntEnum, IntFlag
from typing import ClassVar, Dict, List, Optional, Tuple, Type, Union

__all__ = [
    "PROTOCOL_VERSION", "DEFAULT_BAUD", "MAX_RAW_FRAME", "MAX_ENCODED_FRAME", "RC_CHANNELS",
    "MsgType", "Role", "HelloFlag", "HeartbeatFlag", "SensorFlag", "FaultCode", "FaultFlag",
    "NackReason", "Verdict", "FAULT_STOPS_MOTOR", "RESET_CAUSES",
    "crc16", "cobs_encode", "cobs_decode", "CobsError",
    "Hello", "Heartbeat", "SensorFrame", "Fault", "Nack", "PwmCommand", "Message", "Frame",
    "encode_frame", "encode_raw", "decode_frame", "FrameError", "FrameEncoder", "FrameDecoder",
    "DecoderStats", "VersionMismatch", "ProtocolVersionError", "CommandRejected",
    "validate_duty", "pwm_command", "host_hello", "heartbeat_rtt_us", "MicrosUnwrapper",
    "HostSession",
]

# ----------------------------------------------------------------------------- constants
PROTOCOL_VERSION = 1
#: Baud rate of the Due's programming port (docs/protocol.md s. 2). The native USB port ignores it.
DEFAULT_BAUD = 250_000
HEADER_LEN = 4
CRC_LEN = 2
MIN_RAW_FRAME = HEADER_LEN + CRC_LEN
#: Longest raw frame (header + body + CRC) any version-1 receiver accepts.
MAX_RAW_FRAME = 64
#: Longest COBS-encoded frame (without the delimiter): MAX_RAW_FRAME + 1 code byte.
MAX_ENCODED_FRAME = MAX_RAW_FRAME + 1
RC_CHANNELS = 6
DUTY_LIMIT_PERCENT = 100.0
#: Timing of the protocol (docs/protocol.md s. 5-6); the firmware uses the same values.
SENSOR_PERIOD_US = 10_000
CMD_TIMEOUT_US = 100_000
LINK_TIMEOUT_US = 1_000_000
HELLO_PERIOD_US = 500_000
HOST_HEARTBEAT_PERIOD_US = 100_000


class MsgType(IntEnum):
    HELLO = 0x01      # both directions; layout frozen across versions
    HEARTBEAT = 0x02  # both directions
    SENSOR = 0x10     # device -> host
    FAULT = 0x11      # device -> host
    NACK = 0x12       # device -> host
    PWM = 0x20        # host -> device


class Role(IntEnum):
    HOST = 0
    DEVICE = 1


class HelloFlag(IntFlag):
    REPLY = 0x01    # answers the peer's HELLO: the session has started
    REFUSED = 0x02  # answers a HELLO that the sender refuses (version mismatch)


class HeartbeatFlag(IntFlag):
    ECHO = 0x01     # this heartbeat answers the peer's one (echo fields valid)


class SensorFlag(IntFlag):
    INDEX_SEEN = 0x0001      # encoder index seen since boot: count is absolute
    CONTACT = 0x0002         # spring contact switch closed (debounced)
    RC_LOST = 0x0004         # no valid RC pulse on a monitored channel within rc timeout
    MOTOR_ACTIVE = 0x0008    # an accepted command is driving the output (not timed out/faulted)
    CMD_SEEN = 0x0010        # last_cmd_seq is valid (a command was accepted this session)
    LOW_BATTERY = 0x0020     # latched low-battery fault active
    DRIVER_FAULT = 0x0040    # latched motor-driver fault active
    WATCHDOG_TRIPPED = 0x0080  # the last command lapsed: output forced to 0 by the watchdog
    DUTY_CLAMPED = 0x0100    # the last accepted command was clamped to +/-100 %


class FaultCode(IntEnum):
    WATCHDOG_TIMEOUT = 1   # no accepted PWM command for cmd timeout; detail = ms since last
    BAD_COMMAND = 2        # PWM command refused (NaN/inf); detail = NackReason
    RC_LOST = 3            # detail = mask of stale RC channels
    LOW_BATTERY = 4        # detail = battery mV
    CRC_ERRORS = 5         # detail = total frames received with a bad CRC/COBS/length
    VERSION_MISMATCH = 6   # detail = (peer version << 8) | own version
    LINK_LOST = 7          # no valid host frame for link timeout; detail = ms since last
    DRIVER_FAULT = 8       # Pololu G2 FLT pin asserted; detail = 0
    RX_OVERFLOW = 9        # received frames longer than MAX; detail = count
    TX_OVERFLOW = 10       # frames dropped because the TX buffer was full; detail = count
    DUTY_CLAMPED = 11      # |duty| > 100 % clamped; detail = IEEE-754 bits of the request


#: HELLO.reset_cause values: the SAM3X reset controller's RSTC_SR.RSTTYP field.
RESET_CAUSES = {0: "power-on", 1: "backup", 2: "hardware watchdog", 3: "software", 4: "user (reset pin)"}


class FaultFlag(IntFlag):
    STOPS_MOTOR = 0x01  # the condition forced the output to 0
    CLEARED = 0x02      # the condition has ended
    LATCHED = 0x04      # needs a new session (HELLO) once the condition is gone


#: Fault codes that force the output to 0 (docs/protocol.md s. 7).
FAULT_STOPS_MOTOR = frozenset({FaultCode.WATCHDOG_TIMEOUT, FaultCode.BAD_COMMAND,
                               FaultCode.LOW_BATTERY, FaultCode.VERSION_MISMATCH,
                               FaultCode.LINK_LOST, FaultCode.DRIVER_FAULT})


class NackReason(IntEnum):
    NOT_LINKED = 1        # command before the HELLO handshake
    NON_FINITE = 2        # NaN or infinite duty
    STALE = 3             # sequence number not newer than the last accepted command
    UNKNOWN_TYPE = 4
    BAD_LENGTH = 5
    WRONG_DIRECTION = 6   # a device-to-host type sent by the host
    VERSION_MISMATCH = 7
    FAULT_LATCHED = 8     # a latched fault (low battery, driver fault) is active


class Verdict(str, Enum):
    """Outcome of decoding one delimited frame. Values are the names used in the vectors."""
    OK = "ok"
    COBS_ERROR = "cobs_error"
    TOO_SHORT = "too_short"
    TOO_LONG = "too_long"
    BAD_CRC = "bad_crc"
    WRONG_VERSION = "wrong_version"
    UNKNOWN_TYPE = "unknown_type"
    BAD_LENGTH = "bad_length"


# ----------------------------------------------------------------------------- primitives
def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR)."""
    return binascii.crc_hqx(data, 0xFFFF)


class CobsError(ValueError):
    pass


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode `data` (the result contains no 0x00; the delimiter is not appended)."""
    out = bytearray()
    runs = bytes(data).split(b"\x00")
    last = len(runs) - 1
    for i, run in enumerate(runs):
        n = len(run)
        pos = 0
        full = False
        while n - pos >= 254:
            out.append(0xFF)
            out += run[pos:pos + 254]
            pos += 254
            full = True
        rest = n - pos
        # A run that ended exactly on a full block at the very end needs no final code byte.
        if rest or i != last or not full:
            out.append(rest + 1)
            out += run[pos:]
    return bytes(out)


def cobs_decode(encoded: bytes) -> bytes:
    """Decode one COBS block (without its delimiter). Raises CobsError on malformed input."""
    encoded = bytes(encoded)
    if 0 in encoded:
        raise CobsError("0x00 inside a COBS block")
    out = bytearray()
    i = 0
    n = len(encoded)
    while i < n:
        code = encoded[i]
        j = i + code
        if j > n:
            raise CobsError(f"COBS code {code} at offset {i} runs past the end ({n} bytes)")
        out += encoded[i + 1:j]
        i = j
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# ----------------------------------------------------------------------------- messages
def _u(value: int, bits: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not 0 <= value < (1 << bits):
        raise ValueError(f"{name}={value} out of range for u{bits}")
    return int(value)


def _s(value: int, bits: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not -(1 << (bits - 1)) <= value < (1 << (bits - 1)):
        raise ValueError(f"{name}={value} out of range for i{bits}")
    return int(value)


@dataclass(frozen=True)
class Hello:
    """HELLO (0x01), both directions. Layout frozen in every protocol version (s. 4.1)."""
    role: int = Role.HOST
    flags: int = 0
    fw_version: Tuple[int, int, int] = (0, 1, 0)
    reset_cause: int = 0          # device: why it last reset (RESET_CAUSES); host: 0
    counts_per_rev: int = 0
    sensor_period_us: int = 0
    cmd_timeout_ms: int = 0
    name: str = "iajr-hst"

    TYPE: ClassVar[MsgType] = MsgType.HELLO
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<BBBBBBHHH8s")

    def pack(self) -> bytes:
        name = self.name.encode("ascii")
        if len(name) > 8:
            raise ValueError(f"HELLO name {self.name!r} longer than 8 ASCII characters")
        major, minor, patch = self.fw_version
        return self.STRUCT.pack(_u(self.role, 8, "role"), _u(self.flags, 8, "flags"),
                                _u(major, 8, "fw_major"), _u(minor, 8, "fw_minor"),
                                _u(patch, 8, "fw_patch"), _u(self.reset_cause, 8, "reset_cause"),
                                _u(self.counts_per_rev, 16, "counts_per_rev"),
                                _u(self.sensor_period_us, 16, "sensor_period_us"),
                                _u(self.cmd_timeout_ms, 16, "cmd_timeout_ms"), name)

    @classmethod
    def unpack(cls, body: bytes) -> "Hello":
        role, flags, ma, mi, pa, cause, cpr, period, timeout, name = cls.STRUCT.unpack(body)
        return cls(role, flags, (ma, mi, pa), cause, cpr, period, timeout,
                   name.rstrip(b"\x00").decode("ascii", errors="replace"))

    @property
    def is_reply(self) -> bool:
        return bool(self.flags & HelloFlag.REPLY)

    @property
    def is_refused(self) -> bool:
        return bool(self.flags & HelloFlag.REFUSED)

    @property
    def reset_cause_name(self) -> str:
        return RESET_CAUSES.get(self.reset_cause, f"unknown ({self.reset_cause})")

    @property
    def fw_version_str(self) -> str:
        return "%d.%d.%d" % tuple(self.fw_version)


@dataclass(frozen=True)
class Heartbeat:
    """HEARTBEAT (0x02), both directions; an ECHO answers one and carries its timestamp."""
    t_us: int = 0
    echo_t_us: int = 0
    echo_hold_us: int = 0
    flags: int = 0

    TYPE: ClassVar[MsgType] = MsgType.HEARTBEAT
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<IIIB")

    def pack(self) -> bytes:
        return self.STRUCT.pack(_u(self.t_us, 32, "t_us"), _u(self.echo_t_us, 32, "echo_t_us"),
                                _u(self.echo_hold_us, 32, "echo_hold_us"),
                                _u(self.flags, 8, "flags"))

    @classmethod
    def unpack(cls, body: bytes) -> "Heartbeat":
        return cls(*cls.STRUCT.unpack(body))

    @property
    def is_echo(self) -> bool:
        return bool(self.flags & HeartbeatFlag.ECHO)


@dataclass(frozen=True)
class SensorFrame:
    """SENSOR (0x10), device -> host, every sensor period (10 ms) while a session is up."""
    t_us: int = 0                 # device micros() when sampled (wraps at 2^32)
    count: int = 0                # quadrature count within the revolution, 0..cpr-1
    revolutions: int = 0          # signed revolution counter
    ir_adc: int = 0               # Sharp IR, raw 12-bit ADC (0..4095)
    battery_mv: int = 0           # battery voltage [mV]
    rc_us: Tuple[int, ...] = (0,) * RC_CHANNELS  # RC pulse widths [us], 0 = no valid pulse
    duty_cp: int = 0              # duty applied at the output [0.01 %], -10000..10000
    last_cmd_seq: int = 0         # sequence number of the last accepted PWM (see CMD_SEEN)
    flags: int = 0                # SensorFlag bits

    TYPE: ClassVar[MsgType] = MsgType.SENSOR
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<IHiHH6HhHH")

    def pack(self) -> bytes:
        rc = tuple(self.rc_us)
        if len(rc) != RC_CHANNELS:
            raise ValueError(f"rc_us needs {RC_CHANNELS} channels, got {len(rc)}")
        return self.STRUCT.pack(_u(self.t_us, 32, "t_us"), _u(self.count, 16, "count"),
                                _s(self.revolutions, 32, "revolutions"),
                                _u(self.ir_adc, 16, "ir_adc"), _u(self.battery_mv, 16, "battery_mv"),
                                *(_u(w, 16, "rc_us") for w in rc), _s(self.duty_cp, 16, "duty_cp"),
                                _u(self.last_cmd_seq, 16, "last_cmd_seq"), _u(self.flags, 16, "flags"))

    @classmethod
    def unpack(cls, body: bytes) -> "SensorFrame":
        v = cls.STRUCT.unpack(body)
        return cls(v[0], v[1], v[2], v[3], v[4], tuple(v[5:11]), v[11], v[12], v[13])

    def has(self, flag: SensorFlag) -> bool:
        return bool(self.flags & flag)

    @property
    def duty_percent(self) -> float:
        return self.duty_cp / 100.0

    def encoder_angle(self, counts_per_rev: int) -> float:
        """Unwrapped encoder angle theta_hat [rad] = 2 pi (revolutions + count / cpr)."""
        return 2.0 * math.pi * (self.revolutions + self.count / counts_per_rev)


@dataclass(frozen=True)
class Fault:
    """FAULT (0x11), device -> host: an event (raised, or CLEARED) of a fault or warning."""
    code: int = 0
    flags: int = 0
    occurrences: int = 0
    detail: int = 0

    TYPE: ClassVar[MsgType] = MsgType.FAULT
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<BBHI")

    def pack(self) -> bytes:
        return self.STRUCT.pack(_u(self.code, 8, "code"), _u(self.flags, 8, "flags"),
                                _u(self.occurrences, 16, "occurrences"), _u(self.detail, 32, "detail"))

    @classmethod
    def unpack(cls, body: bytes) -> "Fault":
        return cls(*cls.STRUCT.unpack(body))

    @property
    def code_name(self) -> str:
        try:
            return FaultCode(self.code).name
        except ValueError:
            return f"UNKNOWN_{self.code}"

    def describe(self) -> str:
        flags = FaultFlag(self.flags & 0x07)
        state = "cleared" if flags & FaultFlag.CLEARED else "raised"
        motor = ", motor stopped" if flags & FaultFlag.STOPS_MOTOR and state == "raised" else ""
        return f"{self.code_name} {state} (detail {self.detail}, {self.occurrences}x{motor})"


@dataclass(frozen=True)
class Nack:
    """NACK (0x12), device -> host: a host frame (seq, type) was refused for `reason`."""
    seq: int = 0
    type: int = 0
    reason: int = 0

    TYPE: ClassVar[MsgType] = MsgType.NACK
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<HBB")

    def pack(self) -> bytes:
        return self.STRUCT.pack(_u(self.seq, 16, "seq"), _u(self.type, 8, "type"),
                                _u(self.reason, 8, "reason"))

    @classmethod
    def unpack(cls, body: bytes) -> "Nack":
        return cls(*cls.STRUCT.unpack(body))

    @property
    def reason_name(self) -> str:
        try:
            return NackReason(self.reason).name
        except ValueError:
            return f"UNKNOWN_{self.reason}"


@dataclass(frozen=True)
class PwmCommand:
    """PWM (0x20), host -> device: duty in percent of full PWM, IEEE-754 single, +/-100."""
    duty_percent: float = 0.0

    TYPE: ClassVar[MsgType] = MsgType.PWM
    STRUCT: ClassVar[struct.Struct] = struct.Struct("<f")

    def pack(self) -> bytes:
        return self.STRUCT.pack(self.duty_percent)

    @classmethod
    def unpack(cls, body: bytes) -> "PwmCommand":
        return cls(cls.STRUCT.unpack(body)[0])


Message = Union[Hello, Heartbeat, SensorFrame, Fault, Nack, PwmCommand]
MESSAGE_CLASSES: Dict[int, Type] = {c.TYPE: c for c in (Hello, Heartbeat, SensorFrame, Fault, Nack,
                                                        PwmCommand)}
BODY_LENGTH: Dict[int, int] = {t: c.STRUCT.size for t, c in MESSAGE_CLASSES.items()}
assert max(BODY_LENGTH.values()) + MIN_RAW_FRAME <= MAX_RAW_FRAME


@dataclass(frozen=True)
class Frame:
    seq: int
    message: Message
    version: int = PROTOCOL_VERSION

    @property
    def type(self) -> MsgType:
        return self.message.TYPE


# ----------------------------------------------------------------------------- errors
class CommandRejected(ValueError):
    """A PWM duty refused before it reaches the wire; `reason` is 'non_finite', 'out_of_range'
    or 'not_a_number'."""

    def __init__(self, duty, reason: str):
        self.duty = duty
        self.reason = reason
        what = {"non_finite": "it is not finite",
                "out_of_range": f"it is outside +/-{DUTY_LIMIT_PERCENT:g} %",
                "not_a_number": "it is not a real number"}[reason]
        super().__init__(f"PWM duty {duty!r} % refused: {what}")


class ProtocolVersionError(RuntimeError):
    pass


class FrameError(ValueError):
    def __init__(self, verdict: Verdict, message: str, peer_version: Optional[int] = None,
                 peer_hello: Optional[Hello] = None):
        super().__init__(f"{verdict.value}: {message}")
        self.verdict = verdict
        self.peer_version = peer_version
        self.peer_hello = peer_hello


@dataclass(frozen=True)
class VersionMismatch:
    """A CRC-valid frame of another protocol version was received."""
    peer_version: int
    peer_hello: Optional[Hello] = None
    own_version: int = PROTOCOL_VERSION

    def message(self) -> str:
        if self.peer_hello is not None:
            h = self.peer_hello
            role = "device" if h.role == Role.DEVICE else "host"
            who = f"the {role} '{h.name}' (firmware {h.fw_version_str})"
        else:
            who = "the peer"
        return (f"serial protocol version mismatch: {who} speaks iajr serial protocol "
                f"v{self.peer_version}, this side speaks v{self.own_version}. Flash the firmware "
                f"that matches this host (firmware/iajr_due) or update the host software; "
                f"the motor stays at 0 % until both match.")

    def error(self) -> ProtocolVersionError:
        return ProtocolVersionError(self.message())


# ----------------------------------------------------------------------------- encode / decode
def validate_duty(duty) -> float:
    """Return `duty` as float if it is a finite real within +/-100 %, else raise CommandRejected.
    (The bridge refuses such commands; the firmware would clamp or refuse them too.)"""
    if isinstance(duty, bool) or not isinstance(duty, numbers.Real):
        raise CommandRejected(duty, "not_a_number")
    d = float(duty)
    if not math.isfinite(d):
        raise CommandRejected(duty, "non_finite")
    if abs(d) > DUTY_LIMIT_PERCENT:
        raise CommandRejected(duty, "out_of_range")
    return d


def pwm_command(duty) -> PwmCommand:
    return PwmCommand(validate_duty(duty))


def host_hello(name: str = "iajr-hst", fw_version: Tuple[int, int, int] = (0, 1, 0)) -> Hello:
    return Hello(role=Role.HOST, flags=0, fw_version=fw_version, name=name)


def encode_raw(message: Message, seq: int, *, version: int = PROTOCOL_VERSION) -> bytes:
    """Header + body + CRC, before COBS."""
    head = struct.pack("<BBH", _u(version, 8, "version"), message.TYPE, _u(seq, 16, "seq"))
    head += message.pack()
    return head + struct.pack("<H", crc16(head))


def encode_frame(message: Message, seq: int, *, version: int = PROTOCOL_VERSION,
                 check: bool = True) -> bytes:
    """Wire bytes of one frame: COBS(header + body + CRC) followed by the 0x00 delimiter.

    With check=True (the default) a PWM duty that is NaN, infinite or beyond +/-100 % raises
    CommandRejected and nothing is produced; check=False lets tests build such frames.
    """
    if check and isinstance(message, PwmCommand):
        validate_duty(message.duty_percent)
    return cobs_encode(encode_raw(message, seq, version=version)) + b"\x00"


def decode_frame(encoded: bytes) -> Frame:
    """Decode one COBS block (delimiter stripped). Raises FrameError with a Verdict."""
    if len(encoded) > MAX_ENCODED_FRAME:
        raise FrameError(Verdict.TOO_LONG, f"{len(encoded)} encoded bytes > {MAX_ENCODED_FRAME}")
    try:
        raw = cobs_decode(encoded)
    except CobsError as e:
        raise FrameError(Verdict.COBS_ERROR, str(e)) from None
    n = len(raw)
    if n < MIN_RAW_FRAME:
        raise FrameError(Verdict.TOO_SHORT, f"{n} bytes < {MIN_RAW_FRAME}")
    crc_rx = raw[-2] | (raw[-1] << 8)
    crc_calc = crc16(raw[:-2])
    if crc_rx != crc_calc:
        raise FrameError(Verdict.BAD_CRC, f"CRC 0x{crc_rx:04x} != 0x{crc_calc:04x}")
    version, mtype, seq = raw[0], raw[1], raw[2] | (raw[3] << 8)
    body = raw[HEADER_LEN:-2]
    if version != PROTOCOL_VERSION:
        hello = None
        if mtype == MsgType.HELLO and len(body) >= Hello.STRUCT.size:
            hello = Hello.unpack(body[:Hello.STRUCT.size])
        raise FrameError(Verdict.WRONG_VERSION, f"protocol version {version}, expected "
                         f"{PROTOCOL_VERSION}", peer_version=version, peer_hello=hello)
    cls = MESSAGE_CLASSES.get(mtype)
    if cls is None:
        raise FrameError(Verdict.UNKNOWN_TYPE, f"message type 0x{mtype:02x}")
    if len(body) != cls.STRUCT.size:
        raise FrameError(Verdict.BAD_LENGTH, f"{cls.__name__} body of {len(body)} bytes, "
                         f"expected {cls.STRUCT.size}")
    return Frame(seq, cls.unpack(body), version)


class FrameEncoder:
    """Numbers outgoing frames with this side's sequence counter (+1 per frame, wraps) and
    returns them in transmit form: b"\\x00" + frame, the leading delimiter ending any line noise
    before it so that the frame survives it (docs/protocol.md s. 3)."""

    def __init__(self, first_seq: int = 0):
        self.seq = first_seq & 0xFFFF

    def encode(self, message: Message, **kwargs) -> bytes:
        wire = encode_frame(message, self.seq, **kwargs)  # raises before consuming a number
        self.seq = (self.seq + 1) & 0xFFFF
        return b"\x00" + wire


@dataclass
class DecoderStats:
    bytes_in: int = 0
    frames_good: int = 0
    frames_bad: int = 0
    by_verdict: Dict[Verdict, int] = field(default_factory=lambda: {v: 0 for v in Verdict
                                                                    if v is not Verdict.OK})
    seq_drops: int = 0       # frames missing according to the sequence numbers
    seq_reorders: int = 0    # frames whose sequence number went backwards (duplicates, restarts)

    def count(self, verdict: Verdict) -> int:
        return self.frames_good if verdict is Verdict.OK else self.by_verdict[verdict]


class FrameDecoder:
    """Streaming decoder: feed() any chunk of bytes, get the complete valid frames back.

    Never raises on bad input. Bad frames are counted per Verdict in `stats`; a frame longer than
    MAX_ENCODED_FRAME is dropped up to the next delimiter (resynchronisation). Sequence numbers of
    good frames are tracked: a gap counts as drops, a step backwards as a reorder; a HELLO resets
    the expectation (the peer may have restarted). The last CRC-valid frame of another protocol
    version is kept in `version_mismatch` (with the peer's HELLO when it was one).
    """

    def __init__(self, max_encoded: int = MAX_ENCODED_FRAME):
        self.max_encoded = max_encoded
        self.stats = DecoderStats()
        self.version_mismatch: Optional[VersionMismatch] = None
        self._buf = bytearray()
        self._discarding = False
        self._expected_seq: Optional[int] = None

    def reset(self) -> None:
        """Forget partial input and the sequence expectation (e.g. after reopening the port)."""
        self._buf.clear()
        self._discarding = False
        self._expected_seq = None

    def _bad(self, verdict: Verdict) -> None:
        self.stats.frames_bad += 1
        self.stats.by_verdict[verdict] += 1

    def feed(self, data: bytes) -> List[Frame]:
        frames: List[Frame] = []
        if not data:
            return frames
        self.stats.bytes_in += len(data)
        buf = self._buf
        buf += data
        start = 0
        while True:
            idx = buf.find(0, start)
            if idx < 0:
                break
            seg_len = idx - start
            if self._discarding:
                self._discarding = False          # end of an over-long frame, already counted
            elif seg_len == 0:
                pass                              # idle delimiter, not a frame
            elif seg_len > self.max_encoded:
                self._bad(Verdict.TOO_LONG)
            else:
                try:
                    frame = decode_frame(bytes(buf[start:idx]))
                except FrameError as e:
                    self._bad(e.verdict)
                    if e.verdict is Verdict.WRONG_VERSION:
                        self.version_mismatch = VersionMismatch(e.peer_version, e.peer_hello)
                else:
                    self._track_seq(frame)
                    self.stats.frames_good += 1
                    frames.append(frame)
            start = idx + 1
        del buf[:start]
        if len(buf) > self.max_encoded:
            if not self._discarding:
                self._bad(Verdict.TOO_LONG)
                self._discarding = True
            buf.clear()
        return frames

    def _track_seq(self, frame: Frame) -> None:
        seq = frame.seq
        if frame.type == MsgType.HELLO or self._expected_seq is None:
            self._expected_seq = (seq + 1) & 0xFFFF
            return
        gap = (seq - self._expected_seq) & 0xFFFF
        if gap == 0:
            self._expected_seq = (seq + 1) & 0xFFFF
        elif gap < 0x8000:
            self.stats.seq_drops += gap
            self._expected_seq = (seq + 1) & 0xFFFF
        else:
            self.stats.seq_reorders += 1


# ----------------------------------------------------------------------------- helpers
def heartbeat_rtt_us(now_us: int, echo: Heartbeat) -> int:
    """Round-trip time [us] from a heartbeat ECHO: host now minus the echoed host timestamp, minus
    the time the device held the heartbeat before answering (all mod 2^32)."""
    return ((now_us - echo.echo_t_us) & 0xFFFFFFFF) - echo.echo_hold_us


class MicrosUnwrapper:
    """Turn the device's wrapping u32 microsecond timestamps into a monotonic integer.

    Steps backwards (which a restarted device produces) are returned as is after `reset()`; the
    caller resets on a device HELLO.
    """

    def __init__(self):
        self._last: Optional[int] = None
        self._offset = 0

    def reset(self) -> None:
        self._last = None
        self._offset = 0

    def update(self, t_us: int) -> int:
        if self._last is not None and t_us < self._last and self._last - t_us > 0x80000000:
            self._offset += 1 << 32
        self._last = t_us
        return self._offset + t_us


# ----------------------------------------------------------------------------- host session
class HostSession:
    """The host's side of a session (docs/protocol.md s. 5, 9), without any I/O: give it the
    bytes read from the port and the time, write out what it returns. The bridge node's reader
    thread wraps one of these per connection; tests drive it against the firmware core.

        s = HostSession()
        port.write(s.start(now_us()))
        frames, reply = s.receive(port.read(4096), now_us()); port.write(reply)
        port.write(s.poll(now_us()))           # HELLO retries / heartbeats, when due
        port.write(s.command(duty))            # raises CommandRejected for NaN/inf/out of range

    Times are host microseconds (any monotonic origin, e.g. time.monotonic_ns() // 1000).
    """

    HELLO_RETRY_US = 200_000

    def __init__(self, name: str = "iajr-hst", fw_version: Tuple[int, int, int] = (0, 1, 0),
                 heartbeat_period_us: int = HOST_HEARTBEAT_PERIOD_US,
                 expected_counts_per_rev: Optional[int] = None):
        self.hello = host_hello(name, fw_version)
        self.heartbeat_period_us = heartbeat_period_us
        self.expected_counts_per_rev = expected_counts_per_rev
        self.start(0)

    def start(self, now_us: int) -> bytes:
        """(Re)start on a freshly opened port: new encoder and decoder, HELLO to send."""
        self.encoder = FrameEncoder()
        self.decoder = FrameDecoder()
        self.linked = False
        self.device_hello: Optional[Hello] = None
        self.error: Optional[ProtocolVersionError] = None
        self.last_rx_us: Optional[int] = None
        self.last_sensor_us: Optional[int] = None
        self.rtt_us: Optional[int] = None
        self.sessions = 0
        self.device_time = MicrosUnwrapper()
        self._next_hb = now_us + self.heartbeat_period_us
        return self._hello(now_us)

    def _hello(self, now_us: int) -> bytes:
        self._last_hello = now_us
        self._next_hello = now_us + self.HELLO_RETRY_US
        return self.encoder.encode(self.hello)

    def receive(self, data: bytes, now_us: int) -> Tuple[List[Frame], bytes]:
        """Decode `data`; returns the frames for the application and the bytes to send back."""
        out = b""
        frames = self.decoder.feed(data)
        for f in frames:
            self.last_rx_us = now_us
            m = f.message
            if isinstance(m, Hello):
                if m.role != Role.DEVICE:
                    continue
                if m.is_reply:
                    self.linked = True
                    self.sessions += 1
                    self.device_hello = m
                    self.device_time.reset()
                elif not m.is_refused:      # the device waits for a host: answer it,
                    self.linked = False     # unless our last HELLO is still on its way
                    self.device_hello = m
                    if now_us - self._last_hello >= self.HELLO_RETRY_US:
                        out += self._hello(now_us)
            elif isinstance(m, Heartbeat) and m.is_echo:
                self.rtt_us = heartbeat_rtt_us(now_us & 0xFFFFFFFF, m)
            elif isinstance(m, SensorFrame):
                self.last_sensor_us = now_us
        if self.decoder.version_mismatch is not None and self.error is None:
            self.error = self.decoder.version_mismatch.error()
            self.linked = False
        return frames, out

    def poll(self, now_us: int) -> bytes:
        """Bytes due now: a HELLO retry while not linked, the heartbeat while linked."""
        if self.error is not None:
            return b""                      # keep quiet: no session with a mismatched device
        if not self.linked:
            return self._hello(now_us) if now_us >= self._next_hello else b""
        if now_us >= self._next_hb:
            self._next_hb = now_us + self.heartbeat_period_us
            return self.encoder.encode(Heartbeat(t_us=now_us & 0xFFFFFFFF))
        return b""

    def command(self, duty) -> bytes:
        """A validated PWM command (CommandRejected for NaN/inf/out of range); b"" if no session."""
        cmd = pwm_command(duty)
        return self.encoder.encode(cmd) if self.linked else b""

    @property
    def counts_per_rev_mismatch(self) -> bool:
        return (self.expected_counts_per_rev is not None and self.device_hello is not None
                and self.device_hello.counts_per_rev != self.expected_counts_per_rev)

    def diagnostics(self, now_us: int) -> Dict[str, object]:
        """Link health for /diagnostics (values as plain numbers/strings)."""
        s = self.decoder.stats
        age = None if self.last_rx_us is None else (now_us - self.last_rx_us) / 1e6
        d: Dict[str, object] = {
            "linked": self.linked, "frames_good": s.frames_good, "frames_bad": s.frames_bad,
            "seq_drops": s.seq_drops, "seq_reorders": s.seq_reorders, "bytes_in": s.bytes_in,
            "last_seen_age_s": age,
            "rtt_ms": None if self.rtt_us is None else self.rtt_us / 1000.0,
            "sessions": self.sessions,
        }
        d.update({f"bad_{v.value}": n for v, n in s.by_verdict.items()})
        if self.device_hello is not None:
            h = self.device_hello
            d.update({"device": h.name, "firmware": h.fw_version_str,
                      "device_reset_cause": h.reset_cause_name,
                      "counts_per_rev": h.counts_per_rev})
        if self.counts_per_rev_mismatch:
            d["counts_per_rev_mismatch"] = (f"device {self.device_hello.counts_per_rev}, "
                                            f"configured {self.expected_counts_per_rev}")
        if self.error is not None:
            d["error"] = str(self.error)
        return d
