// Hardware abstraction the firmware core runs on. The Arduino Due sketch implements it
// (firmware/iajr_due/due_hal.*), the host build implements it with settable values
// (firmware/host/sim_hal.h) for the tests and the emulated Due.
//
// Contract: every call is non-blocking and returns within a few microseconds (the ADC reads
// within ~50 us); micros() wraps at 2^32.
#ifndef IAJR_HAL_H
#define IAJR_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "iajr_protocol.h"

namespace iajr {

// Raw quadrature state. position: signed 4x count since power-up (continues across
// revolutions, wraps at 2^32). index_count: number of index pulses seen since power-up (starts
// at 0). index_position: `position` latched at the most recent index pulse.
struct EncoderRaw {
  int32_t position;
  uint32_t index_count;
  int32_t index_position;
};

// RC receiver capture: width of the last complete pulse per channel and the time since it
// ended (0xFFFFFFFF if no pulse was ever seen).
struct RcRaw {
  uint16_t width_us[kRcChannels];
  uint32_t age_us[kRcChannels];
};

class Hal {
 public:
  virtual uint32_t micros() = 0;
  virtual EncoderRaw read_encoder() = 0;
  virtual uint16_t read_ir_adc() = 0;        // 12-bit raw, 0..4095
  virtual uint16_t read_battery_mv() = 0;    // divider already scaled
  virtual bool read_contact() = 0;           // true = switch closed (raw, not debounced)
  virtual void read_rc(RcRaw* out) = 0;
  virtual bool read_driver_fault() = 0;      // true = driver reports a fault (G2 FLT low)
  // magnitude 0..10000 (0.01 % of full duty), reverse selects the direction pin level.
  virtual void write_motor(uint16_t magnitude_cp, bool reverse) = 0;
  virtual size_t serial_read(uint8_t* buf, size_t cap) = 0;   // what is available, up to cap
  virtual size_t serial_tx_free() = 0;                        // bytes writable without blocking
  virtual size_t serial_write(const uint8_t* data, size_t len) = 0;
  virtual void kick_watchdog() = 0;          // restart the hardware watchdog
  virtual uint8_t reset_cause() = 0;         // SAM3X RSTC_SR.RSTTYP (0 power-on ... 4 user)

 protected:
  ~Hal() = default;  // protected, not virtual: never deleted through a Hal* (no heap)
};

}  // namespace iajr

#endif
