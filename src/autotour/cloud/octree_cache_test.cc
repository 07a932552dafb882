#include "autotour/cloud/octree_cache.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

namespace fs = std::filesystem;

PointCloud RandomCloud(std::size_t n) {
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud c;
  c.origin = Eigen::Vector3d(5e5, 4e6, 100.0);
  for (std::size_t i = 0; i < n; ++i) {
    c.points.push_back(Point{u(rng), u(rng), 0.1f * u(rng), static_cast<std::uint8_t>(i),
                             static_cast<std::uint8_t>(i >> 8), 7, 0});
  }
  return c;
}

struct Fixture {
  std::string dir = testing::MakeTempDir();
  std::string scan = dir + "/scan.bin";
  std::string cache = dir + "/scan.bin.atlod";
  OctreeOptions options;
  Fixture() {
    std::ofstream(scan) << std::string(200000, 'x');
    options.leaf_points = 500;
  }
  OctreeCacheKey Key() const { return {FingerprintScan(scan), 42}; }
};

void Corrupt(const std::string& path, std::uint64_t at, char byte) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(static_cast<std::streamoff>(at));
  f.put(byte);
}

TEST(OctreeCache, WritesThenLoadsTheSameTree) {
  Fixture fx;
  const PointCloud cloud = RandomCloud(30000);
  const CachedOctree written =
      WriteOctreeCache(fx.cache, cloud, 0.01, fx.Key(), fx.options, "{\"a\":1}");
  EXPECT_TRUE(fs::exists(fx.cache));
  for (const auto& e : fs::directory_iterator(fx.dir)) {
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "temp file left behind";
  }
  std::string why;
  const auto loaded = LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why);
  ASSERT_TRUE(loaded) << why;
  EXPECT_EQ(loaded->metadata, "{\"a\":1}");
  EXPECT_EQ(loaded->file_bytes, fs::file_size(fx.cache));
  const Octree& t = loaded->octree;
  const Octree mem = Octree::Build(cloud, 0.01, fx.options);
  ASSERT_EQ(t.size(), mem.size());
  ASSERT_EQ(t.nodes().size(), mem.nodes().size());
  EXPECT_EQ(0, std::memcmp(t.points().data(), mem.points().data(), t.size() * sizeof(Point)));
  EXPECT_EQ(
      0, std::memcmp(t.nodes().data(), mem.nodes().data(), t.nodes().size() * sizeof(OctreeNode)));
  EXPECT_EQ(t.origin(), cloud.origin);
  EXPECT_DOUBLE_EQ(t.spacing(), 0.01);
  EXPECT_LT((t.box().min - mem.box().min).norm(), 1e-12);
  EXPECT_EQ(t.SubtreeCount(0), cloud.size());
}

TEST(OctreeCache, MissingStaleAndOtherOptionsAreNotTrusted) {
  Fixture fx;
  std::string why;
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  EXPECT_EQ(why, "no cache yet");
  WriteOctreeCache(fx.cache, RandomCloud(5000), 0.01, fx.Key(), fx.options, "");
  ASSERT_TRUE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why)) << why;
  // Other octree options, or another caller options hash.
  OctreeOptions other = fx.options;
  other.leaf_points = 501;
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), other, &why));
  EXPECT_NE(why.find("stale"), std::string::npos) << why;
  OctreeCacheKey k = fx.Key();
  k.options_hash = 43;
  EXPECT_FALSE(LoadOctreeCache(fx.cache, k, fx.options, &why));
  // The scan touched (same bytes, new mtime), then changed in place (same size and mtime).
  const auto old_time = fs::last_write_time(fx.scan);
  fs::last_write_time(fx.scan, old_time + std::chrono::seconds(5));
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  EXPECT_NE(why.find("stale"), std::string::npos) << why;
  fs::last_write_time(fx.scan, old_time);
  ASSERT_TRUE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why)) << why;
  Corrupt(fx.scan, 10, 'y');
  fs::last_write_time(fx.scan, old_time);
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  EXPECT_NE(why.find("stale"), std::string::npos) << why;
}

TEST(OctreeCache, CorruptOrTruncatedCachesAreRejected) {
  Fixture fx;
  const PointCloud cloud = RandomCloud(20000);
  WriteOctreeCache(fx.cache, cloud, 0.01, fx.Key(), fx.options, "meta");
  const std::string good = fx.dir + "/good";
  fs::copy_file(fx.cache, good);
  const auto size = fs::file_size(good);
  std::string why;
  auto restore = [&] { fs::copy_file(good, fx.cache, fs::copy_options::overwrite_existing); };
  struct Case {
    std::uint64_t at;
    const char* expect;
  };
  // Header, metadata, first page of points, last byte (node table).
  for (const Case c : {Case{40, "corrupt"}, Case{257, "corrupt metadata"},
                       Case{4096 + 3, "corrupt points"}, Case{size - 3, "corrupt node table"}}) {
    restore();
    Corrupt(fx.cache, c.at, '\x5a');
    EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why)) << "byte " << c.at;
    EXPECT_NE(why.find(c.expect), std::string::npos) << why;
  }
  restore();
  fs::resize_file(fx.cache, size - 40);
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  EXPECT_NE(why.find("corrupt"), std::string::npos) << why;
  fs::resize_file(fx.cache, 100);
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  std::ofstream(fx.cache)
      << "not a cache at all, just text that is long enough to hold a header......"
      << std::string(300, '.');
  EXPECT_FALSE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why));
  EXPECT_EQ(why, "not an autotour LOD cache");
  // Rebuilding over a corrupt file gives a valid cache again.
  WriteOctreeCache(fx.cache, cloud, 0.01, fx.Key(), fx.options, "meta");
  EXPECT_TRUE(LoadOctreeCache(fx.cache, fx.Key(), fx.options, &why)) << why;
}

TEST(OctreeCache, EmptyCloud) {
  Fixture fx;
  const CachedOctree c = WriteOctreeCache(fx.cache, PointCloud{}, 0.0, fx.Key(), fx.options, "");
  EXPECT_EQ(c.octree.size(), 0u);
  EXPECT_EQ(c.octree.nodes().size(), 1u);
}

TEST(OctreeCache, UnwritableDirectoryIsAnInputError) {
  Fixture fx;
  EXPECT_THROW(WriteOctreeCache(fx.dir + "/no/such/dir/x.atlod", RandomCloud(10), 0.0, fx.Key(),
                                fx.options, ""),
               InputError);
}

}  // namespace
}  // namespace autotour
