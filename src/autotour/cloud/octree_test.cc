#include "autotour/cloud/octree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <tuple>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

// Points on three faces of a box and a sphere, with colours from their index (so that every
// point is recognisable after the reordering).
PointCloud Scene(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud c;
  c.origin = Eigen::Vector3d(1000.0, -2000.0, 5.0);
  for (std::size_t i = 0; i < n; ++i) {
    float x = 0, y = 0, z = 0;
    switch (i % 4) {
      case 0: x = 4 * u(rng), y = 3 * u(rng), z = 0; break;
      case 1: x = 4 * u(rng), y = 0, z = 2.5f * u(rng); break;
      case 2: x = 0, y = 3 * u(rng), z = 2.5f * u(rng); break;
      default: {
        const float a = 6.2831853f * u(rng), b = std::acos(2 * u(rng) - 1);
        x = 2 + 0.5f * std::sin(b) * std::cos(a), y = 1.5f + 0.5f * std::sin(b) * std::sin(a),
        z = 1 + 0.5f * std::cos(b);
      }
    }
    c.points.push_back(Point{x, y, z, static_cast<std::uint8_t>(i),
                             static_cast<std::uint8_t>(i >> 8), static_cast<std::uint8_t>(i >> 16),
                             static_cast<std::uint8_t>(1 + i % 7)});
  }
  return c;
}

using Key = std::tuple<float, float, float, int, int, int>;
Key KeyOf(const Point& p) { return {p.x, p.y, p.z, p.r, p.g, p.b}; }

void ExpectValidTree(const Octree& tree, const PointCloud& cloud, const OctreeOptions& options) {
  const auto nodes = tree.nodes();
  ASSERT_FALSE(nodes.empty());
  EXPECT_EQ(tree.size(), cloud.size());
  EXPECT_EQ(tree.SubtreeCount(0), cloud.size());
  // Every point exactly once: the multiset of points is unchanged, and the nodes' spans tile
  // [0, N) without overlap.
  std::vector<std::pair<std::uint64_t, std::uint64_t>> spans;
  for (const OctreeNode& n : nodes) spans.emplace_back(n.first, n.first + n.count);
  std::sort(spans.begin(), spans.end());
  std::uint64_t at = 0;
  for (const auto& [b, e] : spans) {
    ASSERT_EQ(b, at) << "spans must tile the point array";
    at = e;
  }
  EXPECT_EQ(at, cloud.size());
  std::map<Key, int> count;
  for (const Point& p : cloud.points) ++count[KeyOf(p)];
  for (const Point& p : tree.points()) --count[KeyOf(p)];
  for (const auto& [k, c] : count) ASSERT_EQ(c, 0);

  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const OctreeNode& n = nodes[i];
    EXPECT_FLOAT_EQ(n.spacing, n.side / kGridCells);
    // Points inside the node's cube (up to float rounding at the faces).
    const float eps = 1e-5f * nodes[0].side;
    for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
      const Point& p = tree.points()[k];
      ASSERT_GE(p.x, n.lo[0] - eps);
      ASSERT_LE(p.x, n.lo[0] + n.side + eps);
      ASSERT_GE(p.y, n.lo[1] - eps);
      ASSERT_LE(p.y, n.lo[1] + n.side + eps);
      ASSERT_GE(p.z, n.lo[2] - eps);
      ASSERT_LE(p.z, n.lo[2] + n.side + eps);
      // Inner nodes reset the spacing code; leaves keep it.
      if (n.is_leaf()) {
        ASSERT_NE(p.spacing_code, 0);
      } else {
        ASSERT_EQ(p.spacing_code, 0);
      }
    }
    if (n.is_leaf()) {
      EXPECT_TRUE(n.count <= options.leaf_points || n.level >= options.max_level);
      continue;
    }
    // At most one point per cell of the 128^3 grid of an inner node.
    std::vector<std::uint32_t> cells;
    for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
      const Point& p = tree.points()[k];
      auto c = [&](float x, int a) {
        return std::clamp(static_cast<int>((x - n.lo[a]) * (kGridCells / n.side)), 0,
                          kGridCells - 1);
      };
      cells.push_back(static_cast<std::uint32_t>((c(p.x, 0) << 14) | (c(p.y, 1) << 7) | c(p.z, 2)));
    }
    std::sort(cells.begin(), cells.end());
    EXPECT_EQ(std::adjacent_find(cells.begin(), cells.end()), cells.end()) << "node " << i;
    // Children: one level deeper, half the side, in the right octant.
    for (int c = 0; c < 8; ++c) {
      if (!(n.child_mask & (1u << c))) continue;
      const OctreeNode& ch = tree.child(n, c);
      EXPECT_EQ(ch.level, n.level + 1);
      EXPECT_FLOAT_EQ(ch.side, 0.5f * n.side);
      EXPECT_FLOAT_EQ(ch.lo[0], n.lo[0] + ((c & 1) ? 0.5f * n.side : 0.0f));
      EXPECT_FLOAT_EQ(ch.lo[2], n.lo[2] + ((c & 4) ? 0.5f * n.side : 0.0f));
    }
  }
}

