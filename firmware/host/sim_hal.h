// A HAL whose inputs are set by the caller and whose outputs are recorded: the host build of the
// firmware core runs on it (C++ tests, the C ABI for the emulated Due). Host-only code: it uses
// a 64-bit clock and plain arrays, no Arduino.
#ifndef IAJR_SIM_HAL_H
#define IAJR_SIM_HAL_H

#include <stdint.h>
#include <string.h>

#include "iajr_hal.h"

namespace iajr {

class SimHal : public Hal {
 public:
  static const size_t kRxCap = 4096;
  static const size_t kTxMax = 65536;
  static const uint32_t kRcFramePeriodUs = 20000;  // FS-R6B repeats its pulses every ~20 ms

  SimHal() { reset(); }
  virtual ~SimHal() {}

  void reset() {
    now_us = 0;
    enc.position = 0;
    enc.index_count = 0;
    enc.index_position = 0;
    ir_adc = 0;
    battery_mv = 12000;
    contact = false;
    driver_fault = false;
    for (uint8_t i = 0; i < kRcChannels; ++i) rc_width[i] = 1500;
    rc_transmitting = false;
    rc_ever = false;
    rc_start_us = rc_last_pulse_us = 0;
    motor_mag = 0;
    motor_reverse = false;
    motor_writes = 0;
    watchdog_kicks = 0;
    cause = 0;
    rx_head = rx_len = 0;
    tx_len = 0;
    tx_cap = 4096;
    rx_overflow = 0;
  }

  // --- inputs set by the test or emulator
  uint64_t now_us;
  EncoderRaw enc;
  uint16_t ir_adc;
  uint16_t battery_mv;
  bool contact;
  bool driver_fault;
  uint16_t rc_width[kRcChannels];
  uint8_t cause;

  void set_rc(const uint16_t* widths, bool transmitting) {
    if (widths) memcpy(rc_width, widths, sizeof rc_width);
    if (transmitting && !rc_transmitting) rc_start_us = now_us;
    if (!transmitting && rc_transmitting) rc_last_pulse_us = last_pulse();
    if (transmitting) rc_ever = true;
    rc_transmitting = transmitting;
  }

  size_t feed(const uint8_t* data, size_t n) {
    size_t accepted = 0;
    for (size_t i = 0; i < n; ++i) {
      if (rx_len >= kRxCap) {
        ++rx_overflow;
        continue;
      }
      rx[(rx_head + rx_len) % kRxCap] = data[i];
      ++rx_len;
      ++accepted;
    }
    return accepted;
  }

  size_t take_output(uint8_t* out, size_t cap) {
    const size_t n = tx_len < cap ? tx_len : cap;
    memcpy(out, tx, n);
    memmove(tx, tx + n, tx_len - n);
    tx_len -= n;
    return n;
  }

  size_t pending_output() const { return tx_len; }
  void set_tx_capacity(size_t cap) { tx_cap = cap > kTxMax ? kTxMax : cap; }
  int32_t motor_duty_cp() const { return motor_reverse ? -static_cast<int32_t>(motor_mag) : motor_mag; }

  // --- outputs recorded
  uint16_t motor_mag;
  bool motor_reverse;
  uint32_t motor_writes;
  uint32_t watchdog_kicks;
  uint32_t rx_overflow;

  // --- Hal
  virtual uint32_t micros() { return static_cast<uint32_t>(now_us); }
  virtual EncoderRaw read_encoder() { return enc; }
  virtual uint16_t read_ir_adc() { return ir_adc; }
  virtual uint16_t read_battery_mv() { return battery_mv; }
  virtual bool read_contact() { return contact; }
  virtual void read_rc(RcRaw* out) {
    uint32_t age = 0xFFFFFFFFu;
    if (rc_transmitting) {
      age = static_cast<uint32_t>(now_us - last_pulse());
    } else if (rc_ever) {
      const uint64_t a = now_us - rc_last_pulse_us;
      age = a > 0xFFFFFFFEu ? 0xFFFFFFFEu : static_cast<uint32_t>(a);
    }
    for (uint8_t i = 0; i < kRcChannels; ++i) {
      out->width_us[i] = rc_width[i];
      out->age_us[i] = age;
    }
  }
  virtual bool read_driver_fault() { return driver_fault; }
  virtual void write_motor(uint16_t magnitude_cp, bool reverse) {
    motor_mag = magnitude_cp;
    motor_reverse = reverse;
    ++motor_writes;
  }
  virtual size_t serial_read(uint8_t* buf, size_t cap) {
    size_t n = 0;
    while (n < cap && rx_len > 0) {
      buf[n++] = rx[rx_head];
      rx_head = (rx_head + 1) % kRxCap;
      --rx_len;
    }
    return n;
  }
  virtual size_t serial_tx_free() { return tx_len >= tx_cap ? 0 : tx_cap - tx_len; }
  virtual size_t serial_write(const uint8_t* data, size_t len) {
    const size_t room = serial_tx_free();
    const size_t n = len < room ? len : room;
    memcpy(tx + tx_len, data, n);
    tx_len += n;
    return n;
  }
  virtual void kick_watchdog() { ++watchdog_kicks; }
  virtual uint8_t reset_cause() { return cause; }

 private:
  uint64_t last_pulse() const {
    return now_us - (now_us - rc_start_us) % kRcFramePeriodUs;
  }

  bool rc_transmitting;
  bool rc_ever;
  uint64_t rc_start_us;
  uint64_t rc_last_pulse_us;
  uint8_t rx[kRxCap];
  size_t rx_head;
  size_t rx_len;
  uint8_t tx[kTxMax];
  size_t tx_len;
  size_t tx_cap;
};

}  // namespace iajr

#endif
