#include "autotour/cloud/spatial_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

Point P(float x, float y, float z) { return Point{x, y, z, 0, 0, 0, 0}; }

// The reference: every point whose SquaredDistance to the local centre is <= r^2, ascending.
std::vector<std::uint32_t> BruteForce(const PointCloud& cloud, const Eigen::Vector3d& center,
                                      double radius) {
  std::vector<std::uint32_t> out;
  if (!(radius >= 0.0) || !center.allFinite()) return out;
  const Eigen::Vector3d q = center - cloud.origin;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (SquaredDistance(cloud.points[i], q) <= radius * radius)
      out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

// Nearest by brute force: smallest distance, then smallest index; -1 if none within max_d.
std::int64_t BruteNearest(const PointCloud& cloud, const Eigen::Vector3d& center, double max_d) {
  const Eigen::Vector3d q = center - cloud.origin;
  double best2 = max_d * max_d;
  std::int64_t best = -1;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double d2 = SquaredDistance(cloud.points[i], q);
    if (d2 < best2 || (d2 == best2 && best < 0)) {
      best2 = d2;
      best = static_cast<std::int64_t>(i);
    }
  }
  return best;
}

// Checks RadiusSearch, ForEachInRadius and CountInRadius against brute force for one query.
void ExpectSameAsBruteForce(const SpatialGrid& grid, const PointCloud& cloud,
                            const Eigen::Vector3d& center, double radius) {
  const std::vector<std::uint32_t> expected = BruteForce(cloud, center, radius);
  std::vector<std::uint32_t> found;
  grid.RadiusSearch(center, radius, &found);
  std::sort(found.begin(), found.end());
  ASSERT_EQ(found, expected) << "center " << center.transpose() << " radius " << radius;
  std::vector<std::uint32_t> visited;
  const Eigen::Vector3d q = center - cloud.origin;
  grid.ForEachInRadius(center, radius, [&](std::uint32_t i, double d2) {
    EXPECT_EQ(d2, SquaredDistance(cloud.points[i], q));
    visited.push_back(i);
  });
  std::sort(visited.begin(), visited.end());
  ASSERT_EQ(visited, expected);
  ASSERT_EQ(grid.CountInRadius(center, radius), expected.size());
}

PointCloud RandomBox(std::size_t n, float extent) {
  PointCloud c;
  std::uniform_real_distribution<float> u(-extent, extent);
  auto& rng = testing::TestRng();
  for (std::size_t i = 0; i < n; ++i) c.points.push_back(P(u(rng), u(rng), 0.3f * u(rng)));
  return c;
}

// Points on a few planes (a scan-like distribution: many empty cells, dense surfaces).
PointCloud RandomPlanes(std::size_t n) {
  PointCloud c;
  std::uniform_real_distribution<float> u(-4.f, 4.f);
  auto& rng = testing::TestRng();
  for (std::size_t i = 0; i < n; ++i) {
    switch (i % 3) {
      case 0: c.points.push_back(P(u(rng), u(rng), 0.f)); break;                   // floor
      case 1: c.points.push_back(P(u(rng), 2.5f, 0.3f * (u(rng) + 4.f))); break;   // wall
      default: c.points.push_back(P(1.f + 0.1f * u(rng), u(rng), u(rng))); break;  // slab
    }
  }
  return c;
}

TEST(SpatialGridOptions, Check) {
  std::string why;
  EXPECT_TRUE(SpatialGridOptions{}.Check(&why));
  EXPECT_DOUBLE_EQ(SpatialGridOptions{}.EffectiveCellSize(), 0.25);
  SpatialGridOptions o;
  o.radius = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("radius"), std::string::npos);
  o = {};
  o.cell_size = -1.0;
  EXPECT_FALSE(o.Check(&why));
  o = {};
  o.max_cells_per_point = std::nan("");
  EXPECT_FALSE(o.Check(nullptr));
  const PointCloud cloud = RandomBox(10, 1.f);
  SpatialGridOptions bad;
  bad.radius = -2.0;
  EXPECT_THROW(SpatialGrid(cloud, bad), InputError);
}

