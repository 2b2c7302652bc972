// iajr firmware for the Arduino Due: the thesis's robot hardware (spinner encoder with index,
// Sharp IR, spring contact switch, FlySky FS-R6B receiver, Pololu G2 18v17 driver) speaking the
// iajr serial protocol (docs/protocol.md) to the host's bridge node.
//
// This sketch is a thin shell. The protocol, the 100 ms command watchdog, the duty clamp and
// NaN refusal, and every fault are in the portable core (firmware/core, an Arduino library
// named iajr_core; see firmware/README.md for building). Pins: pin_map.h.
#include <iajr_core.h>

#include "due_hal.h"
#include "pin_map.h"

static DueHal hal;
static iajr::Firmware firmware(hal, due_config());

// The SAM3X watchdog mode register can be written only once per reset, and the Arduino core's
// main() calls watchdogSetup() before setup() - its default writes it to "disabled". So the
// hardware watchdog is configured here, once, by overriding that hook: enabling it later in
// setup() would have no effect.
void watchdogSetup(void) { watchdogEnable(IAJR_HW_WATCHDOG_MS); }

void setup() {
  hal.begin();
  firmware.begin();  // output 0, HELLO announce; waits for the host's HELLO
}

void loop() { firmware.step(); }
