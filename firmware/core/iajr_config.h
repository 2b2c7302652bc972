// Tunables of the firmware core. Defaults are the values of docs/protocol.md; the sketch takes
// them as they are (pin_map.h overrides the hardware-dependent ones), the host build lets the
// emulator and the tests change them.
#ifndef IAJR_CONFIG_H
#define IAJR_CONFIG_H

#include <stdint.h>

namespace iajr {

static const uint8_t kFirmwareVersionMajor = 0;
static const uint8_t kFirmwareVersionMinor = 1;
static const uint8_t kFirmwareVersionPatch = 0;

struct Config {
  uint32_t sensor_period_us;      // SENSOR frame period (10 ms = 100 Hz)
  uint32_t cmd_timeout_us;        // command watchdog: output -> 0 after this without a command
  uint32_t link_timeout_us;       // no valid host frame for this long: session ends
  uint32_t hello_period_us;       // HELLO announce period while waiting for a host
  uint32_t warning_period_us;     // at most one FAULT event per code per period
  uint32_t contact_debounce_us;   // contact switch must be stable this long (0 = no debounce)
  uint32_t rc_timeout_us;         // RC channel stale after this long without a valid pulse
  uint32_t low_battery_delay_us;  // battery below threshold this long before the fault latches
  uint32_t driver_fault_filter_us;  // motor-driver FLT asserted this long before it latches
  uint16_t counts_per_rev;        // quadrature counts per revolution (4 x lines)
  uint16_t low_battery_mv;        // 0 disables the low-battery fault
  uint16_t battery_recover_mv;    // hysteresis: latch may clear once above low + this
  uint16_t rc_min_us;             // valid RC pulse widths
  uint16_t rc_max_us;
  uint8_t rc_channel_mask;        // channels whose loss raises RC_LOST (bit i = channel i+1)
  char name[8];                   // reported in HELLO
};

// The defaults: 100 Hz frames, 100 ms command watchdog, 1 s link timeout, 1024-line encoder
// (4096 counts), 3S LiPo cut-off 9.0 V (3.0 V/cell), FlySky pulses 800..2200 us.
inline Config default_config() {
  Config c;
  c.sensor_period_us = 10000;
  c.cmd_timeout_us = 100000;
  c.link_timeout_us = 1000000;
  c.hello_period_us = 500000;
  c.warning_period_us = 1000000;
  c.contact_debounce_us = 2000;
  c.rc_timeout_us = 100000;
  c.low_battery_delay_us = 500000;
  c.driver_fault_filter_us = 1000;
  c.counts_per_rev = 4096;
  c.low_battery_mv = 9000;
  c.battery_recover_mv = 300;
  c.rc_min_us = 800;
  c.rc_max_us = 2200;
  c.rc_channel_mask = 0x3F;
  const char n[8] = {'i', 'a', 'j', 'r', '-', 'd', 'u', 'e'};
  for (int i = 0; i < 8; ++i) c.name[i] = n[i];
  return c;
}

}  // namespace iajr

#endif
