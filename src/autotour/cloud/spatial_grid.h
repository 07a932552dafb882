#pragma once

// A uniform grid over a PointCloud for radius and nearest-point queries: the spatial index of the
// obstacle cost (features/obstacle.h, paper Eq. 3: every point within 1 m of the eye) and of any
// other neighbourhood query.
//
// Layout. The cloud's finite points are bucketed into cubic cells of side h (SpatialGridOptions),
// aligned at the minimum corner of their bounding box, by a counting sort: the grid holds one
// uint32 index per point, grouped by cell (indices ascending inside a cell), and where each cell's
// run starts. It never copies the points: queries read the cloud through the indices, so the
// cloud must outlive the grid and must not change while the grid is used.
//
//   * Dense mode (the default whenever the bounding box has at most max_cells_per_point cells per
//     point): a table of nx*ny*nz + 1 run starts, cell (i, j, k) at i + nx (j + ny k). Cells of
//     one row (j, k) are consecutive, so a row segment is one contiguous run of indices.
//   * Hashed mode (huge or very sparse extents: an aerial survey of kilometres at 0.5 m cells):
//     an open-addressing table keyed by the packed cell coordinates (21 bits each) holding the run
//     of each occupied cell only, memory proportional to the occupied cells. Over 2^21 cells per
//     axis the cell side is enlarged so that every axis fits (and the grid says so, cell_size()).
//
// Build: O(N) time (two passes over the points plus one scatter), 4 bytes per point plus the cell
// table. Queries are const and thread-safe (no mutable state), and allocate nothing (the output
// vector of RadiusSearch reuses its capacity).
//
// Radius queries visit the rows (j, k) of cells that the query sphere meets and, on each row, only
// the chord of cells the sphere crosses; cells wholly inside the sphere are passed on as whole
// runs without reading their points (CountInRadius and RadiusSearch only copy or count them),
// only the cells on the sphere's surface are tested point by point. Nearest scans the first
// ring of cells around the query that holds a point, then the cells of the sphere of that
// radius, nearest cell first, pruning by cell distance.
//
// The predicate. Every query answers for the exact set of points p with
//     SquaredDistance(p, center_in_world - cloud.origin) <= radius^2        (all in double),
// the same set as a brute-force loop with SquaredDistance (tested). Cells are classified with a
// relative margin (1e-9 of the coordinates, 1e-12 of r^2) far above the rounding of the
// classification, so a point at exactly the radius is neither lost nor added.
//
// Non-finite points (NaN/Inf coordinates) are left out of the index (skipped_points()).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/cell_hash.h"
#include "autotour/cloud/point_cloud.h"

namespace autotour {

struct SpatialGridOptions {
  // The query radius the grid is tuned for, scene units (the obstacle radius: 1 m in the paper).
  double radius = 1.0;
  // Cell side, scene units; 0 = radius / 4. With cells of r/4 a radius-r query meets at most
  // 9 x 9 rows of cells, most of the sphere's points lie in cells wholly inside it (counted or
  // copied as whole runs, no point test) and the tested surface shell is thin. On the 6 M-point
  // cathedral (r = 1 m, ~1,100 neighbours) r/4 is ~1.7x faster than r/2 and ~3.5x faster than r
  // for radius queries, and the fastest for Nearest; r/5..r/8 gain under 10 % on radius queries
  // but cost memory (4 bytes a cell) and Nearest probes (bench/radius_bench.cc, cell size table).
  double cell_size = 0.0;
  // Dense cell table while nx*ny*nz <= max_cells_per_point * max(points, 8192) (4 bytes a cell:
  // at 8, at most twice the 4 bytes a point of the index itself); hashed cells above it.
  // 0 = always hashed (tests use it to compare the two modes).
  double max_cells_per_point = 8.0;

