// Shared helpers of the host tests: the vectors, hex, JSON <-> message bodies, a rig that runs
// the firmware core on the simulated HAL and decodes what it sends.
#ifndef IAJR_TEST_SUPPORT_H
#define IAJR_TEST_SUPPORT_H

#include <stdint.h>
#include <string.h>

#include <string>
#include <vector>

#include "iajr_core.h"
#include "mini_json.h"
#include "sim_hal.h"

const mini_json::Value& vectors();

typedef std::vector<uint8_t> Bytes;

inline Bytes from_hex(const std::string& h) {
  Bytes out;
  for (size_t i = 0; i + 1 < h.size(); i += 2) out.push_back(static_cast<uint8_t>(strtoul(h.substr(i, 2).c_str(), 0, 16)));
  return out;
}

inline std::string to_hex(const Bytes& b) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (uint8_t x : b) {
    s += d[x >> 4];
    s += d[x & 15];
  }
  return s;
}

inline int type_code(const std::string& name) {
  if (name == "HELLO") return iajr::kMsgHello;
  if (name == "HEARTBEAT") return iajr::kMsgHeartbeat;
  if (name == "SENSOR") return iajr::kMsgSensor;
  if (name == "FAULT") return iajr::kMsgFault;
  if (name == "NACK") return iajr::kMsgNack;
  if (name == "PWM") return iajr::kMsgPwm;
  return -1;
}

// Body bytes of a message given as JSON fields (the layouts of docs/protocol.md s. 4).
Bytes body_from_json(const std::string& type, const mini_json::Value& f);
// Unpacks `body` and compares every field with the JSON; returns "" or a description.
std::string compare_body(const std::string& type, const Bytes& body, const mini_json::Value& f);

// The firmware core on a SimHal, with a host-side encoder/decoder.
struct Rig {
  iajr::SimHal hal;
  iajr::Firmware fw;
  iajr::StreamDecoder dec;
  std::vector<iajr::Frame> frames;  // everything the device sent, decoded
  std::vector<iajr::Verdict> verdicts;
  uint16_t host_seq;

  explicit Rig(const iajr::Config& cfg = iajr::default_config(), uint64_t t0 = 1000000)
      : hal(), fw(hal, cfg), host_seq(0) {
    hal.now_us = t0;
    hal.battery_mv = 12000;
    fw.begin();
    collect();
  }

  void collect() {
    uint8_t buf[512];
    size_t n;
    while ((n = hal.take_output(buf, sizeof buf)) > 0) {
      for (size_t i = 0; i < n; ++i) {
        iajr::Frame f;
        const iajr::Verdict v = dec.push(buf[i], &f);
        if (v == iajr::kVerdictNone) continue;
        verdicts.push_back(v);
        if (v == iajr::kVerdictOk) frames.push_back(f);
      }
    }
  }

  void step() {
    fw.step();
    collect();
  }

  void advance(uint32_t us, uint32_t loop_us = 1000) {
    uint32_t left = us;
    while (left > 0) {
      const uint32_t d = left < loop_us ? left : loop_us;
      hal.now_us += d;
      left -= d;
      step();
    }
  }

  void send_raw(const Bytes& wire) { hal.feed(wire.data(), wire.size()); }

  void send(uint8_t type, const uint8_t* body, size_t len, uint8_t version = iajr::kProtocolVersion) {
    uint8_t wire[iajr::kMaxWireFrame + 1];
    wire[0] = 0;  // leading delimiter, as every sender transmits it
    const size_t n = iajr::encode_frame(type, host_seq++, body, len, wire + 1, iajr::kMaxWireFrame, version);
    hal.feed(wire, n + 1);
  }

  void send_hello(uint8_t version = iajr::kProtocolVersion, uint8_t role = iajr::kRoleHost) {
    iajr::Hello h;
    memset(&h, 0, sizeof h);
    h.role = role;
    memcpy(h.name, "iajr-hst", 8);
    uint8_t body[iajr::kHelloLen];
    send(iajr::kMsgHello, body, iajr::pack(h, body), version);
  }

  void send_pwm(float duty) {
    uint32_t bits;
    memcpy(&bits, &duty, 4);
    send_pwm_bits(bits);
  }

  void send_pwm_bits(uint32_t bits) {
    iajr::PwmCommand c;
    c.duty_bits = bits;
    uint8_t body[iajr::kPwmLen];
    send(iajr::kMsgPwm, body, iajr::pack(c, body));
  }

  void handshake() {
    send_hello();
    step();
  }

  size_t count(uint8_t type) const {
    size_t n = 0;
    for (const auto& f : frames) n += f.type == type;
    return n;
  }

  std::vector<iajr::Frame> of_type(uint8_t type) const {
    std::vector<iajr::Frame> out;
    for (const auto& f : frames)
      if (f.type == type) out.push_back(f);
    return out;
  }

  bool last_sensor(iajr::SensorFrame* s) const {
    for (size_t i = frames.size(); i-- > 0;) {
      if (frames[i].type == iajr::kMsgSensor) return iajr::unpack(frames[i].body, frames[i].body_len, s);
    }
    return false;
  }

  // FAULT frames with `code` sent so far.
  std::vector<iajr::Fault> faults(uint8_t code) const {
    std::vector<iajr::Fault> out;
    for (const auto& f : of_type(iajr::kMsgFault)) {
      iajr::Fault x;
      if (iajr::unpack(f.body, f.body_len, &x) && x.code == code) out.push_back(x);
    }
    return out;
  }

  std::vector<iajr::Nack> nacks() const {
    std::vector<iajr::Nack> out;
    for (const auto& f : of_type(iajr::kMsgNack)) {
      iajr::Nack x;
      if (iajr::unpack(f.body, f.body_len, &x)) out.push_back(x);
    }
    return out;
  }

  iajr::Firmware::Status status() const {
    iajr::Firmware::Status s;
    fw.get_status(&s);
    return s;
  }
};

#endif
