#include "autotour/io/cloud_builder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "autotour/core/file_arena.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

// The reference: the grey fallback as it was before the percentiles stopped copying the values
// (commit 4ebd5bd), verbatim but for its name.
void OldColorizeFromIntensity(const std::vector<float>& intensity, PointCloud* cloud) {
  AT_CHECK(intensity.size() == cloud->size());
  if (intensity.empty()) return;
  std::vector<float> sorted;
  sorted.reserve(intensity.size());
  for (const float v : intensity) {
    if (std::isfinite(v)) sorted.push_back(v);
  }
  double lo = 0, hi = 0;
  if (!sorted.empty()) {
    const std::size_t lo_i = sorted.size() / 100;
    const std::size_t hi_i = sorted.size() - 1 - sorted.size() / 100;
    std::nth_element(sorted.begin(), sorted.begin() + lo_i, sorted.end());
    lo = sorted[lo_i];
    std::nth_element(sorted.begin(), sorted.begin() + hi_i, sorted.end());
    hi = sorted[hi_i];
  }
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const float x = intensity[i];
    const double v = std::isnan(x) ? 0.0 : hi > lo ? (x - lo) * 255.0 / (hi - lo) : 128.0;
    const auto g = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0) + 0.5);
    Point& p = cloud->points[i];
    p.r = p.g = p.b = g;
  }
}

std::vector<std::uint8_t> Greys(const PointCloud& c) {
  std::vector<std::uint8_t> g;
  for (const Point& p : c.points) g.push_back(p.r);
  return g;
}

// Value sets that stress the selection: negatives and positives, both zeros, subnormals, NaN and
// +-Inf (no rank), ties, one value, huge ranges, integers like LAS intensities.
TEST(ColorizeFromIntensity, SameGreysAsSortingACopy) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-1000.f, 1000.f);
  std::vector<std::vector<float>> sets;
  sets.push_back({5.f});
  sets.push_back({0.f, -0.f, 0.f, -0.f, 1.f});
  sets.push_back(
      {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 2.f});
  sets.push_back(
      {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity()});
  std::vector<float> mixed;
  for (int i = 0; i < 50000; ++i) {
    const int kind = static_cast<int>(rng() % 20);
    mixed.push_back(kind == 0   ? std::numeric_limits<float>::quiet_NaN()
                    : kind == 1 ? std::numeric_limits<float>::infinity()
                    : kind == 2 ? -std::numeric_limits<float>::infinity()
                    : kind == 3
                        ? std::numeric_limits<float>::denorm_min() * static_cast<float>(rng() % 100)
                    : kind == 4 ? -0.f
                    : kind == 5 ? 3.5e37f
                                : u(rng));
  }
  sets.push_back(mixed);
  std::vector<float> las;
  for (int i = 0; i < 100000; ++i) las.push_back(static_cast<float>(rng() % 65536));
  sets.push_back(las);
  std::vector<float> ties(30000, 7.f);
  for (int i = 0; i < 300; ++i) ties[rng() % ties.size()] = static_cast<float>(rng() % 5);
  sets.push_back(ties);
  std::vector<float> narrow;
  for (int i = 0; i < 20000; ++i) narrow.push_back(1.f + static_cast<float>(rng() % 64) * 1e-7f);
  sets.push_back(narrow);
  for (const std::vector<float>& set : sets) {
    PointCloud a, b;
    a.points.resize(set.size(), Point{});
    b.points.resize(set.size(), Point{});
    OldColorizeFromIntensity(set, &a);
    ColorizeFromIntensity(set, &b);
    EXPECT_EQ(Greys(a), Greys(b)) << set.size() << " values";
  }
}

// With ReadOptions::point_storage the points and the intensities of a big scan are in the arena
// and read the same as on the heap.
TEST(CloudBuilder, PointStorageHoldsThePointsAndIntensitiesOfABigScan) {
  const int n = 300000;
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty float "
                    "intensity\nend_header\n";
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.f, 10.f);
  for (int i = 0; i < n; ++i) {
    const float v[4] = {u(rng), u(rng), u(rng), u(rng) * 100};
    ply.append(reinterpret_cast<const char*>(v), sizeof(v));
  }
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(ply.data()),
                                            ply.size());
  const Scan heap = ReadScanFromBytes(bytes, "scan.ply");
  ReadOptions o;
  o.point_storage = std::make_shared<FileArena>(testing::MakeTempDir(), std::size_t{1} << 20);
  const Scan filed = ReadScanFromBytes(bytes, "scan.ply", o);
  EXPECT_EQ(filed.cloud.points.get_allocator().arena(), o.point_storage);
  EXPECT_EQ(heap.cloud.points.get_allocator().arena(), nullptr);
  EXPECT_GE(o.point_storage->peak_bytes(), n * (sizeof(Point) + sizeof(float)));  // both arrays
  EXPECT_EQ(o.point_storage->bytes_in_use(),
            filed.cloud.points.capacity() * sizeof(Point));  // intensities freed
  ASSERT_EQ(filed.cloud.size(), heap.cloud.size());
  EXPECT_EQ(std::memcmp(filed.cloud.points.data(), heap.cloud.points.data(), n * sizeof(Point)), 0);
  EXPECT_EQ(filed.info.color_source, ColorSource::kIntensity);
}

}  // namespace
}  // namespace autotour::io