  // The cell side these options give: cell_size, or radius / 4 when cell_size is 0.
  double EffectiveCellSize() const { return cell_size > 0.0 ? cell_size : 0.25 * radius; }
  // True when the options are usable; otherwise says why in *why (when not null).
  bool Check(std::string* why) const;
};

// Squared distance (scene units^2) between a point and a position given in the cloud's local
// frame (x_in_world - origin), evaluated in double. This is the predicate of every query of
// SpatialGrid; a brute-force loop over it gives exactly the same neighbours. The products are
// summed with explicit fused multiply-adds where the CPU has them, so that the compiler cannot
// contract the expression differently in two places (GCC contracts by default).
inline double SquaredDistance(const Point& p, const Eigen::Vector3d& x_in_local) {
  const double dx = static_cast<double>(p.x) - x_in_local.x();
  const double dy = static_cast<double>(p.y) - x_in_local.y();
  const double dz = static_cast<double>(p.z) - x_in_local.z();
#if defined(__FMA__)
  return std::fma(dz, dz, std::fma(dy, dy, dx * dx));
#else
  return dx * dx + dy * dy + dz * dz;  // without an FMA unit nothing can be contracted
#endif
}

// The uniform grid index (see the top of this file). Copyable and movable; it refers to the cloud
// it was built on by pointer.
class SpatialGrid {
 public:
  // A point of the cloud and its distance to the query centre (scene units).
  struct Neighbor {
    std::uint32_t index = 0;  // index into cloud.points
    double distance = 0.0;    // sqrt(SquaredDistance)
  };

  // An empty grid (no cloud): every query finds nothing.
  SpatialGrid() = default;
  // Indexes the finite points of `cloud`, which must outlive the grid and stay unchanged. Throws
  // InputError when the options fail Check or the cloud has 2^32 - 1 points or more.
  explicit SpatialGrid(const PointCloud& cloud, const SpatialGridOptions& options = {});

  // Calls fn(std::uint32_t index, double squared_distance) for every point within `radius` of
  // `center_in_world` (predicate at the top of the file), in cell order (not sorted by distance).
  // A negative or NaN radius, or a non-finite centre, finds nothing; radius +inf finds all.
  template <typename Fn>
  void ForEachInRadius(const Eigen::Vector3d& center_in_world, double radius, Fn&& fn) const;

  // Replaces *indices with the indices of the points within `radius` (same set and order as
  // ForEachInRadius); returns their number. Reuses the vector's capacity.
  std::size_t RadiusSearch(const Eigen::Vector3d& center_in_world, double radius,
                           std::vector<std::uint32_t>* indices) const;

  // Number of points within `radius` (same set as ForEachInRadius), without reading the points
  // of the cells wholly inside the sphere.
  std::size_t CountInRadius(const Eigen::Vector3d& center_in_world, double radius) const;

  // The point nearest to `center_in_world` among those within max_distance (inclusive), ties
  // broken by the smaller index; nullopt when there is none (or the grid is empty).
  std::optional<Neighbor> Nearest(
      const Eigen::Vector3d& center_in_world,
      double max_distance = std::numeric_limits<double>::infinity()) const;

  // Calls fn(std::span<const std::uint32_t> indices, const std::array<std::int64_t, 3>& cell)
  // once per occupied cell with the indices of its points (ascending) and its coordinates (i, j,
  // k): the cell spans lower_corner() + cell_size() * [i, i + 1) x [j, j + 1) x [k, k + 1) (local
  // frame, up to rounding at the bounds). Dense mode visits cells in (k, j, i) order (spatially
  // coherent), hashed mode in table order.
  template <typename Fn>
  void ForEachCell(Fn&& fn) const;