TEST(Octree, EveryPointAppearsExactlyOnceInItsNode) {
  const PointCloud cloud = Scene(200000, testing::kTestSeed);
  OctreeOptions options;
  options.leaf_points = 3000;
  const Octree tree = Octree::Build(cloud, 0.01, options);
  ExpectValidTree(tree, cloud, options);
  const OctreeStats s = tree.Stats();
  EXPECT_GE(s.levels, 3);
  EXPECT_GT(s.leaves, 8u);
  EXPECT_EQ(tree.origin(), cloud.origin);
  // The box is the points' box in world coordinates.
  const BoundingBox box = ComputeBoundingBox(cloud);
  EXPECT_LT((tree.box().min - box.min).norm(), 1e-9);
  EXPECT_LT((tree.box().max - box.max).norm(), 1e-9);
}

// The runs of the 16^3 cells found in one pass are those the binary searches split, at every
// level, and hold exactly the points of their cell.
TEST(Octree, LeafRunsAreTheCellsOfEveryLevel) {
  const PointCloud cloud = Scene(100000, testing::kTestSeed);
  OctreeOptions options;
  options.leaf_points = 3000;
  const Octree tree = Octree::Build(cloud, 0.01, options);
  const auto points = tree.points();
  int checked = 0;
  for (const OctreeNode& n : tree.nodes()) {
    if (n.count < kMortonSortedPoints) continue;
    ++checked;
    std::vector<std::uint32_t> runs(4097);
    MortonLeafRuns(n, points, runs.data());
    ASSERT_EQ(runs[0], 0u);
    ASSERT_EQ(runs[4096], n.count);
    for (std::uint32_t k = 0; k < 4096; ++k) {
      ASSERT_LE(runs[k], runs[k + 1]);
      for (std::uint32_t i = runs[k]; i < runs[k + 1]; ++i)
        ASSERT_EQ(MortonCell(n, points[n.first + i], 4), k);
    }
    std::uint64_t grid[65];
    MortonGridRuns(n, points, grid);
    for (int k = 0; k <= 64; ++k)
      ASSERT_EQ(grid[k], n.first + runs[static_cast<std::size_t>(k) << 6]);
    for (std::uint32_t cell = 0; cell < 64; ++cell) {  // level 3 inside each cell of level 2
      std::uint64_t bounds[9];
      SplitMortonCell(n, points, 3, cell, grid[cell], grid[cell + 1], bounds);
      for (std::uint32_t k = 0; k <= 8; ++k)
        ASSERT_EQ(bounds[k], n.first + runs[(8 * cell + k) << 3]);
    }
  }
  EXPECT_GT(checked, 8);
}

