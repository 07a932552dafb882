#include "autotour/cloud/spacing.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "tests/test_utils.h"

namespace autotour {
// ---- The reference: EstimateSpacing as it was before it stopped copying the cloud (commit
// 4ebd5bd), verbatim but for its name. Its estimates are what the golden renders and tours were
// made with; the O(m)-memory, threaded version must reproduce them bit for bit.
namespace reference {

namespace {  // (the helpers of the reference)

using Vec3 = Eigen::Vector3f;

// Open-addressing table from a 64-bit cell key to a run of query indices.
class CellTable {
 public:
  void Build(const std::vector<std::pair<std::uint64_t, int>>& entries) {
    std::size_t cap = 16;
    while (cap < 2 * entries.size()) cap *= 2;
    mask_ = cap - 1;
    keys_.assign(cap, kEmpty);
    begin_.assign(cap, 0);
    count_.assign(cap, 0);
    std::vector<std::pair<std::uint64_t, int>> sorted = entries;
    std::sort(sorted.begin(), sorted.end());
    ids_.resize(sorted.size());
    for (std::size_t i = 0; i < sorted.size(); ++i) ids_[i] = sorted[i].second;
    for (std::size_t i = 0; i < sorted.size();) {
      std::size_t j = i;
      while (j < sorted.size() && sorted[j].first == sorted[i].first) ++j;
      std::size_t slot = Hash(sorted[i].first) & mask_;
      while (keys_[slot] != kEmpty) slot = (slot + 1) & mask_;
      keys_[slot] = sorted[i].first;
      begin_[slot] = static_cast<int>(i);
      count_[slot] = static_cast<int>(j - i);
      i = j;
    }
  }
  // Returns [first, last) of the query ids in the cell, or an empty range.
  std::pair<const int*, const int*> Find(std::uint64_t key) const {
    std::size_t slot = Hash(key) & mask_;
    while (keys_[slot] != kEmpty) {
      if (keys_[slot] == key) {
        const int* b = ids_.data() + begin_[slot];
        return {b, b + count_[slot]};
      }
      slot = (slot + 1) & mask_;
    }
    return {nullptr, nullptr};
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  static std::size_t Hash(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return static_cast<std::size_t>(k);
  }
  std::size_t mask_ = 0;
  std::vector<std::uint64_t> keys_;
  std::vector<int> begin_, count_, ids_;
};

std::uint64_t CellKey(std::int64_t i, std::int64_t j, std::int64_t k) {
  constexpr std::int64_t kBias = 1 << 20;
  return (static_cast<std::uint64_t>(i + kBias) & 0x1fffff) |
         ((static_cast<std::uint64_t>(j + kBias) & 0x1fffff) << 21) |
         ((static_cast<std::uint64_t>(k + kBias) & 0x1fffff) << 42);
}

// Nearest-neighbour distance of each query (by index into `points`, excluding itself) among
// `points`, searched within cells of size h. Distances > h are not trustworthy: returned as +inf.
std::vector<float> NearestWithin(const std::vector<Vec3>& points, const std::vector<int>& queries,
                                 float h, const Vec3& lo) {
  auto cell = [&](const Vec3& p) {
    const Eigen::Vector3f c = ((p - lo) / h).array().floor();
    return Eigen::Vector3i(static_cast<int>(c.x()), static_cast<int>(c.y()),
                           static_cast<int>(c.z()));
  };
  std::vector<std::pair<std::uint64_t, int>> entries;
  entries.reserve(queries.size() * 27);
  for (int q = 0; q < static_cast<int>(queries.size()); ++q) {
    const Eigen::Vector3i c = cell(points[queries[q]]);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          entries.emplace_back(CellKey(c.x() + dx, c.y() + dy, c.z() + dz), q);
  }
  CellTable table;
  table.Build(entries);
  std::vector<float> best2(queries.size(), std::numeric_limits<float>::infinity());
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const Eigen::Vector3i c = cell(points[i]);
    const auto [b, e] = table.Find(CellKey(c.x(), c.y(), c.z()));
    for (const int* q = b; q != e; ++q) {
      if (queries[*q] == i) continue;
      best2[*q] = std::min(best2[*q], (points[i] - points[queries[*q]]).squaredNorm());
    }
  }
  std::vector<float> d(queries.size());
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const float dist = std::sqrt(best2[q]);
    d[q] = dist <= h ? dist : std::numeric_limits<float>::infinity();
  }
  return d;
}

// Exact NN distances of the queries: retries with 4x larger cells for unresolved queries.
std::vector<float> NearestDistances(const std::vector<Vec3>& points,
                                    const std::vector<int>& queries, float h, const Vec3& lo,
                                    float max_h) {
  std::vector<float> d(queries.size(), std::numeric_limits<float>::infinity());
  std::vector<int> pending(queries.size());
  std::iota(pending.begin(), pending.end(), 0);
  while (!pending.empty()) {
    std::vector<int> sub(pending.size());
    for (std::size_t i = 0; i < pending.size(); ++i) sub[i] = queries[pending[i]];
    const std::vector<float> r = NearestWithin(points, sub, h, lo);
    std::vector<int> next;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      if (std::isfinite(r[i]))
        d[pending[i]] = r[i];
      else
        next.push_back(pending[i]);
    }
    pending.swap(next);
    if (h >= max_h) break;
    h = std::min(h * 4, max_h);
  }
  return d;
}

double Quantile(std::vector<float> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](float x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

SpacingEstimate OldEstimateSpacing(const PointCloud& cloud, const SpacingOptions& options) {
  SpacingEstimate est;
  const std::size_t n = cloud.size();
  if (n < 2) return est;
  std::vector<Vec3> all(n);
  Vec3 lo = Vec3::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    all[i] = Vec3(cloud.points[i].x, cloud.points[i].y, cloud.points[i].z);
    lo = lo.cwiseMin(all[i]);
    hi = hi.cwiseMax(all[i]);
  }
  const Vec3 extent = hi - lo;
  const float diag = std::max(extent.norm(), 1e-12f);
  std::mt19937_64 rng(options.seed);

  // Step 1: a guess of the spacing from a subsample of M points (its own NN distances scale as
  // sqrt(M/N) on surfaces, which is what scans are).
  const std::size_t m = std::min<std::size_t>(n, 20000);
  std::vector<int> sample_ids(n);
  std::iota(sample_ids.begin(), sample_ids.end(), 0);
  if (m < n) {
    for (std::size_t i = 0; i < m; ++i) std::swap(sample_ids[i], sample_ids[i + rng() % (n - i)]);
    sample_ids.resize(m);
  }
  std::vector<Vec3> sample(m);
  for (std::size_t i = 0; i < m; ++i) sample[i] = all[sample_ids[i]];
  const int nq = std::min<int>(options.queries, static_cast<int>(m));
  std::vector<int> sub_queries(nq);
  std::iota(sub_queries.begin(), sub_queries.end(), 0);
  const float vol_guess = std::cbrt(std::max(extent.prod(), diag * diag * diag * 1e-9f) / m);
  const std::vector<float> ds =
      NearestDistances(sample, sub_queries, std::max(vol_guess, diag * 1e-6f), lo, diag);
  const double guess = Quantile(ds, 0.5) * std::sqrt(static_cast<double>(m) / n);

  // Step 2: exact NN distances of the same queries against the whole cloud.
  std::vector<int> queries(nq);
  for (int i = 0; i < nq; ++i) queries[i] = sample_ids[i];
  const float h = std::max(static_cast<float>(2 * guess), diag * 1e-6f);
  const std::vector<float> d = NearestDistances(all, queries, h, lo, diag);
  est.median = Quantile(d, 0.5);
  est.p90 = Quantile(d, 0.9);
  est.queries = nq;
  return est;
}

}  // namespace reference