  // The indexed cloud (nullptr for a default-constructed grid).
  const PointCloud* cloud() const { return cloud_; }
  // The cell side actually used, scene units (larger than asked when an axis had to be capped).
  double cell_size() const { return h_; }
  // Minimum corner of the finite points' bounding box, where cell (0, 0, 0) starts; local frame
  // (x_in_world - origin), scene units.
  const Eigen::Vector3d& lower_corner() const { return lo_; }
  // Cells along x, y, z of the bounding box of the finite points (0 for an empty grid).
  std::array<std::int64_t, 3> dims() const { return dims_; }
  // True when cells are hashed rather than held in a dense table.
  bool hashed() const { return hashed_; }
  // Points in the index (the finite points of the cloud).
  std::size_t indexed_points() const { return indices_.size(); }
  // Points left out because a coordinate is not finite.
  std::size_t skipped_points() const { return skipped_; }
  // Cells holding at least one point.
  std::size_t occupied_cells() const { return occupied_; }
  // Bytes held by the index (indices and cell table), not counting the cloud.
  std::size_t memory_bytes() const;

 private:
  // The run [begin, begin + count) of one occupied cell of the hashed table (cloud/cell_hash.h,
  // keyed by the packed (i, j, k)).
  struct CellRun {
    std::uint32_t begin = 0;
    std::uint32_t count = 0;
  };
  static constexpr std::int64_t kMaxCellsPerAxis = (std::int64_t{1} << kCellKeyBits) - 1;
  static constexpr double kRadiusMargin = 1e-12;  // relative margin on r^2 (see the top)
  // Points fetched ahead when a run is read through the index: the points of a cell are scattered
  // in memory unless the scan is spatially ordered, so this keeps several cache misses in flight.
  static constexpr std::ptrdiff_t kPrefetch = 8;

  // Fetches the point of b[kPrefetch] into the cache when it is inside the run [b, e).
  static void PrefetchAhead(const Point* points, const std::uint32_t* b, const std::uint32_t* e) {
    if (e - b > kPrefetch) __builtin_prefetch(points + b[kPrefetch]);
  }

  // The hashed table's key of cell (i, j, k) (each in [0, 2^21)).
  static std::uint64_t PackKey(std::int64_t i, std::int64_t j, std::int64_t k) {
    return PackCellKey(static_cast<std::uint64_t>(i), static_cast<std::uint64_t>(j),
                       static_cast<std::uint64_t>(k));
  }
  // Unclamped cell coordinate of x along axis a, as a double (may be out of range or huge).
  double RawCell(double x, int a) const { return std::floor((x - lo_[a]) * inv_h_); }
  // Calls fn(const std::uint32_t* begin, const std::uint32_t* end) for the non-empty runs of the
  // cells i0..i1 (in range, i0 <= i1) of row (j, k): one run in dense mode, one per cell hashed.
  template <typename Fn>
  void ForRowSegment(std::int64_t i0, std::int64_t i1, std::int64_t j, std::int64_t k,
                     Fn&& fn) const;
  // The traversal behind every radius query (see the top of the file): calls
  // inside(begin, end) for runs of indices whose points all satisfy the predicate and
  // boundary(begin, end) for runs that must be tested point by point. `center` is local.
  template <typename Inside, typename Boundary>
  void VisitRadius(const Eigen::Vector3d& center, double radius, Inside&& inside,
                   Boundary&& boundary) const;
  // Slack added to cell bounds for a query at `center` with `radius` (local frame).
  double QuerySlack(const Eigen::Vector3d& center, double radius) const {
    return slack_ + 1e-9 * (std::abs(radius) + center.cwiseAbs().maxCoeff());
  }

