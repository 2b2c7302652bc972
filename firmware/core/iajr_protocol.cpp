#include "iajr_protocol.h"

#include <string.h>

#include "iajr_cobs.h"
#include "iajr_crc16.h"

namespace iajr {

const char* verdict_name(Verdict v) {
  switch (v) {
    case kVerdictNone: return "none";
    case kVerdictOk: return "ok";
    case kVerdictCobsError: return "cobs_error";
    case kVerdictTooShort: return "too_short";
    case kVerdictTooLong: return "too_long";
    case kVerdictBadCrc: return "bad_crc";
    case kVerdictWrongVersion: return "wrong_version";
    case kVerdictUnknownType: return "unknown_type";
    case kVerdictBadLength: return "bad_length";
    default: return "?";
  }
}

int body_length(uint8_t type) {
  switch (type) {
    case kMsgHello: return static_cast<int>(kHelloLen);
    case kMsgHeartbeat: return static_cast<int>(kHeartbeatLen);
    case kMsgSensor: return static_cast<int>(kSensorLen);
    case kMsgFault: return static_cast<int>(kFaultLen);
    case kMsgNack: return static_cast<int>(kNackLen);
    case kMsgPwm: return static_cast<int>(kPwmLen);
    default: return -1;
  }
}

// ---------------------------------------------------------------------------- pack
size_t pack(const Hello& m, uint8_t* b) {
  b[0] = m.role;
  b[1] = m.flags;
  b[2] = m.fw_major;
  b[3] = m.fw_minor;
  b[4] = m.fw_patch;
  b[5] = m.reset_cause;
  put_u16(b + 6, m.counts_per_rev);
  put_u16(b + 8, m.sensor_period_us);
  put_u16(b + 10, m.cmd_timeout_ms);
  memcpy(b + 12, m.name, 8);
  return kHelloLen;
}

size_t pack(const Heartbeat& m, uint8_t* b) {
  put_u32(b, m.t_us);
  put_u32(b + 4, m.echo_t_us);
  put_u32(b + 8, m.echo_hold_us);
  b[12] = m.flags;
  return kHeartbeatLen;
}

size_t pack(const SensorFrame& m, uint8_t* b) {
  put_u32(b, m.t_us);
  put_u16(b + 4, m.count);
  put_u32(b + 6, static_cast<uint32_t>(m.revolutions));
  put_u16(b + 10, m.ir_adc);
  put_u16(b + 12, m.battery_mv);
  for (uint8_t i = 0; i < kRcChannels; ++i) put_u16(b + 14 + 2 * i, m.rc_us[i]);
  put_u16(b + 26, static_cast<uint16_t>(m.duty_cp));
  put_u16(b + 28, m.last_cmd_seq);
  put_u16(b + 30, m.flags);
  return kSensorLen;
}

size_t pack(const Fault& m, uint8_t* b) {
  b[0] = m.code;
  b[1] = m.flags;
  put_u16(b + 2, m.occurrences);
  put_u32(b + 4, m.detail);
  return kFaultLen;
}

size_t pack(const Nack& m, uint8_t* b) {
  put_u16(b, m.seq);
  b[2] = m.type;
  b[3] = m.reason;
  return kNackLen;
}

size_t pack(const PwmCommand& m, uint8_t* b) {
  put_u32(b, m.duty_bits);
  return kPwmLen;
}

// ---------------------------------------------------------------------------- unpack
bool unpack(const uint8_t* b, size_t len, Hello* m) {
  if (len < kHelloLen) return false;
  m->role = b[0];
  m->flags = b[1];
  m->fw_major = b[2];
  m->fw_minor = b[3];
  m->fw_patch = b[4];
  m->reset_cause = b[5];
  m->counts_per_rev = get_u16(b + 6);
  m->sensor_period_us = get_u16(b + 8);
  m->cmd_timeout_ms = get_u16(b + 10);
  memcpy(m->name, b + 12, 8);
  return true;
}

bool unpack(const uint8_t* b, size_t len, Heartbeat* m) {
  if (len != kHeartbeatLen) return false;
  m->t_us = get_u32(b);
  m->echo_t_us = get_u32(b + 4);
  m->echo_hold_us = get_u32(b + 8);
  m->flags = b[12];
  return true;
}

bool unpack(const uint8_t* b, size_t len, SensorFrame* m) {
  if (len != kSensorLen) return false;
  m->t_us = get_u32(b);
  m->count = get_u16(b + 4);
  m->revolutions = static_cast<int32_t>(get_u32(b + 6));
  m->ir_adc = get_u16(b + 10);
  m->battery_mv = get_u16(b + 12);
  for (uint8_t i = 0; i < kRcChannels; ++i) m->rc_us[i] = get_u16(b + 14 + 2 * i);
  m->duty_cp = static_cast<int16_t>(get_u16(b + 26));
  m->last_cmd_seq = get_u16(b + 28);
  m->flags = get_u16(b + 30);
  return true;
}

bool unpack(const uint8_t* b, size_t len, Fault* m) {
  if (len != kFaultLen) return false;
  m->code = b[0];
  m->flags = b[1];
  m->occurrences = get_u16(b + 2);
  m->detail = get_u32(b + 4);
  return true;
}

bool unpack(const uint8_t* b, size_t len, Nack* m) {
  if (len != kNackLen) return false;
  m->seq = get_u16(b);
  m->type = b[2];
  m->reason = b[3];
  return true;
}

bool unpack(const uint8_t* b, size_t len, PwmCommand* m) {
  if (len != kPwmLen) return false;
  m->duty_bits = get_u32(b);
  return true;
}

// ---------------------------------------------------------------------------- frames
size_t encode_frame(uint8_t type, uint16_t seq, const uint8_t* body, size_t body_len,
                    uint8_t* out, size_t cap, uint8_t version) {
  if (body_len > kMaxBody) return 0;
  uint8_t raw[kMaxRawFrame];
  raw[0] = version;
  raw[1] = type;
  put_u16(raw + 2, seq);
  if (body_len) memcpy(raw + kHeaderLen, body, body_len);
  const size_t n = kHeaderLen + body_len;
  put_u16(raw + n, crc16_ccitt_false(raw, n));
  if (cap < 1) return 0;
  const size_t enc = cobs_encode(raw, n + kCrcLen, out, cap - 1);
  if (enc == 0) return 0;
  out[enc] = 0x00;
  return enc + 1;
}

Verdict decode_frame(const uint8_t* encoded, size_t len, Frame* out) {
  if (len > kMaxEncodedFrame) return kVerdictTooLong;
  uint8_t raw[kMaxEncodedFrame];
  size_t n = 0;
  if (!cobs_decode(encoded, len, raw, sizeof raw, &n)) return kVerdictCobsError;
  if (n < kMinRawFrame) return kVerdictTooShort;
  if (n > kMaxRawFrame) return kVerdictTooLong;
  const uint16_t crc_rx = get_u16(raw + n - kCrcLen);
  if (crc16_ccitt_false(raw, n - kCrcLen) != crc_rx) return kVerdictBadCrc;
  out->version = raw[0];
  out->type = raw[1];
  out->seq = get_u16(raw + 2);
  out->body_len = static_cast<uint8_t>(n - kMinRawFrame);
  memcpy(out->body, raw + kHeaderLen, out->body_len);
  if (out->version != kProtocolVersion) return kVerdictWrongVersion;
  const int expected = body_length(out->type);
  if (expected < 0) return kVerdictUnknownType;
  if (static_cast<int>(out->body_len) != expected) return kVerdictBadLength;
  return kVerdictOk;
}

StreamDecoder::StreamDecoder() : len_(0), discarding_(false) {
  for (int i = 0; i < kVerdictCount; ++i) counts_[i] = 0;
}

void StreamDecoder::reset() {
  len_ = 0;
  discarding_ = false;
}

uint32_t StreamDecoder::bad() const {
  uint32_t total = 0;
  for (int i = kVerdictCobsError; i < kVerdictCount; ++i) total += counts_[i];
  return total;
}

Verdict StreamDecoder::push(uint8_t byte, Frame* out) {
  if (byte != 0x00) {
    if (discarding_) return kVerdictNone;
    if (len_ >= kMaxEncodedFrame) {
      discarding_ = true;
      len_ = 0;
      ++counts_[kVerdictTooLong];
      return kVerdictTooLong;
    }
    buf_[len_++] = byte;
    return kVerdictNone;
  }
  // delimiter
  if (discarding_) {
    discarding_ = false;
    return kVerdictNone;
  }
  if (len_ == 0) return kVerdictNone;  // idle
  const Verdict v = decode_frame(buf_, len_, out);
  len_ = 0;
  ++counts_[v];
  return v;
}

}  // namespace iajr