namespace {

PointCloud Grid(int nx, int ny, float step) {
  PointCloud c;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) c.points.push_back(Point{i * step, j * step, 0.f, 0, 0, 0, 0});
  return c;
}

TEST(EstimateSpacing, RegularGridGivesItsStep) {
  const SpacingEstimate e = EstimateSpacing(Grid(300, 200, 0.01f));
  EXPECT_NEAR(e.median, 0.01, 1e-6);
  EXPECT_NEAR(e.p90, 0.01, 1e-6);
  EXPECT_EQ(e.queries, 2000);
}

TEST(EstimateSpacing, RandomPlaneMatchesTheory) {
  // Poisson points of density rho on a plane: mean NN distance 1/(2 sqrt(rho)), median
  // sqrt(ln 2 / (pi rho)).
  PointCloud c;
  std::uniform_real_distribution<float> u(0.f, 10.f);
  auto& rng = testing::TestRng();
  const int n = 400000;
  for (int i = 0; i < n; ++i) c.points.push_back(Point{u(rng), u(rng), 5.f, 0, 0, 0, 0});
  const double rho = n / 100.0;
  const SpacingEstimate e = EstimateSpacing(c);
  EXPECT_NEAR(e.median, std::sqrt(std::log(2.0) / (M_PI * rho)), 0.05 * e.median);
}

