#include "iajr_firmware.h"

#include <string.h>

namespace iajr {

namespace {

const size_t kRxChunk = 32;
const size_t kRxBudgetPerStep = 256;  // bytes decoded per step at most (keeps step() short)
const uint32_t kRefusalPeriodUs = 100000;  // at most one REFUSED HELLO per 100 ms
const float kDutyLimit = 100.0f;

inline bool reached(uint32_t now, uint32_t deadline) {
  return static_cast<int32_t>(now - deadline) >= 0;
}

inline bool seq_newer(uint16_t a, uint16_t b) {
  const uint16_t d = static_cast<uint16_t>(a - b);
  return d != 0 && d < 0x8000u;
}

}  // namespace

// ------------------------------------------------------------------------------ helpers
int16_t Firmware::to_centi_percent(float duty) {
  const float x = duty * 100.0f;
  int32_t i = static_cast<int32_t>(x);  // toward zero; |x| <= 10000 so exact
  const float frac = x - static_cast<float>(i);  // exact for |x| < 2^23
  if (frac >= 0.5f) {
    ++i;
  } else if (frac <= -0.5f) {
    --i;
  }
  return static_cast<int16_t>(i);
}

void Firmware::split_count(int32_t relative, uint16_t cpr, uint16_t* count, int32_t* revs) {
  const int32_t n = static_cast<int32_t>(cpr);
  int32_t q = relative / n;
  int32_t r = relative % n;
  if (r < 0) {
    r += n;
    --q;
  }
  *count = static_cast<uint16_t>(r);
  *revs = q;
}

int32_t Firmware::centered_mod(int32_t d, uint16_t n) {
  const int32_t m = static_cast<int32_t>(n);
  int32_t r = d % m;
  if (r < 0) r += m;
  if (r >= (m + 1) / 2) r -= m;
  return r;
}

// ------------------------------------------------------------------------------ life cycle
Firmware::Firmware(Hal& hal, const Config& config) : hal_(hal), cfg_(config) {
  if (cfg_.counts_per_rev == 0) cfg_.counts_per_rev = 1;  // never divide by zero
  if (cfg_.sensor_period_us == 0) cfg_.sensor_period_us = 1;
  state_ = kWaiting;
  now_ = 0;
  tx_seq_ = 0;
  peer_version_ = 0;
  last_host_us_ = last_cmd_us_ = next_sensor_us_ = next_hello_us_ = last_refusal_us_ = 0;
  refusal_sent_ = false;
  host_seq_valid_ = false;
  host_seq_expected_ = 0;
  duty_cp_ = 0;
  motor_active_ = cmd_seen_ = watchdog_tripped_ = clamped_ = false;
  last_cmd_seq_ = 0;
  written_cp_ = 0;
  written_valid_ = false;
  enc_ref_ = 0;
  enc_index_count_ = 0;
  index_seen_ = false;
  count_ = 0;
  revs_ = 0;
  ir_ = batt_ = 0;
  for (uint8_t i = 0; i < kRcChannels; ++i) rc_us_[i] = 0;
  rc_lost_ = rc_evaluated_ = false;
  contact_ = contact_raw_ = false;
  contact_change_us_ = 0;
  batt_low_pending_ = low_batt_latched_ = false;
  batt_low_since_ = 0;
  drv_pending_ = drv_latched_ = drv_now_ = false;
  drv_since_ = 0;
  memset(reports_, 0, sizeof reports_);
  reported_crc_ = reported_too_long_ = reported_tx_dropped_ = 0;
  memset(&st_, 0, sizeof st_);
  memset(&frame_, 0, sizeof frame_);
}

void Firmware::begin() {
  hal_.write_motor(0, false);
  written_cp_ = 0;
  written_valid_ = true;
  const uint32_t now = hal_.micros();
  now_ = now;
  contact_ = contact_raw_ = hal_.read_contact();
  contact_change_us_ = now;
  state_ = kWaiting;
  send_hello(0);
  sample_sensors(now);
  next_hello_us_ = now + cfg_.hello_period_us;
  next_sensor_us_ = now + cfg_.sensor_period_us;
}

void Firmware::step() {
  const uint32_t now = hal_.micros();
  now_ = now;
  hal_.kick_watchdog();
  process_rx(now);
  update_contact(now);
  check_driver(now);
  check_timeouts(now);
  if (reached(now, next_sensor_us_)) {
    sample_sensors(now);
    if (state_ == kLinked) send_sensor(now);
    next_sensor_us_ += cfg_.sensor_period_us;
    if (reached(now, next_sensor_us_)) next_sensor_us_ = now + cfg_.sensor_period_us;  // behind
  }
  if (state_ == kWaiting && reached(now, next_hello_us_)) {
    send_hello(0);
    next_hello_us_ = now + cfg_.hello_period_us;
  }
  check_counters();
  flush_reports(now);
  apply_output();
}

// ------------------------------------------------------------------------------ receive
void Firmware::process_rx(uint32_t now) {
  uint8_t buf[kRxChunk];
  size_t total = 0;
  while (total < kRxBudgetPerStep) {
    const size_t n = hal_.serial_read(buf, sizeof buf);
    if (n == 0) break;
    total += n;
    for (size_t i = 0; i < n; ++i) {
      const Verdict v = dec_.push(buf[i], &frame_);
      if (v == kVerdictNone) continue;
      if (v == kVerdictOk) {
        handle_frame(frame_, now);
      } else {
        handle_bad(v, frame_, now);
      }
    }
  }
}

void Firmware::handle_frame(const Frame& f, uint32_t now) {
  last_host_us_ = now;
  ++st_.rx_good;
  if (f.type == kMsgHello || !host_seq_valid_) {
    host_seq_valid_ = true;  // a HELLO may come from a restarted host: no gap accounting
    host_seq_expected_ = static_cast<uint16_t>(f.seq + 1);
  } else {
    const uint16_t gap = static_cast<uint16_t>(f.seq - host_seq_expected_);
    if (gap < 0x8000u) {  // 0 = in order; otherwise `gap` frames went missing
      st_.host_seq_drops += gap;
      host_seq_expected_ = static_cast<uint16_t>(f.seq + 1);
    }  // else: went backwards (duplicate); keep the expectation
  }
  switch (f.type) {
    case kMsgHello: handle_hello(f, now); break;
    case kMsgHeartbeat: handle_heartbeat(f, now); break;
    case kMsgPwm: handle_pwm(f, now); break;
    default: refuse(f, kNackWrongDirection); ++st_.rx_nacked; break;  // device-only types
  }
}

void Firmware::handle_bad(Verdict v, const Frame& f, uint32_t now) {
  switch (v) {
    case kVerdictWrongVersion:
      ++st_.rx_wrong_version;
      if (f.type == kMsgHello) {
        peer_version_ = f.version;
        if (state_ == kLinked) end_session(now);
        stop_motor();
        if (!refusal_sent_ || now - last_refusal_us_ >= kRefusalPeriodUs) {
          send_hello(kHelloRefused);  // the host reads our version from this frozen layout
          refusal_sent_ = true;
          last_refusal_us_ = now;
        }
        report(kFaultVersionMismatch,
              (static_cast<uint32_t>(f.version) << 8) | kProtocolVersion, kFaultStopsMotor);
      } else {
        report(kFaultVersionMismatch, (static_cast<uint32_t>(f.version) << 8) | kProtocolVersion,
              0);
      }
      break;
    case kVerdictUnknownType:
      ++st_.rx_nacked;
      refuse(f, kNackUnknownType);
      break;
    case kVerdictBadLength:
      ++st_.rx_nacked;
      refuse(f, kNackBadLength);
      break;
    default:
      break;  // counted by the decoder, reported by check_counters()
  }
}

void Firmware::refuse(const Frame& f, uint8_t reason) {
  Nack n;
  n.seq = f.seq;
  n.type = f.type;
  n.reason = reason;
  uint8_t body[kNackLen];
  send(kMsgNack, body, pack(n, body));
}

void Firmware::handle_hello(const Frame& f, uint32_t now) {
  Hello h;
  if (!unpack(f.body, f.body_len, &h)) return;
  peer_version_ = f.version;
  if (h.role != kRoleHost) {
    ++st_.rx_nacked;
    refuse(f, kNackWrongDirection);
    return;
  }
  start_session(now);
  send_hello(kHelloReply);
}

void Firmware::handle_heartbeat(const Frame& f, uint32_t now) {
  Heartbeat hb;
  if (!unpack(f.body, f.body_len, &hb)) return;
  if (hb.flags & kHeartbeatEcho) return;  // an answer to a heartbeat we never send
  Heartbeat echo;
  const uint32_t t = hal_.micros();
  echo.t_us = t;
  echo.echo_t_us = hb.t_us;
  echo.echo_hold_us = t - now;
  echo.flags = kHeartbeatEcho;
  uint8_t body[kHeartbeatLen];
  send(kMsgHeartbeat, body, pack(echo, body));
}

void Firmware::handle_pwm(const Frame& f, uint32_t now) {
  PwmCommand c;
  if (!unpack(f.body, f.body_len, &c)) return;
  if (state_ != kLinked) {
    ++st_.cmd_refused;
    refuse(f, kNackNotLinked);
    return;
  }
  if (!duty_is_finite(c.duty_bits)) {
    ++st_.cmd_refused;
    refuse(f, kNackNonFinite);
    stop_motor();
    report(kFaultBadCommand, kNackNonFinite, kFaultStopsMotor);
    return;
  }
  if (cmd_seen_ && !seq_newer(f.seq, last_cmd_seq_)) {
    ++st_.cmd_refused;
    refuse(f, kNackStale);
    return;
  }
  if (low_batt_latched_ || drv_latched_) {
    ++st_.cmd_refused;
    refuse(f, kNackFaultLatched);
    return;
  }
  float d;
  memcpy(&d, &c.duty_bits, sizeof d);
  bool clamped = false;
  if (d > kDutyLimit) {
    d = kDutyLimit;
    clamped = true;
  } else if (d < -kDutyLimit) {
    d = -kDutyLimit;
    clamped = true;
  }
  duty_cp_ = to_centi_percent(d);
  motor_active_ = true;
  watchdog_tripped_ = false;
  clamped_ = clamped;
  last_cmd_us_ = now;
  last_cmd_seq_ = f.seq;
  cmd_seen_ = true;
  ++st_.cmd_accepted;
  if (clamped) {
    ++st_.cmd_clamped;
    report(kFaultDutyClamped, c.duty_bits, 0);
  }
}

// ------------------------------------------------------------------------------ sessions
void Firmware::start_session(uint32_t now) {
  state_ = kLinked;
  ++st_.sessions;
  stop_motor();
  cmd_seen_ = watchdog_tripped_ = clamped_ = false;
  last_cmd_seq_ = 0;
  refusal_sent_ = false;
  if (low_batt_latched_ && !batt_low_pending_ &&
      batt_ >= static_cast<uint32_t>(cfg_.low_battery_mv) + cfg_.battery_recover_mv) {
    low_batt_latched_ = false;
    report(kFaultLowBattery, batt_, kFaultCleared);
  }
  if (drv_latched_ && !drv_now_) {
    drv_latched_ = false;
    report(kFaultDriverFault, 0, kFaultCleared);
  }
  last_host_us_ = now;
  next_sensor_us_ = now;  // first SENSOR frame right away
}

void Firmware::end_session(uint32_t now) {
  state_ = kWaiting;
  stop_motor();
  cmd_seen_ = false;
  next_hello_us_ = now;
}

void Firmware::check_timeouts(uint32_t now) {
  if (state_ != kLinked) return;
  if (motor_active_ && now - last_cmd_us_ >= cfg_.cmd_timeout_us) {
    stop_motor();
    watchdog_tripped_ = true;
    ++st_.watchdog_trips;
    report(kFaultWatchdogTimeout, (now - last_cmd_us_) / 1000u, kFaultStopsMotor);
  }
  if (now - last_host_us_ >= cfg_.link_timeout_us) {
    ++st_.link_losses;
    report(kFaultLinkLost, (now - last_host_us_) / 1000u, kFaultStopsMotor);
    end_session(now);
  }
}

// ------------------------------------------------------------------------------ sensors
void Firmware::update_contact(uint32_t now) {
  const bool raw = hal_.read_contact();
  if (raw != contact_raw_) {
    contact_raw_ = raw;
    contact_change_us_ = now;
  }
  if (raw != contact_ && now - contact_change_us_ >= cfg_.contact_debounce_us) contact_ = raw;
}

void Firmware::check_driver(uint32_t now) {
  drv_now_ = hal_.read_driver_fault();
  if (!drv_now_) {
    drv_pending_ = false;
    return;
  }
  if (!drv_pending_) {
    drv_pending_ = true;
    drv_since_ = now;
  }
  if (!drv_latched_ && now - drv_since_ >= cfg_.driver_fault_filter_us) {
    drv_latched_ = true;
    stop_motor();
    ++st_.driver_fault_trips;
    report(kFaultDriverFault, 0, kFaultStopsMotor | kFaultLatched);
  }
}

void Firmware::sample_sensors(uint32_t now) {
  update_encoder(hal_.read_encoder());
  ir_ = hal_.read_ir_adc();
  if (ir_ > 4095) ir_ = 4095;
  batt_ = hal_.read_battery_mv();
  check_battery(now);
  RcRaw rc;
  hal_.read_rc(&rc);
  check_rc(rc);
}

void Firmware::update_encoder(const EncoderRaw& e) {
  if (e.index_count != enc_index_count_) {
    enc_index_count_ = e.index_count;
    if (!index_seen_) {
      enc_ref_ = e.index_position;
      index_seen_ = true;
    } else {
      // Move the reference onto the index, by less than half a revolution: corrects counts
      // lost or gained between two index pulses without touching the revolution counter.
      const int32_t d =
          static_cast<int32_t>(static_cast<uint32_t>(e.index_position) - static_cast<uint32_t>(enc_ref_));
      const int32_t c = centered_mod(d, cfg_.counts_per_rev);
      if (c != 0) {
        enc_ref_ = static_cast<int32_t>(static_cast<uint32_t>(enc_ref_) + static_cast<uint32_t>(c));
        ++st_.encoder_corrections;
        st_.last_encoder_correction = c;
      }
    }
  }
  const int32_t rel =
      static_cast<int32_t>(static_cast<uint32_t>(e.position) - static_cast<uint32_t>(enc_ref_));
  split_count(rel, cfg_.counts_per_rev, &count_, &revs_);
}

void Firmware::check_battery(uint32_t now) {
  if (cfg_.low_battery_mv == 0) return;
  if (batt_ >= cfg_.low_battery_mv) {
    batt_low_pending_ = false;
    return;
  }
  if (!batt_low_pending_) {
    batt_low_pending_ = true;
    batt_low_since_ = now;
  }
  if (!low_batt_latched_ && now - batt_low_since_ >= cfg_.low_battery_delay_us) {
    low_batt_latched_ = true;
    stop_motor();
    ++st_.low_battery_trips;
    report(kFaultLowBattery, batt_, kFaultStopsMotor | kFaultLatched);
  }
}

void Firmware::check_rc(const RcRaw& rc) {
  uint8_t stale = 0;
  for (uint8_t ch = 0; ch < kRcChannels; ++ch) {
    const bool valid = rc.age_us[ch] <= cfg_.rc_timeout_us && rc.width_us[ch] >= cfg_.rc_min_us &&
                       rc.width_us[ch] <= cfg_.rc_max_us;
    rc_us_[ch] = valid ? rc.width_us[ch] : 0;
    if (!valid) stale = static_cast<uint8_t>(stale | (1u << ch));
  }
  const uint8_t lost_mask = static_cast<uint8_t>(stale & cfg_.rc_channel_mask);
  const bool lost = lost_mask != 0;
  if (lost && (!rc_evaluated_ || !rc_lost_)) report(kFaultRcLost, lost_mask, 0);
  if (!lost && rc_evaluated_ && rc_lost_) report(kFaultRcLost, 0, kFaultCleared);
  rc_lost_ = lost;
  rc_evaluated_ = true;
}

// ------------------------------------------------------------------------------ transmit
uint16_t Firmware::flags() const {
  uint16_t f = 0;
  if (index_seen_) f |= kSensorIndexSeen;
  if (contact_) f |= kSensorContact;
  if (rc_lost_) f |= kSensorRcLost;
  if (motor_active_) f |= kSensorMotorActive;
  if (cmd_seen_) f |= kSensorCmdSeen;
  if (low_batt_latched_) f |= kSensorLowBattery;
  if (drv_latched_) f |= kSensorDriverFault;
  if (watchdog_tripped_) f |= kSensorWatchdogTripped;
  if (clamped_) f |= kSensorDutyClamped;
  return f;
}

void Firmware::send_sensor(uint32_t now) {
  SensorFrame s;
  s.t_us = now;
  s.count = count_;
  s.revolutions = revs_;
  s.ir_adc = ir_;
  s.battery_mv = batt_;
  for (uint8_t i = 0; i < kRcChannels; ++i) s.rc_us[i] = rc_us_[i];
  s.duty_cp = duty_cp_;
  s.last_cmd_seq = last_cmd_seq_;
  s.flags = flags();
  uint8_t body[kSensorLen];
  send(kMsgSensor, body, pack(s, body));
}

void Firmware::send_hello(uint8_t hello_flags) {
  Hello h;
  h.role = kRoleDevice;
  h.flags = hello_flags;
  h.fw_major = kFirmwareVersionMajor;
  h.fw_minor = kFirmwareVersionMinor;
  h.fw_patch = kFirmwareVersionPatch;
  h.reset_cause = hal_.reset_cause();
  h.counts_per_rev = cfg_.counts_per_rev;
  h.sensor_period_us = static_cast<uint16_t>(cfg_.sensor_period_us > 0xFFFFu ? 0xFFFFu : cfg_.sensor_period_us);
  const uint32_t ms = cfg_.cmd_timeout_us / 1000u;
  h.cmd_timeout_ms = static_cast<uint16_t>(ms > 0xFFFFu ? 0xFFFFu : ms);
  memcpy(h.name, cfg_.name, sizeof h.name);
  uint8_t body[kHelloLen];
  send(kMsgHello, body, pack(h, body));
}

// Every frame goes out as 0x00 COBS(...) 0x00: the leading delimiter ends any line noise that
// came before it, so a frame is never lost to garbage it did not contain (docs/protocol.md s. 3).
bool Firmware::send(uint8_t type, const uint8_t* body, size_t len) {
  uint8_t wire[kMaxWireFrame + 1];
  wire[0] = 0x00;
  const size_t enc = encode_frame(type, tx_seq_, body, len, wire + 1, kMaxWireFrame);
  tx_seq_ = static_cast<uint16_t>(tx_seq_ + 1);  // a dropped frame shows as a gap to the host
  if (enc == 0) return false;
  const size_t n = enc + 1;
  if (hal_.serial_tx_free() < n) {
    ++st_.tx_dropped;
    return false;
  }
  hal_.serial_write(wire, n);
  ++st_.tx_frames;
  return true;
}

// Conditions with a state (RC lost, low battery, link lost, driver fault) are reported on every
// transition, at once. Events that can repeat fast (watchdog trips, bad commands, line errors,
// overflows, clamped duties, version mismatches) at most once per warning period; the pending
// report carries the latest detail and the running occurrence count.
bool Firmware::rate_limited(uint8_t code) {
  return !(code == kFaultRcLost || code == kFaultLowBattery || code == kFaultLinkLost ||
           code == kFaultDriverFault);
}

void Firmware::report(uint8_t code, uint32_t detail, uint8_t fault_flags) {
  if (code == 0 || code >= kFaultCodeCount) return;
  Report& r = reports_[code];
  r.pending = true;
  r.detail = detail;
  r.flags = fault_flags;
  if (!(fault_flags & kFaultCleared) && r.occurrences < 0xFFFFu) ++r.occurrences;
  if (!rate_limited(code)) flush_one(code, now_);
}

void Firmware::flush_one(uint8_t code, uint32_t now) {
  Report& r = reports_[code];
  if (!r.pending) return;
  if (rate_limited(code) && r.ever_sent && now - r.last_sent_us < cfg_.warning_period_us) return;
  Fault f;
  f.code = code;
  f.flags = r.flags;
  f.occurrences = r.occurrences;
  f.detail = r.detail;
  uint8_t body[kFaultLen];
  if (!send(kMsgFault, body, pack(f, body))) return;  // TX full: retried next step
  r.pending = false;
  r.ever_sent = true;
  r.last_sent_us = now;
  ++st_.faults_sent;
}

void Firmware::flush_reports(uint32_t now) {
  for (uint8_t code = 1; code < kFaultCodeCount; ++code) flush_one(code, now);
}

void Firmware::check_counters() {
  const uint32_t crc = dec_.count(kVerdictCobsError) + dec_.count(kVerdictTooShort) +
                       dec_.count(kVerdictBadCrc);
  if (crc != reported_crc_) {
    reported_crc_ = crc;
    report(kFaultCrcErrors, crc, 0);
  }
  const uint32_t too_long = dec_.count(kVerdictTooLong);
  if (too_long != reported_too_long_) {
    reported_too_long_ = too_long;
    report(kFaultRxOverflow, too_long, 0);
  }
  if (st_.tx_dropped != reported_tx_dropped_) {
    reported_tx_dropped_ = st_.tx_dropped;
    report(kFaultTxOverflow, st_.tx_dropped, 0);
  }
}

// ------------------------------------------------------------------------------ output
void Firmware::stop_motor() {
  duty_cp_ = 0;
  motor_active_ = false;
  apply_output();  // at once, not at the end of the step
}

void Firmware::apply_output() {
  if (written_valid_ && duty_cp_ == written_cp_) return;
  const bool reverse = duty_cp_ < 0;
  const uint16_t mag = static_cast<uint16_t>(reverse ? -static_cast<int32_t>(duty_cp_) : duty_cp_);
  hal_.write_motor(mag, reverse);
  written_cp_ = duty_cp_;
  written_valid_ = true;
}

void Firmware::get_status(Status* out) const {
  *out = st_;
  out->state = static_cast<uint8_t>(state_);
  out->peer_version = peer_version_;
  out->duty_cp = duty_cp_;
  out->flags = flags();
  out->last_cmd_seq = last_cmd_seq_;
  out->rx_crc_errors = dec_.count(kVerdictCobsError) + dec_.count(kVerdictTooShort) +
                       dec_.count(kVerdictBadCrc);
  out->rx_too_long = dec_.count(kVerdictTooLong);
}

}  // namespace iajr
