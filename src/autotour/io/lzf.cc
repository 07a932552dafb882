#include "autotour/io/lzf.h"

#include <cstring>

namespace autotour::io {

// Every length and distance is checked against what is left of `in` and against what has been
// written to `out` before any byte moves, so a corrupt or hostile stream can only make this
// return false.
bool LzfDecompress(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
                   std::size_t out_size) {
  std::size_t ip = 0;  // next byte to read from `in`
  std::size_t op = 0;  // next byte to write to `out`
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < (1u << 5)) {
      // Literal run of ctrl + 1 bytes.
      const std::size_t len = ctrl + 1;
      if (len > in_size - ip || len > out_size - op) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
      continue;
    }
    // Back-reference: length code in the top 3 bits (7 = an extra length byte follows), then the
    // low byte of the distance.
    std::size_t len = ctrl >> 5;
    if (len == 7) {
      if (ip >= in_size) return false;
      len += in[ip++];
    }
    len += 2;
    if (ip >= in_size) return false;
    const std::size_t distance = ((static_cast<std::size_t>(ctrl & 0x1f) << 8) | in[ip++]) + 1;
    if (distance > op || len > out_size - op) return false;
    const std::size_t from = op - distance;
    if (distance >= len) {
      std::memcpy(out + op, out + from, len);
    } else {
      // Overlapping copy (distance < len): the run repeats the last `distance` bytes, so it must
      // go forward byte by byte, reading what this same copy has just written.
      for (std::size_t k = 0; k < len; ++k) out[op + k] = out[from + k];
    }
    op += len;
  }
  return op == out_size;
}

}  // namespace autotour::io
