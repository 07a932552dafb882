#pragma once

// Layered chunks (LASzip compressor 3, LAS 1.4 point formats 6-8, item versions 3 and 4): the
// chunk's first point raw, then a u32 point count, the byte size of each item's layers, and the
// layers themselves, each its own arithmetic-coded stream.
//
// Contract with the pointwise side (chunk_decoder.h), agreed for the laz14 branch:
//   DecodeLayeredChunk(info, chunk, count, records, where)
//   * `info` passed CheckItems() for a layered compressor (items POINT14, RGB14, RGBNIR14,
//     BYTE14 of version 3 or 4, sizes summing to info.point_size());
//   * `chunk` is exactly the chunk's bytes (from the chunk table), `count` its point count;
//   * `records` receives count * info.point_size() bytes: the uncompressed LAS point records, in
//     the layout of the LAS specification, so that the LAS reader's record decode applies;
//   * corrupt or truncated data throws InputError with `where`, never reads outside `chunk`.

#include <cstdint>
#include <span>
#include <string>

#include "autotour/io/laz/laszip_vlr.h"

namespace autotour::io::laz {

void DecodeLayeredChunk(const LaszipInfo& info, std::span<const std::uint8_t> chunk,
                        std::uint32_t count, std::uint8_t* records, const std::string& where);

}  // namespace autotour::io::laz
