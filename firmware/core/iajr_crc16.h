// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR.
// Check value for the ASCII bytes "123456789" is 0x29B1 (docs/protocol.md s. 3).
#ifndef IAJR_CRC16_H
#define IAJR_CRC16_H

#include <stddef.h>
#include <stdint.h>

namespace iajr {

static const uint16_t kCrcInit = 0xFFFF;

// CRC of `len` bytes, continuing from `crc` (pass kCrcInit to start).
uint16_t crc16_ccitt_false(const uint8_t* data, size_t len, uint16_t crc = kCrcInit);

}  // namespace iajr

#endif
