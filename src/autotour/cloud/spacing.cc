#include "autotour/cloud/spacing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <unordered_map>
#include <vector>

#include "autotour/cloud/cell_hash.h"
#include "autotour/core/parallel.h"

namespace autotour {
namespace {

using Vec3 = Eigen::Vector3f;

// The query indices of each cell (a 64-bit cell key), as runs of one array sorted by key, found
// through a cell hash table (cloud/cell_hash.h).
class CellTable {
 public:
  void Build(const std::vector<std::pair<std::uint64_t, int>>& entries) {
    table_.Reset(std::max<std::size_t>(16, 2 * entries.size()));
    std::vector<std::pair<std::uint64_t, int>> sorted = entries;
    std::sort(sorted.begin(), sorted.end());
    ids_.resize(sorted.size());
    for (std::size_t i = 0; i < sorted.size(); ++i) ids_[i] = sorted[i].second;
    for (std::size_t i = 0; i < sorted.size();) {
      std::size_t j = i;
      while (j < sorted.size() && sorted[j].first == sorted[i].first) ++j;
      table_[sorted[i].first] = Run{static_cast<int>(i), static_cast<int>(j - i)};
      i = j;
    }
  }
  // Returns [first, last) of the query ids in the cell, or an empty range.
  std::pair<const int*, const int*> Find(std::uint64_t key) const {
    const Run* run = table_.Find(key);
    if (run == nullptr) return {nullptr, nullptr};
    const int* b = ids_.data() + run->begin;
    return {b, b + run->count};
  }

 private:
  struct Run {
    int begin = 0;
    int count = 0;
  };
  CellHashTable<Run> table_;
  std::vector<int> ids_;
};

// The key of cell (i, j, k), coordinates biased by 2^20 (cells may be negative) and wrapped to
// 21 bits.
std::uint64_t CellKey(std::int64_t i, std::int64_t j, std::int64_t k) {
  constexpr std::int64_t kBias = 1 << 20;
  return PackCellKey(static_cast<std::uint64_t>(i + kBias) & kCellAxisMask,
                     static_cast<std::uint64_t>(j + kBias) & kCellAxisMask,
                     static_cast<std::uint64_t>(k + kBias) & kCellAxisMask);
}

// The points as Vec3, whether a sample (vector<Vec3>) or the cloud itself (span<const Point>,
// read in place: no per-point copy).
struct SamplePoints {
  const std::vector<Vec3>& v;
  std::size_t size() const { return v.size(); }
  Vec3 operator[](std::size_t i) const { return v[i]; }
};
struct CloudPoints {
  std::span<const Point> p;
  std::size_t size() const { return p.size(); }
  Vec3 operator[](std::size_t i) const { return Vec3(p[i].x, p[i].y, p[i].z); }
};

// Below this many points a pass is not worth threads.
constexpr std::size_t kParallelPoints = 1 << 20;

// Nearest-neighbour distance of each query (by index into `points`, excluding itself) among
// `points`, searched within cells of size h. Distances > h are not trustworthy: returned as +inf.
// The pass over the points runs on `threads` threads, each keeping its own minima, combined in
// thread order: a minimum does not depend on the order, so neither does the result.
template <typename Points>
std::vector<float> NearestWithin(const Points& points, const std::vector<std::size_t>& queries,
                                 float h, const Vec3& lo, int threads) {
  auto cell = [&](const Vec3& p) {
    const Eigen::Vector3f c = ((p - lo) / h).array().floor();
    return Eigen::Vector3i(static_cast<int>(c.x()), static_cast<int>(c.y()),
                           static_cast<int>(c.z()));
  };
  std::vector<std::pair<std::uint64_t, int>> entries;
  entries.reserve(queries.size() * 27);
  std::vector<Vec3> query_points(queries.size());
  for (int q = 0; q < static_cast<int>(queries.size()); ++q) {
    query_points[q] = points[queries[q]];
    const Eigen::Vector3i c = cell(query_points[q]);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          entries.emplace_back(CellKey(c.x() + dx, c.y() + dy, c.z() + dz), q);
  }
  CellTable table;
  table.Build(entries);
  const std::size_t n = points.size();
  const int t = n >= kParallelPoints ? std::max(1, threads) : 1;
  std::vector<std::vector<float>> best2(
      static_cast<std::size_t>(t),
      std::vector<float>(queries.size(), std::numeric_limits<float>::infinity()));
  ParallelChunks(n, t, [&](std::size_t begin, std::size_t end, int chunk) {
    float* best = best2[static_cast<std::size_t>(chunk)].data();
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 x = points[i];
      const Eigen::Vector3i c = cell(x);
      const auto [b, e] = table.Find(CellKey(c.x(), c.y(), c.z()));
      for (const int* q = b; q != e; ++q) {
        if (queries[*q] == i) continue;
        best[*q] = std::min(best[*q], (x - query_points[*q]).squaredNorm());
      }
    }
  });
  for (std::size_t k = 1; k < best2.size(); ++k) {
    for (std::size_t q = 0; q < queries.size(); ++q)
      best2[0][q] = std::min(best2[0][q], best2[k][q]);
  }
  std::vector<float> d(queries.size());
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const float dist = std::sqrt(best2[0][q]);
    d[q] = dist <= h ? dist : std::numeric_limits<float>::infinity();
  }
  return d;
}

