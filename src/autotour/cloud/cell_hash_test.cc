#include "autotour/cloud/cell_hash.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <vector>

#include "tests/test_utils.h"

namespace autotour {
namespace {

TEST(CellKey, PacksAndUnpacksEveryAxisInItsOwnBits) {
  EXPECT_EQ(PackCellKey(1, 0, 0), 1u);
  EXPECT_EQ(PackCellKey(0, 1, 0), std::uint64_t{1} << 21);
  EXPECT_EQ(PackCellKey(0, 0, 1), std::uint64_t{1} << 42);
  const std::uint64_t m = kCellAxisMask;
  const std::vector<std::array<std::uint64_t, 3>> cells = {
      {0, 0, 0}, {5, 7, 11}, {m, 0, m}, {m, m, m}};
  for (const auto& c : cells) {
    const std::uint64_t key = PackCellKey(c[0], c[1], c[2]);
    EXPECT_NE(key, kEmptyCellKey);  // no cell packs to the empty marker
    const std::array<std::int64_t, 3> back = UnpackCellKey(key);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(back[a], static_cast<std::int64_t>(c[a]));
  }
}

// The table against std::map: the same entries after many insertions (through several
// doublings), found or not found alike, and a size that follows.
template <typename Slot>
void ExpectTableMatchesMap() {
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_int_distribution<std::uint64_t> axis(0, 40);
  CellHashTable<std::uint32_t, Slot> table(4);
  std::map<std::uint64_t, std::uint32_t> expected;
  for (int n = 0; n < 20000; ++n) {
    const std::uint64_t key = PackCellKey(axis(rng), axis(rng), axis(rng));
    ++table[key];
    ++expected[key];
    ASSERT_LE(2 * table.size(), table.capacity());  // load at most 1/2
  }
  EXPECT_EQ(table.size(), expected.size());
  for (const auto& [key, count] : expected) {
    const std::uint32_t* found = table.Find(key);
    ASSERT_NE(found, nullptr);
    EXPECT_EQ(*found, count);
  }
  EXPECT_EQ(table.Find(PackCellKey(41, 0, 0)), nullptr);
  std::size_t visited = 0;
  table.ForEach([&](std::uint64_t key, std::uint32_t count) {
    EXPECT_EQ(expected.at(key), count);
    ++visited;
  });
  EXPECT_EQ(visited, expected.size());
}

TEST(CellHashTable, MatchesAMapWithEitherSlotFunction) {
  ExpectTableMatchesMap<MixedCellSlot>();
  ExpectTableMatchesMap<FibonacciCellSlot>();
}

TEST(CellHashTable, SlotOrderDependsOnlyOnTheInsertions) {
  // Two tables filled alike visit their entries in the same order (what the users that sum in
  // slot order rely on), whatever they held before a Reset.
  std::vector<std::uint64_t> keys;
  for (std::uint64_t i = 0; i < 3000; ++i) keys.push_back(PackCellKey(i % 17, i % 29, i / 7));
  CellHashTable<int> a, b(1 << 14);
  b[PackCellKey(1, 2, 3)] = 9;
  b.Reset(2);
  for (const std::uint64_t k : keys) {
    ++a[k];
    ++b[k];
  }
  std::vector<std::uint64_t> order_a, order_b;
  a.ForEach([&](std::uint64_t k, int) { order_a.push_back(k); });
  b.ForEach([&](std::uint64_t k, int) { order_b.push_back(k); });
  EXPECT_EQ(order_a, order_b);
  EXPECT_EQ(a.capacity(), b.capacity());
}

TEST(CellHashTable, EmptyTableFindsNothing) {
  const CellHashTable<int> empty;
  EXPECT_EQ(empty.Find(0), nullptr);
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_EQ(empty.memory_bytes(), 0u);
}

}  // namespace
}  // namespace autotour
