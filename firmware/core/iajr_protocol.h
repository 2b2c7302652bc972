// iajr serial protocol, version 1 (docs/protocol.md): frame layout, message bodies, encoder and
// a streaming decoder that resynchronises on the next 0x00 after garbage.
//
// Wire frame:  COBS( version u8 | type u8 | seq u16 | body | crc16 u16 ) 0x00
// All multi-byte fields little-endian, CRC-16/CCITT-FALSE over header + body.
#ifndef IAJR_PROTOCOL_H
#define IAJR_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

namespace iajr {

static const uint8_t kProtocolVersion = 1;
static const size_t kHeaderLen = 4;
static const size_t kCrcLen = 2;
static const size_t kMinRawFrame = kHeaderLen + kCrcLen;            // 6
static const size_t kMaxRawFrame = 64;                              // header + body + CRC
static const size_t kMaxBody = kMaxRawFrame - kMinRawFrame;         // 58
static const size_t kMaxEncodedFrame = kMaxRawFrame + 1;            // COBS adds 1 below 254
static const size_t kMaxWireFrame = kMaxEncodedFrame + 1;           // + delimiter
static const uint8_t kRcChannels = 6;

enum MsgType {
  kMsgHello = 0x01,      // both directions, layout frozen across versions
  kMsgHeartbeat = 0x02,  // both directions
  kMsgSensor = 0x10,     // device -> host
  kMsgFault = 0x11,      // device -> host
  kMsgNack = 0x12,       // device -> host
  kMsgPwm = 0x20         // host -> device
};

enum Role { kRoleHost = 0, kRoleDevice = 1 };
enum HelloFlags { kHelloReply = 0x01, kHelloRefused = 0x02 };
enum HeartbeatFlags { kHeartbeatEcho = 0x01 };

enum SensorFlags {
  kSensorIndexSeen = 0x0001,
  kSensorContact = 0x0002,
  kSensorRcLost = 0x0004,
  kSensorMotorActive = 0x0008,
  kSensorCmdSeen = 0x0010,
  kSensorLowBattery = 0x0020,
  kSensorDriverFault = 0x0040,
  kSensorWatchdogTripped = 0x0080,
  kSensorDutyClamped = 0x0100
};

enum FaultCode {
  kFaultWatchdogTimeout = 1,
  kFaultBadCommand = 2,
  kFaultRcLost = 3,
  kFaultLowBattery = 4,
  kFaultCrcErrors = 5,
  kFaultVersionMismatch = 6,
  kFaultLinkLost = 7,
  kFaultDriverFault = 8,
  kFaultRxOverflow = 9,
  kFaultTxOverflow = 10,
  kFaultDutyClamped = 11,
  kFaultCodeCount = 12  // one past the last code
};

enum FaultFlags { kFaultStopsMotor = 0x01, kFaultCleared = 0x02, kFaultLatched = 0x04 };

enum NackReason {
  kNackNotLinked = 1,
  kNackNonFinite = 2,
  kNackStale = 3,
  kNackUnknownType = 4,
  kNackBadLength = 5,
  kNackWrongDirection = 6,
  kNackVersionMismatch = 7,
  kNackFaultLatched = 8
};

enum Verdict {
  kVerdictNone = 0,  // streaming: no frame completed by this byte
  kVerdictOk,
  kVerdictCobsError,
  kVerdictTooShort,
  kVerdictTooLong,
  kVerdictBadCrc,
  kVerdictWrongVersion,
  kVerdictUnknownType,
  kVerdictBadLength,
  kVerdictCount
};

// Name used in test/vectors/protocol_vectors.json ("ok", "bad_crc", ...).
const char* verdict_name(Verdict v);

// ---------------------------------------------------------------------------- bodies
static const size_t kHelloLen = 20;
static const size_t kHeartbeatLen = 13;
static const size_t kSensorLen = 32;
static const size_t kFaultLen = 8;
static const size_t kNackLen = 4;
static const size_t kPwmLen = 4;

struct Hello {
  uint8_t role;
  uint8_t flags;
  uint8_t fw_major, fw_minor, fw_patch;
  uint8_t reset_cause;        // device: SAM3X RSTC_SR.RSTTYP; host: 0
  uint16_t counts_per_rev;    // device: encoder counts per revolution; host: 0
  uint16_t sensor_period_us;  // device: SENSOR period; host: 0
  uint16_t cmd_timeout_ms;    // device: command watchdog; host: 0
  char name[8];               // ASCII, NUL-padded, not necessarily NUL-terminated
};

struct Heartbeat {
  uint32_t t_us;
  uint32_t echo_t_us;
  uint32_t echo_hold_us;
  uint8_t flags;
};

struct SensorFrame {
  uint32_t t_us;
  uint16_t count;
  int32_t revolutions;
  uint16_t ir_adc;
  uint16_t battery_mv;
  uint16_t rc_us[kRcChannels];
  int16_t duty_cp;
  uint16_t last_cmd_seq;
  uint16_t flags;
};

struct Fault {
  uint8_t code;
  uint8_t flags;
  uint16_t occurrences;
  uint32_t detail;
};

struct Nack {
  uint16_t seq;
  uint8_t type;
  uint8_t reason;
};

struct PwmCommand {
  uint32_t duty_bits;  // IEEE-754 single, percent of full duty (kept as bits: NaN-safe)
};

// Body length of a message type, or -1 for an unknown type.
int body_length(uint8_t type);

size_t pack(const Hello& m, uint8_t* body);
size_t pack(const Heartbeat& m, uint8_t* body);
size_t pack(const SensorFrame& m, uint8_t* body);
size_t pack(const Fault& m, uint8_t* body);
size_t pack(const Nack& m, uint8_t* body);
size_t pack(const PwmCommand& m, uint8_t* body);

// Unpack a body; false if `len` is not the message's length. (HELLO accepts len >= kHelloLen so
// that a HELLO of a later version, which may append fields, can still be read.)
bool unpack(const uint8_t* body, size_t len, Hello* m);
bool unpack(const uint8_t* body, size_t len, Heartbeat* m);
bool unpack(const uint8_t* body, size_t len, SensorFrame* m);
bool unpack(const uint8_t* body, size_t len, Fault* m);
bool unpack(const uint8_t* body, size_t len, Nack* m);
bool unpack(const uint8_t* body, size_t len, PwmCommand* m);

// ---------------------------------------------------------------------------- frames
struct Frame {
  uint8_t version;
  uint8_t type;
  uint16_t seq;
  uint8_t body_len;
  uint8_t body[kMaxBody];
};

// Encodes one frame into `out`: COBS(header + body + CRC) followed by the 0x00 delimiter.
// Returns the number of wire bytes, or 0 if body_len > kMaxBody or `cap` is too small.
size_t encode_frame(uint8_t type, uint16_t seq, const uint8_t* body, size_t body_len,
                    uint8_t* out, size_t cap, uint8_t version = kProtocolVersion);

// Decodes one COBS block (delimiter stripped). On kVerdictOk *out holds the frame. For
// kVerdictWrongVersion, kVerdictUnknownType and kVerdictBadLength (all CRC-valid) *out holds the
// header and body too, so the caller can NACK or name the peer's version.
Verdict decode_frame(const uint8_t* encoded, size_t len, Frame* out);

// Byte-at-a-time decoder with resynchronisation: bytes accumulate until 0x00; an over-long
// frame is dropped up to the next 0x00 (one kVerdictTooLong). Empty frames (0x00 0x00) are idle.
class StreamDecoder {
 public:
  StreamDecoder();
  // Returns kVerdictNone unless `byte` completed a frame; then the frame's verdict.
  Verdict push(uint8_t byte, Frame* out);
  void reset();  // forget a partial frame (counters kept)
  uint32_t count(Verdict v) const { return v < kVerdictCount ? counts_[v] : 0; }
  uint32_t good() const { return counts_[kVerdictOk]; }
  uint32_t bad() const;

 private:
  uint8_t buf_[kMaxEncodedFrame];
  size_t len_;
  bool discarding_;
  uint32_t counts_[kVerdictCount];
};

// Little-endian helpers (also used by the tests).
inline void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
  p[2] = static_cast<uint8_t>(v >> 16);
  p[3] = static_cast<uint8_t>(v >> 24);
}
inline uint16_t get_u16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (static_cast<uint16_t>(p[1]) << 8));
}
inline uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

}  // namespace iajr

#endif
