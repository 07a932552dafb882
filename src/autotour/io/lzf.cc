#include "autotour/io/lzf.h"

namespace autotour::io {

// TODO(helper): implement.
bool LzfDecompress(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out,
                   std::size_t out_size) {
  return false;
}

}  // namespace autotour::io
