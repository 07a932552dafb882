#pragma once

// LZF decompression (the format PCL uses for PCD `binary_compressed`), written from the format's
// description: a control byte < 32 starts a literal run of (ctrl + 1) bytes; otherwise it is a
// back-reference of length (ctrl >> 5) + 2 (7 means an extra length byte follows) at distance
// ((ctrl & 0x1f) << 8) + next byte + 1.

#include <cstddef>
#include <cstdint>

namespace autotour::io {

// Decompresses `in` into exactly `out_size` bytes at `out`. Returns false on any corrupt input
// (reference before the start, overrun of either buffer, or a size other than out_size); never
// reads or writes outside the buffers.
bool LzfDecompress(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
                   std::size_t out_size);

}  // namespace autotour::io