// Exact NN distances of the queries: retries with 4x larger cells for unresolved queries.
template <typename Points>
std::vector<float> NearestDistances(const Points& points, const std::vector<std::size_t>& queries,
                                    float h, const Vec3& lo, float max_h, int threads) {
  std::vector<float> d(queries.size(), std::numeric_limits<float>::infinity());
  std::vector<int> pending(queries.size());
  std::iota(pending.begin(), pending.end(), 0);
  while (!pending.empty()) {
    std::vector<std::size_t> sub(pending.size());
    for (std::size_t i = 0; i < pending.size(); ++i) sub[i] = queries[pending[i]];
    const std::vector<float> r = NearestWithin(points, sub, h, lo, threads);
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

// The first m indices of a partial Fisher-Yates shuffle of 0..n-1 (swap position i with a uniform
// position in [i, n), for i < m), with O(m) memory: the positions that hold another index than
// their own are kept in a hash map instead of an n-sized array. The same draws of `rng` as the
// shuffle of the array, so the same sample.
std::vector<std::size_t> PartialShuffle(std::size_t n, std::size_t m, std::mt19937_64* rng) {
  std::vector<std::size_t> out(m);
  if (m >= n) {
    std::iota(out.begin(), out.end(), std::size_t{0});
    return out;
  }
  std::unordered_map<std::size_t, std::size_t> moved;
  moved.reserve(2 * m);
  auto at = [&](std::size_t k) {
    const auto it = moved.find(k);
    return it == moved.end() ? k : it->second;
  };
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t j = i + (*rng)() % (n - i);
    const std::size_t vi = at(i), vj = at(j);
    out[i] = vj;  // position i is final: later swaps touch positions > i only
    moved[j] = vi;
    moved.erase(i);
  }
  return out;
}

}  // namespace

SpacingEstimate EstimateSpacing(std::span<const Point> points, const SpacingOptions& options) {
  SpacingEstimate est;
  const std::size_t n = points.size();
  if (n < 2) return est;
  const int threads = options.threads > 0 ? options.threads : DefaultThreadCount();
  const CloudPoints all{points};
  const int t = n >= kParallelPoints ? threads : 1;
  std::vector<Vec3> lows(static_cast<std::size_t>(t)), highs(static_cast<std::size_t>(t));
  ParallelChunks(n, t, [&](std::size_t begin, std::size_t end, int chunk) {
    Vec3 l = Vec3::Constant(std::numeric_limits<float>::infinity()), u = -l;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 x = all[i];
      l = l.cwiseMin(x);
      u = u.cwiseMax(x);
    }
    lows[static_cast<std::size_t>(chunk)] = l;
    highs[static_cast<std::size_t>(chunk)] = u;
  });
  Vec3 lo = lows[0], hi = highs[0];
  for (int k = 1; k < t; ++k) {
    lo = lo.cwiseMin(lows[static_cast<std::size_t>(k)]);
    hi = hi.cwiseMax(highs[static_cast<std::size_t>(k)]);
  }
  const Vec3 extent = hi - lo;
  const float diag = std::max(extent.norm(), 1e-12f);
  std::mt19937_64 rng(options.seed);

  // Step 1: a guess of the spacing from a subsample of M points (its own NN distances scale as
  // sqrt(M/N) on surfaces, which is what scans are).
  const std::size_t m = std::min<std::size_t>(n, 20000);
  const std::vector<std::size_t> sample_ids = PartialShuffle(n, m, &rng);
  std::vector<Vec3> sample(m);
  for (std::size_t i = 0; i < m; ++i) sample[i] = all[sample_ids[i]];
  const int nq = std::min<int>(options.queries, static_cast<int>(m));
  std::vector<std::size_t> sub_queries(nq);
  std::iota(sub_queries.begin(), sub_queries.end(), std::size_t{0});
  const float vol_guess = std::cbrt(std::max(extent.prod(), diag * diag * diag * 1e-9f) / m);
  const std::vector<float> ds = NearestDistances(SamplePoints{sample}, sub_queries,
                                                 std::max(vol_guess, diag * 1e-6f), lo, diag, 1);
  const double guess = Quantile(ds, 0.5) * std::sqrt(static_cast<double>(m) / n);

  // Step 2: exact NN distances of the same queries against the whole cloud.
  const std::vector<std::size_t> queries(sample_ids.begin(), sample_ids.begin() + nq);
  const float h = std::max(static_cast<float>(2 * guess), diag * 1e-6f);
  const std::vector<float> d = NearestDistances(all, queries, h, lo, diag, threads);
  est.median = Quantile(d, 0.5);
  est.p90 = Quantile(d, 0.9);
  est.queries = nq;
  return est;
}

}  // namespace autotour
