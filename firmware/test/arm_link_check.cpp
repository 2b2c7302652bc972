// Links the portable core into a complete Cortex-M3 image with a do-nothing HAL, to prove that
// it needs nothing from the board (no Arduino), no heap and no exceptions. Never flashed: the
// Makefile's `arm` target only links it and inspects the symbol table.
#include "iajr_core.h"

namespace {

class NullHal : public iajr::Hal {
 public:
  uint32_t micros() override { return ++t_; }
  iajr::EncoderRaw read_encoder() override {
    iajr::EncoderRaw e = {0, 0, 0};
    return e;
  }
  uint16_t read_ir_adc() override { return 0; }
  uint16_t read_battery_mv() override { return 12000; }
  bool read_contact() override { return false; }
  void read_rc(iajr::RcRaw* out) override {
    for (int i = 0; i < iajr::kRcChannels; ++i) {
      out->width_us[i] = 0;
      out->age_us[i] = 0xFFFFFFFFu;
    }
  }
  bool read_driver_fault() override { return false; }
  void write_motor(uint16_t, bool) override {}
  size_t serial_read(uint8_t*, size_t) override { return 0; }
  size_t serial_tx_free() override { return 128; }
  size_t serial_write(const uint8_t*, size_t len) override { return len; }
  void kick_watchdog() override {}
  uint8_t reset_cause() override { return 0; }

 private:
  uint32_t t_ = 0;
};

NullHal hal;
iajr::Firmware firmware(hal, iajr::default_config());

}  // namespace

// The Arduino SAM core provides this (cxxabi-compat.cpp); so does libsupc++, which Debian ships
// separately (libstdc++-arm-none-eabi-newlib) and which we do not need otherwise.
extern "C" void __cxa_pure_virtual() {
  for (;;) {
  }
}

int main() {
  firmware.begin();
  for (;;) firmware.step();
}