  const PointCloud* cloud_ = nullptr;
  std::vector<std::uint32_t> indices_;            // point indices grouped by cell
  std::vector<std::uint32_t> cell_start_;         // dense: run starts, nx*ny*nz + 1 entries
  CellHashTable<CellRun> table_;                  // hashed: the runs of the occupied cells
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero();  // local min corner of the finite points
  Eigen::Vector3d hi_ = Eigen::Vector3d::Zero();  // local max corner of the finite points
  double h_ = 0.0;                                // cell side
  double inv_h_ = 0.0;                            // 1 / h_
  double slack_ = 0.0;  // margin on cell bounds for the rounding of the cell assignment
  std::array<std::int64_t, 3> dims_ = {0, 0, 0};
  bool hashed_ = false;
  std::size_t skipped_ = 0;
  std::size_t occupied_ = 0;
};

// ---- implementation of the templates --------------------------------------------------------

template <typename Fn>
void SpatialGrid::ForRowSegment(std::int64_t i0, std::int64_t i1, std::int64_t j, std::int64_t k,
                                Fn&& fn) const {
  const std::uint32_t* base = indices_.data();
  if (!hashed_) {
    const std::int64_t row = dims_[0] * (j + dims_[1] * k);
    const std::uint32_t b = cell_start_[static_cast<std::size_t>(row + i0)];
    const std::uint32_t e = cell_start_[static_cast<std::size_t>(row + i1 + 1)];
    if (b < e) fn(base + b, base + e);
    return;
  }
  for (std::int64_t i = i0; i <= i1; ++i) {
    if (const CellRun* s = table_.Find(PackKey(i, j, k))) {
      fn(base + s->begin, base + s->begin + s->count);
    }
  }
}

template <typename Inside, typename Boundary>
void SpatialGrid::VisitRadius(const Eigen::Vector3d& q, double radius, Inside&& inside,
                              Boundary&& boundary) const {
  if (indices_.empty() || !(radius >= 0.0) || !q.allFinite()) return;
  const double r2 = radius * radius;
  const double r2_out = r2 * (1.0 + kRadiusMargin);  // beyond it a cell surely holds no answer
  const double r2_in = r2 * (1.0 - kRadiusMargin);   // within it every point surely answers
  const double s = QuerySlack(q, std::isfinite(radius) ? radius : 0.0);
  // Whole cloud inside (also radius = +inf): the farthest corner of the slackened box.
  {
    const Eigen::Vector3d far = (q - (lo_.array() - s).matrix())
                                    .cwiseAbs()
                                    .cwiseMax((q - (hi_.array() + s).matrix()).cwiseAbs());
    if (far.squaredNorm() <= r2_in) {
      inside(indices_.data(), indices_.data() + indices_.size());
      return;
    }
  }
  // Distance from q to the slackened slab of cell c along axis a: (nearest, farthest).
  auto slab = [&](std::int64_t c, int a) {
    const double b0 = lo_[a] + static_cast<double>(c) * h_ - s;
    const double b1 = lo_[a] + static_cast<double>(c + 1) * h_ + s;
    const double dmin = std::max({0.0, b0 - q[a], q[a] - b1});
    const double dmax = std::max(q[a] - b0, b1 - q[a]);
    return std::pair<double, double>(dmin, dmax);
  };
  // Cell range along axis a of the interval [x0, x1] (local), clamped; false when empty.
  auto range = [&](double x0, double x1, int a, std::int64_t* c0, std::int64_t* c1) {
    const double n1 = static_cast<double>(dims_[a] - 1);
    const double f0 = std::max(0.0, RawCell(x0, a));
    const double f1 = std::min(n1, RawCell(x1, a));
    if (!(f0 <= f1)) return false;
    *c0 = static_cast<std::int64_t>(f0);
    *c1 = static_cast<std::int64_t>(f1);
    return true;
  };
  const double reach = std::sqrt(r2_out) + s;
  std::int64_t j0, j1, k0, k1, i_lo, i_hi;
  if (!range(q.y() - reach, q.y() + reach, 1, &j0, &j1) ||
      !range(q.z() - reach, q.z() + reach, 2, &k0, &k1) ||
      !range(q.x() - reach, q.x() + reach, 0, &i_lo, &i_hi)) {
    return;
  }
  // Hashed grid and a box of more cells than are occupied: classify every occupied cell instead.
  if (hashed_ && static_cast<double>(i_hi - i_lo + 1) * static_cast<double>(j1 - j0 + 1) *
                         static_cast<double>(k1 - k0 + 1) >
                     static_cast<double>(occupied_)) {
    table_.ForEach([&](std::uint64_t key, const CellRun& run) {
      const std::array<std::int64_t, 3> c = UnpackCellKey(key);
      double dmin2 = 0.0, dmax2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        const auto [dmin, dmax] = slab(c[a], a);
        dmin2 += dmin * dmin;
        dmax2 += dmax * dmax;
      }
      if (dmin2 > r2_out) return;
      const std::uint32_t* b = indices_.data() + run.begin;
      if (dmax2 <= r2_in) {
        inside(b, b + run.count);
      } else {
        boundary(b, b + run.count);
      }
    });
    return;
  }
  for (std::int64_t k = k0; k <= k1; ++k) {
    const auto [dz_min, dz_max] = slab(k, 2);
    const double rem_z = r2_out - dz_min * dz_min;
    if (rem_z < 0.0) continue;
    for (std::int64_t j = j0; j <= j1; ++j) {
      const auto [dy_min, dy_max] = slab(j, 1);
      const double rem = rem_z - dy_min * dy_min;
      if (rem < 0.0) continue;
      // Chord of the sphere on this row: cells that may hold an answer.
      const double half = std::sqrt(rem) + s;
      std::int64_t ia, ib;
      if (!range(q.x() - half, q.x() + half, 0, &ia, &ib)) continue;
      // Cells wholly inside: their slackened x-interval within the inner chord.
      const double rem_in = r2_in - dz_max * dz_max - dy_max * dy_max;
      std::int64_t ii0 = ib + 1, ii1 = ib;  // empty unless the inner chord holds a cell
      if (rem_in > 0.0) {
        const double hin = std::sqrt(rem_in);
        const double c0 = std::ceil((q.x() - hin + s - lo_.x()) * inv_h_);
        const double c1 = std::floor((q.x() + hin - s - lo_.x()) * inv_h_) - 1.0;
        const double f0 = std::max(c0, static_cast<double>(ia));
        const double f1 = std::min(c1, static_cast<double>(ib));
        if (f0 <= f1) {
          ii0 = static_cast<std::int64_t>(f0);
          ii1 = static_cast<std::int64_t>(f1);
        }
      }
      if (ii0 > ii1) {
        ForRowSegment(ia, ib, j, k, boundary);
        continue;
      }
      if (ia < ii0) ForRowSegment(ia, ii0 - 1, j, k, boundary);
      ForRowSegment(ii0, ii1, j, k, inside);
      if (ii1 < ib) ForRowSegment(ii1 + 1, ib, j, k, boundary);
    }
  }
}

