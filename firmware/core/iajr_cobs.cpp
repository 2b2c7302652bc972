#include "iajr_cobs.h"

namespace iajr {

size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap) {
  if (cap < 1) return 0;
  size_t code_idx = 0;  // where the current block's code byte goes
  size_t o = 1;         // next output position
  uint8_t code = 1;
  bool open = true;     // a code byte is pending at code_idx
  for (size_t i = 0; i < len; ++i) {
    const uint8_t b = in[i];
    if (b != 0) {
      if (o >= cap) return 0;
      out[o++] = b;
      ++code;
    }
    if (b == 0 || code == 0xFF) {
      out[code_idx] = code;
      code = 1;
      // A full 254-byte block at the very end of the input needs no further code byte.
      if (b == 0 || i + 1 < len) {
        if (o >= cap) return 0;
        code_idx = o++;
        open = true;
      } else {
        open = false;
      }
    }
  }
  if (open) out[code_idx] = code;
  return o;
}

bool cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap, size_t* out_len) {
  size_t i = 0;
  size_t o = 0;
  while (i < len) {
    const uint8_t code = in[i];
    if (code == 0) return false;
    const size_t end = i + code;
    if (end > len) return false;
    for (size_t j = i + 1; j < end; ++j) {
      if (in[j] == 0) return false;
      if (o >= cap) return false;
      out[o++] = in[j];
    }
    i = end;
    if (code != 0xFF && i < len) {
      if (o >= cap) return false;
      out[o++] = 0;
    }
  }
  *out_len = o;
  return true;
}

}  // namespace iajr
