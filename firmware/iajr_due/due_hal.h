// The Arduino Due implementation of the firmware core's HAL (firmware/core/iajr_hal.h).
#ifndef IAJR_DUE_HAL_H
#define IAJR_DUE_HAL_H

#include <Arduino.h>
#include <iajr_core.h>

class DueHal : public iajr::Hal {
 public:
  // Configures serial, encoder (TC0 QDEC + index interrupt), ADC, contact, RC capture, PWM.
  void begin();

  uint32_t micros() override;
  iajr::EncoderRaw read_encoder() override;
  uint16_t read_ir_adc() override;
  uint16_t read_battery_mv() override;
  bool read_contact() override;
  void read_rc(iajr::RcRaw* out) override;
  bool read_driver_fault() override;
  void write_motor(uint16_t magnitude_cp, bool reverse) override;
  size_t serial_read(uint8_t* buf, size_t cap) override;
  size_t serial_tx_free() override;
  size_t serial_write(const uint8_t* data, size_t len) override;
  void kick_watchdog() override;
  uint8_t reset_cause() override;
};

// The core's configuration for this board (defaults + pin_map.h).
iajr::Config due_config();

#endif
