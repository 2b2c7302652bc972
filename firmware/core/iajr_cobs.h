// Consistent Overhead Byte Stuffing (Cheshire & Baker 1999). The encoded block contains no 0x00,
// so 0x00 delimits frames on the wire (docs/protocol.md s. 3). Worst case n + ceil(n/254) bytes
// (at least 1).
#ifndef IAJR_COBS_H
#define IAJR_COBS_H

#include <stddef.h>
#include <stdint.h>

namespace iajr {

// Largest encoded size of n input bytes.
inline size_t cobs_max_encoded(size_t n) { return n + n / 254 + 1; }

// Encodes `len` bytes into `out` (capacity `cap`), without a delimiter. Returns the encoded
// length, or 0 if `cap` is too small (a valid encoding is never empty).
size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);

// Decodes one block (no delimiter). Returns false on malformed input (a 0x00 byte, a code that
// runs past the end) or if the output does not fit in `cap`. On success *out_len is set.
bool cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap, size_t* out_len);

}  // namespace iajr

#endif