template <typename Fn>
void SpatialGrid::ForEachInRadius(const Eigen::Vector3d& center_in_world, double radius,
                                  Fn&& fn) const {
  if (cloud_ == nullptr) return;
  const Eigen::Vector3d q = center_in_world - cloud_->origin;
  const Point* points = cloud_->points.data();
  const double r2 = radius * radius;
  VisitRadius(
      q, radius,
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        for (; b != e; ++b) {
          PrefetchAhead(points, b, e);
          fn(*b, SquaredDistance(points[*b], q));
        }
      },
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        for (; b != e; ++b) {
          PrefetchAhead(points, b, e);
          const double d2 = SquaredDistance(points[*b], q);
          if (d2 <= r2) fn(*b, d2);
        }
      });
}

template <typename Fn>
void SpatialGrid::ForEachCell(Fn&& fn) const {
  const std::uint32_t* base = indices_.data();
  if (!hashed_) {
    std::size_t c = 0;
    for (std::int64_t k = 0; k < dims_[2]; ++k) {
      for (std::int64_t j = 0; j < dims_[1]; ++j) {
        for (std::int64_t i = 0; i < dims_[0]; ++i, ++c) {
          if (cell_start_[c] < cell_start_[c + 1]) {
            fn(std::span<const std::uint32_t>(base + cell_start_[c], base + cell_start_[c + 1]),
               std::array<std::int64_t, 3>{i, j, k});
          }
        }
      }
    }
    return;
  }
  table_.ForEach([&](std::uint64_t key, const CellRun& run) {
    fn(std::span<const std::uint32_t>(base + run.begin, base + run.begin + run.count),
       UnpackCellKey(key));
  });
}

}  // namespace autotour
