#include "autotour/io/laz/layered_chunk.h"

#include "autotour/core/error.h"

namespace autotour::io::laz {

// Placeholder until the layered (LAS 1.4) decoders land (branch laz14 replaces this file).
void DecodeLayeredChunk(const LaszipInfo& /*info*/, std::span<const std::uint8_t> /*chunk*/,
                        std::uint32_t /*count*/, std::uint8_t* /*records*/,
                        const std::string& where) {
  throw InputError("LAZ with layered chunks (LAS 1.4 point formats 6-8) is not yet supported",
                   where);
}

}  // namespace autotour::io::laz