TEST(SpatialGrid, RandomCloudsMatchBruteForceExactly) {
  auto& rng = testing::TestRng();
  std::uniform_real_distribution<double> uq(-6.0, 6.0);
  const std::vector<PointCloud> clouds = {RandomBox(20000, 5.f), RandomPlanes(30000)};
  for (const PointCloud& cloud : clouds) {
    for (const double cell : {0.0, 0.13, 0.7, 3.0}) {
      for (const double cells_per_point : {8.0, 0.0}) {  // dense, then forced hashed
        SpatialGridOptions o;
        o.cell_size = cell;
        o.max_cells_per_point = cells_per_point;
        const SpatialGrid grid(cloud, o);
        EXPECT_EQ(grid.hashed(), cells_per_point == 0.0);
        EXPECT_EQ(grid.indexed_points(), cloud.size());
        for (int t = 0; t < 60; ++t) {
          const Eigen::Vector3d c(uq(rng), uq(rng), 0.5 * uq(rng));
          for (const double r : {0.05, 0.3, 1.0, 2.5, 9.0})
            ExpectSameAsBruteForce(grid, cloud, c, r);
        }
      }
    }
  }
}

TEST(SpatialGrid, PointsExactlyOnTheSphereAreFound) {
  // An integer lattice: queries at lattice points and radius 1, 2, 3 put many points at exactly
  // the radius (their squared distances are exact integers in double).
  PointCloud cloud;
  for (int k = -4; k <= 4; ++k)
    for (int j = -4; j <= 4; ++j)
      for (int i = -4; i <= 4; ++i) cloud.points.push_back(P(float(i), float(j), float(k)));
  for (const double cell : {0.0, 0.5, 1.0, 2.0}) {
    for (const double cells_per_point : {8.0, 0.0}) {
      SpatialGridOptions o;
      o.cell_size = cell;
      o.max_cells_per_point = cells_per_point;
      const SpatialGrid grid(cloud, o);
      for (const Eigen::Vector3d& c : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, -2, 3),
                                       Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(4, 4, 4)}) {
        for (const double r : {1.0, 2.0, 3.0, 5.0}) {
          ExpectSameAsBruteForce(grid, cloud, c, r);
          EXPECT_FALSE(BruteForce(cloud, c, r).empty());
        }
      }
      // 6 neighbours at exactly 1 plus the centre.
      EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), 1.0), 7u);
      EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), std::nextafter(1.0, 0.0)), 1u);
    }
  }
}

TEST(SpatialGrid, RadiusZeroFindsCoincidentPointsOnly) {
  PointCloud cloud = RandomBox(1000, 2.f);
  cloud.points.push_back(cloud.points[17]);  // a duplicate of point 17
  const SpatialGrid grid(cloud);
  const Point& p = cloud.points[17];
  std::vector<std::uint32_t> found;
  EXPECT_EQ(grid.RadiusSearch(Eigen::Vector3d(p.x, p.y, p.z), 0.0, &found), 2u);
  std::sort(found.begin(), found.end());
  EXPECT_EQ(found, (std::vector<std::uint32_t>{17, 1000}));
  EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(p.x, p.y, p.z) + Eigen::Vector3d(1e-4, 0, 0), 0.0),
            0u);
}