TEST(EstimateSpacing, DegenerateClouds) {
  EXPECT_EQ(EstimateSpacing(PointCloud{}).median, 0.0);
  PointCloud same;
  for (int i = 0; i < 10; ++i) same.points.push_back(Point{1, 2, 3, 0, 0, 0, 0});
  EXPECT_EQ(EstimateSpacing(same).median, 0.0);
  PointCloud two;
  two.points.push_back(Point{0, 0, 0, 0, 0, 0, 0});
  two.points.push_back(Point{3, 4, 0, 0, 0, 0, 0});
  EXPECT_NEAR(EstimateSpacing(two).median, 5.0, 1e-6);
}

// The clouds of the equivalence test: a surface (the usual scan), a volume, clusters far apart
// (unresolved queries that need the retries with larger cells), duplicates, and sizes below,
// at and above the 20,000-point subsample and the 1 M-point threshold of the threaded passes.
std::vector<std::pair<std::string, PointCloud>> EquivalenceClouds() {
  std::vector<std::pair<std::string, PointCloud>> out;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto add = [&](const std::string& name, std::size_t n, auto&& make) {
    PointCloud c;
    for (std::size_t i = 0; i < n; ++i) c.points.push_back(make(i));
    out.emplace_back(name, std::move(c));
  };
  add("plane 1500", 1500, [&](std::size_t) { return Point{u(rng), u(rng), 0.f, 0, 0, 0, 0}; });
  add("grid 20000", 20000, [&](std::size_t i) {
    return Point{
        static_cast<float>(i % 200) * 0.01f, static_cast<float>(i / 200) * 0.01f, 1.f, 0, 0, 0, 0};
  });
  add("wavy surface 300k", 300000, [&](std::size_t) {
    const float x = 4 * u(rng), y = 3 * u(rng);
    return Point{x, y, 0.2f * std::sin(3 * x) * std::cos(2 * y), 0, 0, 0, 0};
  });
  add("volume 100k", 100000,
      [&](std::size_t) { return Point{u(rng), u(rng), u(rng), 0, 0, 0, 0}; });
  add("clusters 50k", 50000, [&](std::size_t i) {
    const float o = static_cast<float>(i % 5) * 1000.f;
    return Point{o + 0.01f * u(rng), 0.01f * u(rng), o * 0.5f, 0, 0, 0, 0};
  });
  Point last{};
  add("duplicates 40k", 40000, [&](std::size_t i) {  // every 5th point repeats the one before
    if (i % 5 != 4) last = Point{u(rng), u(rng), 0.5f, 0, 0, 0, 0};
    return last;
  });
  add("surface 1.3M", 1300000, [&](std::size_t) {
    const float a = 6.2831853f * u(rng), z = 2 * u(rng);
    return Point{100.f + 3 * std::cos(a), -50.f + 3 * std::sin(a), z, 0, 0, 0, 0};
  });
  return out;
}

TEST(EstimateSpacing, BitIdenticalToTheCopyingImplementation) {
  for (const auto& [name, cloud] : EquivalenceClouds()) {
    for (const SpacingOptions base : {SpacingOptions{}, SpacingOptions{500, 12345}}) {
      const SpacingEstimate want = reference::OldEstimateSpacing(cloud, base);
      ASSERT_GT(want.median, 0.0) << name;  // a cloud that tests something
      for (const int threads : {1, 2, 3}) {
        SpacingOptions o = base;
        o.threads = threads;
        const SpacingEstimate got = EstimateSpacing(cloud, o);
        EXPECT_EQ(got.median, want.median)
            << name << ", " << threads << " threads, seed " << base.seed;
        EXPECT_EQ(got.p90, want.p90) << name << ", " << threads << " threads, seed " << base.seed;
        EXPECT_EQ(got.queries, want.queries) << name;
      }
    }
  }
}

}  // namespace
}  // namespace autotour
