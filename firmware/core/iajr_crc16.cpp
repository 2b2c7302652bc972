#include "iajr_crc16.h"

namespace iajr {

// Bitwise: 8 shifts per byte. A 40-byte frame costs ~2k cycles (~25 us at 84 MHz), which is
// cheaper in flash than a 512-byte table and fast enough for 100 frames/s.
uint16_t crc16_ccitt_false(const uint8_t* data, size_t len, uint16_t crc) {
  for (size_t i = 0; i < len; ++i) {
    crc = static_cast<uint16_t>(crc ^ (static_cast<uint16_t>(data[i]) << 8));
    for (int b = 0; b < 8; ++b) {
      if (crc & 0x8000u) {
        crc = static_cast<uint16_t>((crc << 1) ^ 0x1021u);
      } else {
        crc = static_cast<uint16_t>(crc << 1);
      }
    }
  }
  return crc;
}

}  // namespace iajr