TEST(SpatialGrid, QueriesOutsideTheBoundsAndOddRadii) {
  const PointCloud cloud = RandomBox(5000, 3.f);
  for (const double cells_per_point : {8.0, 0.0}) {
    SpatialGridOptions o;
    o.max_cells_per_point = cells_per_point;
    const SpatialGrid grid(cloud, o);
    // Far away: nothing; beside the box: brute force.
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(100, 0, 0), 1.0), 0u);
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(1e30, -1e30, 0), 1.0), 0u);
    ExpectSameAsBruteForce(grid, cloud, Eigen::Vector3d(3.5, 0, 0), 1.0);
    ExpectSameAsBruteForce(grid, cloud, Eigen::Vector3d(-3.2, 3.2, 1.0), 0.8);
    ExpectSameAsBruteForce(grid, cloud, Eigen::Vector3d(50, 50, 50), 90.0);  // reaches inside
    // Everything: huge and infinite radii.
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), 1e6), cloud.size());
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(7, -9, 2), 1e300), cloud.size());
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), std::numeric_limits<double>::infinity()),
              cloud.size());
    // Nothing: negative or NaN radius, non-finite centre.
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), -1.0), 0u);
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(0, 0, 0), std::nan("")), 0u);
    EXPECT_EQ(grid.CountInRadius(Eigen::Vector3d(std::nan(""), 0, 0), 1.0), 0u);
    EXPECT_EQ(
        grid.CountInRadius(Eigen::Vector3d(std::numeric_limits<double>::infinity(), 0, 0), 1.0),
        0u);
  }
}

TEST(SpatialGrid, DegenerateClouds) {
  // Empty cloud and default-constructed grid.
  const PointCloud empty;
  const SpatialGrid g0(empty);
  EXPECT_EQ(g0.CountInRadius(Eigen::Vector3d::Zero(), 1e9), 0u);
  EXPECT_FALSE(g0.Nearest(Eigen::Vector3d::Zero()).has_value());
  const SpatialGrid none;
  std::vector<std::uint32_t> out{1, 2, 3};
  EXPECT_EQ(none.RadiusSearch(Eigen::Vector3d::Zero(), 1.0, &out), 0u);
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(none.Nearest(Eigen::Vector3d::Zero()).has_value());

  // One point.
  PointCloud one;
  one.points.push_back(P(1, 2, 3));
  const SpatialGrid g1(one);
  EXPECT_EQ(g1.dims(), (std::array<std::int64_t, 3>{1, 1, 1}));
  EXPECT_EQ(g1.CountInRadius(Eigen::Vector3d(1, 2, 3.9), 1.0), 1u);
  EXPECT_EQ(g1.CountInRadius(Eigen::Vector3d(1, 2, 4.1), 1.0), 0u);
  ASSERT_TRUE(g1.Nearest(Eigen::Vector3d(10, 2, 3)).has_value());
  EXPECT_DOUBLE_EQ(g1.Nearest(Eigen::Vector3d(10, 2, 3))->distance, 9.0);

  // All points equal.
  PointCloud same;
  for (int i = 0; i < 1000; ++i) same.points.push_back(P(-4, 0.5f, 7));
  const SpatialGrid gs(same);
  EXPECT_EQ(gs.occupied_cells(), 1u);
  EXPECT_EQ(gs.CountInRadius(Eigen::Vector3d(-4, 0.5, 7), 0.0), 1000u);
  EXPECT_EQ(gs.Nearest(Eigen::Vector3d(-3, 0.5, 7))->index, 0u);  // ties: smallest index

  // Collinear (along x, and along a diagonal) and coplanar clouds.
  auto& rng = testing::TestRng();
  std::uniform_real_distribution<float> u(-10.f, 10.f);
  PointCloud line, diagonal, plane;
  for (int i = 0; i < 3000; ++i) {
    const float t = u(rng);
    line.points.push_back(P(t, 1.f, 1.f));
    diagonal.points.push_back(P(t, t, t));
    plane.points.push_back(P(u(rng), u(rng), 2.f));
  }
  for (const PointCloud* c : {&line, &diagonal, &plane}) {
    const SpatialGrid g(*c);
    for (int t = 0; t < 40; ++t) {
      const Eigen::Vector3d q(u(rng), u(rng), u(rng));
      ExpectSameAsBruteForce(g, *c, q, 1.0);
      ExpectSameAsBruteForce(g, *c, q, 6.0);
    }
  }
  EXPECT_EQ(SpatialGrid(line).dims()[1], 1);
}

