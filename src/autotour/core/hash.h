#pragma once

// 64-bit mixing shared by the hash tables of grid cells (cloud/cell_hash.h) and the LOD cache's
// byte hash (cloud/octree_cache.cc).

#include <cstdint>

namespace autotour {

// murmur3's 64-bit finaliser (fmix64): every input bit reaches every output bit.
inline std::uint64_t Fmix64(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53ULL;
  k ^= k >> 33;
  return k;
}

}  // namespace autotour
