#pragma once

// Hash tables of grid cells: the packed key of an integer 3D cell (i, j, k), its slot hash, and
// one open-addressing table from keys to values. The hashed mode of SpatialGrid, the cell tables
// of EstimateSpacing and AssignLocalSpacing, and the voxel sums of the octree obstacle field
// (features/obstacle_octree.cc) all use it.
//
// Key: 21 bits an axis, i | j << 21 | k << 42 (each coordinate in [0, 2^21); callers bias or
// mask what may fall outside). The all-ones key never packs a cell (bit 63 is always 0) and
// marks an empty slot.
//
// Table: a power-of-two array of (key, value) slots with linear probing. It doubles before an
// insertion would fill more than half the slots, re-inserting the entries in slot order, so its
// layout, and the order ForEach visits the entries in, depends only on the slot function, the
// initial capacity and the order of the insertions: deterministic. Users whose results depend
// on that order (the order of a floating-point sum) must keep all three.

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "autotour/core/hash.h"

namespace autotour {

constexpr int kCellKeyBits = 21;  // bits an axis in a packed key
constexpr std::uint64_t kCellAxisMask = (std::uint64_t{1} << kCellKeyBits) - 1;
constexpr std::uint64_t kEmptyCellKey = ~std::uint64_t{0};

// The key of cell (i, j, k), each in [0, 2^21): i | j << 21 | k << 42.
inline std::uint64_t PackCellKey(std::uint64_t i, std::uint64_t j, std::uint64_t k) {
  return i | (j << kCellKeyBits) | (k << (2 * kCellKeyBits));
}

// (i, j, k) of a packed key.
inline std::array<std::int64_t, 3> UnpackCellKey(std::uint64_t key) {
  return {static_cast<std::int64_t>(key & kCellAxisMask),
          static_cast<std::int64_t>((key >> kCellKeyBits) & kCellAxisMask),
          static_cast<std::int64_t>(key >> (2 * kCellKeyBits))};
}

// Slot hash of a packed key: murmur3's 64-bit finaliser (fmix64), every key bit reaching the low
// bits that the table's mask keeps.
inline std::uint64_t CellKeyHash(std::uint64_t k) { return Fmix64(k); }

// The table's slot functions: the first slot probed for `key` in a table of 2^bits slots.
struct MixedCellSlot {  // the default: CellKeyHash, low bits
  static std::size_t Of(std::uint64_t key, int bits) {
    return static_cast<std::size_t>(CellKeyHash(key)) & ((std::size_t{1} << bits) - 1);
  }
};
struct FibonacciCellSlot {  // Fibonacci hashing: the high bits of key * 2^64 / golden ratio
  static std::size_t Of(std::uint64_t key, int bits) {
    return static_cast<std::size_t>((key * 0x9e3779b97f4a7c15ULL) >> (64 - bits));
  }
};

// Open-addressing map from packed cell keys (any key but kEmptyCellKey) to values (see the top).
template <typename Value, typename Slot = MixedCellSlot>
class CellHashTable {
 public:
  struct Entry {
    std::uint64_t key = kEmptyCellKey;
    Value value{};
  };

  CellHashTable() = default;  // no slot until the first insertion or Reset
  explicit CellHashTable(std::size_t capacity) { Reset(capacity); }

  // Empties the table, with the smallest power of two >= max(capacity, 2) slots.
  void Reset(std::size_t capacity) {
    bits_ = std::countr_zero(std::bit_ceil(std::max<std::size_t>(capacity, 2)));
    slots_.assign(std::size_t{1} << bits_, Entry{});
    size_ = 0;
  }

  // The value of `key`, inserted as Value{} when absent (doubling the table first when one more
  // entry would fill more than half of it, whether or not the key is new).
  Value& operator[](std::uint64_t key) {
    if (2 * (size_ + 1) > slots_.size()) Grow();
    Entry& e = slots_[Probe(key)];
    if (e.key == kEmptyCellKey) {
      e.key = key;
      ++size_;
    }
    return e.value;
  }

  // The value of `key`, or nullptr when absent.
  const Value* Find(std::uint64_t key) const {
    if (slots_.empty()) return nullptr;
    const Entry& e = slots_[Probe(key)];
    return e.key == key ? &e.value : nullptr;
  }
  Value* Find(std::uint64_t key) {
    if (slots_.empty()) return nullptr;
    Entry& e = slots_[Probe(key)];
    return e.key == key ? &e.value : nullptr;
  }

  // Calls fn(key, value) for every entry, in slot order.
  template <typename Fn>
  void ForEach(Fn&& fn) const {
    for (const Entry& e : slots_) {
      if (e.key != kEmptyCellKey) fn(e.key, e.value);
    }
  }
  template <typename Fn>
  void ForEach(Fn&& fn) {
    for (Entry& e : slots_) {
      if (e.key != kEmptyCellKey) fn(e.key, e.value);
    }
  }

  std::size_t size() const { return size_; }              // entries
  std::size_t capacity() const { return slots_.size(); }  // slots
  std::size_t memory_bytes() const { return slots_.capacity() * sizeof(Entry); }

 private:
  // The slot of `key`, or the empty slot where it would go.
  std::size_t Probe(std::uint64_t key) const {
    const std::size_t mask = slots_.size() - 1;
    std::size_t s = Slot::Of(key, bits_);
    while (slots_[s].key != kEmptyCellKey && slots_[s].key != key) s = (s + 1) & mask;
    return s;
  }
  void Grow() {
    std::vector<Entry> old = std::move(slots_);
    ++bits_;
    slots_.assign(std::size_t{1} << bits_, Entry{});
    for (Entry& e : old) {
      if (e.key != kEmptyCellKey) slots_[Probe(e.key)] = std::move(e);
    }
  }

  std::vector<Entry> slots_;
  std::size_t size_ = 0;
  int bits_ = 0;  // slots_.size() == 2^bits_ once allocated
};

}  // namespace autotour