TEST(SpatialGrid, HugeExtentsUseHashedCellsAndCapTheAxes) {
  // Two clusters 4,000 km apart: 8e6 cells of 0.5 m along x do not fit 21 bits, and the box
  // would be 1e20 cells: the grid hashes the occupied cells and enlarges the cell side.
  PointCloud cloud;
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  auto& rng = testing::TestRng();
  for (int i = 0; i < 4000; ++i) {
    const float base = (i % 2 == 0) ? -2e6f : 2e6f;
    cloud.points.push_back(P(base + u(rng), base + u(rng), base + u(rng)));
  }
  const SpatialGrid grid(cloud);
  EXPECT_TRUE(grid.hashed());
  EXPECT_GT(grid.cell_size(), 0.5);
  for (const std::int64_t d : grid.dims()) EXPECT_LT(d, std::int64_t{1} << 21);
  EXPECT_LT(grid.memory_bytes(), std::size_t{1} << 20);  // proportional to the occupied cells
  for (int t = 0; t < 20; ++t) {
    const double base = (t % 2 == 0) ? -2e6 : 2e6;
    const Eigen::Vector3d q(base + u(rng), base + u(rng), base + u(rng));
    ExpectSameAsBruteForce(grid, cloud, q, 0.5);
    ExpectSameAsBruteForce(grid, cloud, q, 5e6);  // reaches the other cluster
    EXPECT_EQ(grid.Nearest(q)->index, BruteNearest(cloud, q, 1e300));
  }
  // A sparse cloud of a few points spread over kilometres, hashed, and its nearest queries.
  PointCloud sparse;
  std::uniform_real_distribution<float> w(-3000.f, 3000.f);
  for (int i = 0; i < 50; ++i) sparse.points.push_back(P(w(rng), w(rng), 0.1f * w(rng)));
  const SpatialGrid gs(sparse);
  EXPECT_TRUE(gs.hashed());
  for (int t = 0; t < 20; ++t) {
    const Eigen::Vector3d q(w(rng), w(rng), 0.1 * w(rng));
    EXPECT_EQ(gs.Nearest(q)->index, BruteNearest(sparse, q, 1e300));
    ExpectSameAsBruteForce(gs, sparse, q, 800.0);
  }
}

TEST(SpatialGrid, NearestMatchesBruteForce) {
  PointCloud cloud = RandomPlanes(20000);
  cloud.points.push_back(cloud.points[5]);  // a tie: the smaller index wins
  auto& rng = testing::TestRng();
  std::uniform_real_distribution<double> uq(-7.0, 7.0);
  for (const double cells_per_point : {8.0, 0.0}) {
    for (const double cell : {0.0, 0.05, 2.0}) {
      SpatialGridOptions o;
      o.cell_size = cell;
      o.max_cells_per_point = cells_per_point;
      const SpatialGrid grid(cloud, o);
      for (int t = 0; t < 200; ++t) {
        const Eigen::Vector3d q(uq(rng), uq(rng), uq(rng));
        for (const double max_d : {0.1, 0.5, std::numeric_limits<double>::infinity()}) {
          const std::int64_t expected = BruteNearest(cloud, q, max_d);
          const auto found = grid.Nearest(q, max_d);
          if (expected < 0) {
            EXPECT_FALSE(found.has_value());
          } else {
            ASSERT_TRUE(found.has_value());
            EXPECT_EQ(found->index, expected);
            EXPECT_DOUBLE_EQ(found->distance,
                             std::sqrt(SquaredDistance(cloud.points[expected], q)));
          }
        }
      }
      const Point& p5 = cloud.points[5];
      EXPECT_EQ(grid.Nearest(Eigen::Vector3d(p5.x, p5.y, p5.z))->index, 5u);
      EXPECT_EQ(grid.Nearest(Eigen::Vector3d(500, 0, 0), 10.0), std::nullopt);
      EXPECT_EQ(grid.Nearest(Eigen::Vector3d(500, 0, 0))->index,
                BruteNearest(cloud, Eigen::Vector3d(500, 0, 0), 1e300));
      EXPECT_EQ(grid.Nearest(Eigen::Vector3d(0, 0, 0), -1.0), std::nullopt);
    }
  }
}