TEST(Octree, SameTreeForAnyThreadCount) {
  const PointCloud cloud = Scene(120000, 7);
  OctreeOptions one, four;
  one.leaf_points = four.leaf_points = 1000;
  one.threads = 1;
  four.threads = 4;
  const Octree a = Octree::Build(cloud, 0.01, one), b = Octree::Build(cloud, 0.01, four);
  ASSERT_EQ(a.nodes().size(), b.nodes().size());
  for (std::size_t i = 0; i < a.nodes().size(); ++i) {
    ASSERT_EQ(a.nodes()[i].first, b.nodes()[i].first);
    ASSERT_EQ(a.nodes()[i].count, b.nodes()[i].count);
    ASSERT_EQ(a.nodes()[i].child_mask, b.nodes()[i].child_mask);
  }
  ASSERT_EQ(0, std::memcmp(a.points().data(), b.points().data(), a.size() * sizeof(Point)));
  ExpectValidTree(b, cloud, four);
}

TEST(Octree, InnerLevelsSubsampleAtTheirSpacing) {
  // A dense plane: the root keeps one point per (side/128)^2 of plane, each level one per cell
  // of its own grid (the cells of a parent's points get one more point each, as in Potree 2),
  // so four times more than its parent.
  PointCloud cloud;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 400000; ++i) cloud.points.push_back(Point{u(rng), u(rng), 0.0f, 1, 2, 3, 5});
  OctreeOptions options;
  options.leaf_points = 5000;
  const Octree tree = Octree::Build(cloud, 0.0008, options);
  const OctreeStats s = tree.Stats();
  ASSERT_GE(s.levels, 3);
  // Root: the 128 x 128 cells of the plane are nearly all occupied (400 points per cell).
  EXPECT_NEAR(static_cast<double>(s.points_per_level[0]), 128.0 * 128.0, 0.01 * 128 * 128);
  EXPECT_NEAR(static_cast<double>(s.points_per_level[1]), 4 * 128.0 * 128.0, 0.01 * 4 * 128 * 128);
}

TEST(Octree, SmallAndDegenerateClouds) {
  PointCloud empty;
  const Octree t0 = Octree::Build(empty, 0.0);
  ASSERT_EQ(t0.nodes().size(), 1u);
  EXPECT_EQ(t0.size(), 0u);
  PointCloud same;
  for (int i = 0; i < 50000; ++i) same.points.push_back(Point{1, 2, 3, 4, 5, 6, 1});
  OctreeOptions options;
  options.leaf_points = 100;
  options.max_level = 6;
  const Octree t1 = Octree::Build(same, 0.0, options);
  ExpectValidTree(t1, same, options);
  EXPECT_LE(t1.Stats().levels, 7);
}

TEST(Octree, EveryTreeHasItsOwnUid) {
  const PointCloud cloud = Scene(2000, 3);
  const Octree a = Octree::Build(cloud, 0.01), b = Octree::Build(cloud, 0.01);
  const Octree copy = a;
  EXPECT_NE(a.uid(), 0u);
  EXPECT_NE(a.uid(),
            b.uid());  // same content, another tree: caches keyed on the uid must not mix them
  EXPECT_EQ(copy.uid(), a.uid());
}

TEST(Octree, CoarseCloudTakesTheTopLevels) {
  const PointCloud cloud = Scene(100000, 11);
  OctreeOptions options;
  options.leaf_points = 2000;
  const Octree tree = Octree::Build(cloud, 0.01, options);
  const PointCloud coarse = tree.CoarseCloud(60000);
  EXPECT_LE(coarse.size(), 60000u);
  EXPECT_GE(coarse.size(), tree.root().count);
  EXPECT_EQ(coarse.origin, cloud.origin);
}

TEST(Octree, RejectsBadOptions) {
  OctreeOptions o;
  o.leaf_points = 0;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(Octree::Build(Scene(10, 1), 0.0, o), InputError);
}

}  // namespace
}  // namespace autotour