TEST(SpatialGrid, OriginOffsetAndNonFinitePoints) {
  // A georeferenced cloud (origin at 10^6) queried in world coordinates; NaN/Inf points skipped.
  PointCloud cloud = RandomBox(5000, 4.f);
  cloud.origin = Eigen::Vector3d(512345.25, 6123456.5, 310.0);
  cloud.points[10].x = std::numeric_limits<float>::quiet_NaN();
  cloud.points[20].z = std::numeric_limits<float>::infinity();
  const SpatialGrid grid(cloud);
  EXPECT_EQ(grid.skipped_points(), 2u);
  EXPECT_EQ(grid.indexed_points(), cloud.size() - 2);
  auto& rng = testing::TestRng();
  std::uniform_real_distribution<double> uq(-4.0, 4.0);
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector3d q = cloud.origin + Eigen::Vector3d(uq(rng), uq(rng), uq(rng));
    ExpectSameAsBruteForce(grid, cloud, q, 1.0);
  }
  EXPECT_EQ(grid.CountInRadius(cloud.origin, 1e9), cloud.size() - 2);
}

TEST(SpatialGrid, CellsPartitionTheIndexAndNothingIsCopied) {
  const PointCloud cloud = RandomPlanes(10000);
  for (const double cells_per_point : {8.0, 0.0}) {
    SpatialGridOptions o;
    o.max_cells_per_point = cells_per_point;
    const SpatialGrid grid(cloud, o);
    std::vector<int> seen(cloud.size(), 0);
    std::size_t cells = 0;
    grid.ForEachCell([&](std::span<const std::uint32_t> run, const std::array<std::int64_t, 3>& c) {
      ++cells;
      EXPECT_TRUE(std::is_sorted(run.begin(), run.end()));
      for (const std::uint32_t i : run) {
        ++seen[i];
        // The point lies in its cell's box (up to rounding at the bounds).
        const Point& p = cloud.points[i];
        const Eigen::Vector3d x(p.x, p.y, p.z);
        for (int a = 0; a < 3; ++a) {
          const double lo = grid.lower_corner()[a] + grid.cell_size() * static_cast<double>(c[a]);
          EXPECT_GE(x[a], lo - 1e-9);
          EXPECT_LE(x[a], lo + grid.cell_size() + 1e-9);
        }
      }
    });
    EXPECT_EQ(cells, grid.occupied_cells());
    EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int s) { return s == 1; }));
    // 4 bytes a point plus the cell table, never the 16-byte points.
    EXPECT_GE(grid.memory_bytes(), 4 * cloud.size());
    EXPECT_LT(grid.memory_bytes(), 4 * cloud.size() + 16 * 8 * 8192 + 64);
  }
}

TEST(SpatialGrid, ConcurrentQueriesAgree) {
  const PointCloud cloud = RandomBox(20000, 5.f);
  const SpatialGrid grid(cloud);
  std::vector<Eigen::Vector3d> queries;
  std::uniform_real_distribution<double> uq(-5.0, 5.0);
  for (int t = 0; t < 400; ++t)
    queries.emplace_back(uq(testing::TestRng()), uq(testing::TestRng()), 0.0);
  std::vector<std::size_t> a(queries.size()), b(queries.size());
  auto run = [&](std::vector<std::size_t>* out) {
    std::vector<std::uint32_t> buffer;
    for (std::size_t t = 0; t < queries.size(); ++t)
      (*out)[t] = grid.RadiusSearch(queries[t], 1.0, &buffer);
  };
  std::thread worker(run, &a);
  run(&b);
  worker.join();
  EXPECT_EQ(a, b);
  for (std::size_t t = 0; t < queries.size(); t += 37) {
    EXPECT_EQ(a[t], BruteForce(cloud, queries[t], 1.0).size());
  }
}

}  // namespace
}  // namespace autotour
