#include "autotour/cloud/spatial_grid.h"

#include "autotour/core/error.h"

namespace autotour {

bool SpatialGridOptions::Check(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(std::isfinite(radius) && radius > 0.0)) return fail("radius must be positive and finite");
  if (!(std::isfinite(cell_size) && cell_size >= 0.0)) {
    return fail("cell_size must be finite and >= 0 (0 = radius / 4)");
  }
  if (!(std::isfinite(max_cells_per_point) && max_cells_per_point >= 0.0)) {
    return fail("max_cells_per_point must be finite and >= 0");
  }
  return true;
}

SpatialGrid::SpatialGrid(const PointCloud& cloud, const SpatialGridOptions& options)
    : cloud_(&cloud) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "SpatialGridOptions");
  const std::size_t n = cloud.size();
  if (n >= std::size_t{0xffffffffu}) {
    throw InputError(
        "the spatial grid indexes fewer than 2^32 - 1 points, the cloud has " + std::to_string(n),
        "SpatialGrid");
  }
  // Bounding box of the finite points (local frame).
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Array3f hi = -lo;
  std::size_t finite = 0;
  for (const Point& p : cloud.points) {
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
    const Eigen::Array3f x(p.x, p.y, p.z);
    lo = lo.min(x);
    hi = hi.max(x);
    ++finite;
  }
  skipped_ = n - finite;
  h_ = options.EffectiveCellSize();
  inv_h_ = 1.0 / h_;
  if (finite == 0) return;  // nothing to index: every query finds nothing
  lo_ = lo.cast<double>().matrix();
  hi_ = hi.cast<double>().matrix();
  const Eigen::Vector3d extent = hi_ - lo_;
  // Cap the cells per axis (packed keys hold 21 bits an axis): enlarge the cell if needed.
  if (extent.maxCoeff() * inv_h_ >= static_cast<double>(kMaxCellsPerAxis - 1)) {
    h_ = extent.maxCoeff() / static_cast<double>(kMaxCellsPerAxis - 2);
    inv_h_ = 1.0 / h_;
  }
  for (int a = 0; a < 3; ++a)
    dims_[a] = static_cast<std::int64_t>(std::floor(extent[a] * inv_h_)) + 1;
  slack_ = 1e-9 * (std::max(lo_.cwiseAbs().maxCoeff(), hi_.cwiseAbs().maxCoeff()) + h_);

  const double total =
      static_cast<double>(dims_[0]) * static_cast<double>(dims_[1]) * static_cast<double>(dims_[2]);
  const double dense_cap =
      options.max_cells_per_point * static_cast<double>(std::max<std::size_t>(finite, 8192));
  hashed_ = !(options.max_cells_per_point > 0.0 && total <= dense_cap && total < 4294967040.0);

  // Cell of a finite point, clamped into the grid (clamping only absorbs rounding at hi).
  auto cell = [&](int a, double x) {
    const double c = std::floor((x - lo_[a]) * inv_h_);
    return static_cast<std::int64_t>(std::clamp(c, 0.0, static_cast<double>(dims_[a] - 1)));
  };
  auto coords = [&](const Point& p) {
    return std::array<std::int64_t, 3>{cell(0, p.x), cell(1, p.y), cell(2, p.z)};
  };
  auto is_finite = [](const Point& p) {
    return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  };
  indices_.resize(finite);

  if (!hashed_) {
    // Counting sort by linear cell id (i fastest): counts in start[c + 1], prefix sums, scatter
    // with start[c] as the cursor, then shift the table back by one.
    constexpr std::uint32_t kSkip = 0xffffffffu;
    const auto cells = static_cast<std::size_t>(total);
    std::vector<std::uint32_t> cell_of(n);
    cell_start_.assign(cells + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const Point& p = cloud.points[i];
      if (!is_finite(p)) {
        cell_of[i] = kSkip;
        continue;
      }
      const auto c = coords(p);
      const auto id = static_cast<std::uint32_t>(c[0] + dims_[0] * (c[1] + dims_[1] * c[2]));
      cell_of[i] = id;
      ++cell_start_[id + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) {
      occupied_ += cell_start_[c + 1] != 0 ? 1 : 0;
      cell_start_[c + 1] += cell_start_[c];
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (cell_of[i] != kSkip) indices_[cell_start_[cell_of[i]]++] = static_cast<std::uint32_t>(i);
    }
    for (std::size_t c = cells; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
    cell_start_[0] = 0;
    return;
  }

  // Hashed: packed key per point, an open-addressing table of occupied cells counting its
  // points (cloud/cell_hash.h: grown at load 1/2), run starts by prefix over the slots, scatter.
  std::vector<std::uint64_t> key_of(n, kEmptyCellKey);
  table_.Reset(std::max<std::size_t>(1024, finite / 2));
  for (std::size_t i = 0; i < n; ++i) {
    const Point& p = cloud.points[i];
    if (!is_finite(p)) continue;
    const auto c = coords(p);
    const std::uint64_t key = PackKey(c[0], c[1], c[2]);
    key_of[i] = key;
    ++table_[key].count;
  }
  occupied_ = table_.size();
  std::uint32_t running = 0;
  table_.ForEach([&](std::uint64_t, CellRun& run) {
    run.begin = running;
    running += run.count;
    run.count = 0;  // refilled by the scatter
  });
  for (std::size_t i = 0; i < n; ++i) {
    if (key_of[i] == kEmptyCellKey) continue;
    CellRun& run = *table_.Find(key_of[i]);
    indices_[run.begin + run.count++] = static_cast<std::uint32_t>(i);
  }
}

std::size_t SpatialGrid::memory_bytes() const {
  return indices_.capacity() * sizeof(std::uint32_t) +
         cell_start_.capacity() * sizeof(std::uint32_t) + table_.memory_bytes();
}

std::size_t SpatialGrid::RadiusSearch(const Eigen::Vector3d& center_in_world, double radius,
                                      std::vector<std::uint32_t>* indices) const {
  indices->clear();
  if (cloud_ == nullptr) return 0;
  const Eigen::Vector3d q = center_in_world - cloud_->origin;
  const Point* points = cloud_->points.data();
  const double r2 = radius * radius;
  VisitRadius(
      q, radius,
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        indices->insert(indices->end(), b, e);
      },
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        for (; b != e; ++b) {
          PrefetchAhead(points, b, e);
          if (SquaredDistance(points[*b], q) <= r2) indices->push_back(*b);
        }
      });
  return indices->size();
}

std::size_t SpatialGrid::CountInRadius(const Eigen::Vector3d& center_in_world,
                                       double radius) const {
  if (cloud_ == nullptr) return 0;
  const Eigen::Vector3d q = center_in_world - cloud_->origin;
  const Point* points = cloud_->points.data();
  const double r2 = radius * radius;
  std::size_t count = 0;
  VisitRadius(
      q, radius,
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        count += static_cast<std::size_t>(e - b);
      },
      [&](const std::uint32_t* b, const std::uint32_t* e) {
        for (; b != e; ++b) {
          PrefetchAhead(points, b, e);
          count += SquaredDistance(points[*b], q) <= r2 ? 1 : 0;
        }
      });
  return count;
}

std::optional<SpatialGrid::Neighbor> SpatialGrid::Nearest(const Eigen::Vector3d& center_in_world,
                                                          double max_distance) const {
  if (cloud_ == nullptr || indices_.empty() || !(max_distance >= 0.0) ||
      !center_in_world.allFinite()) {
    return std::nullopt;
  }
  const Eigen::Vector3d q = center_in_world - cloud_->origin;
  const Point* points = cloud_->points.data();
  const double s = QuerySlack(q, std::isfinite(max_distance) ? max_distance : 0.0);
  // Nothing within max_distance of q if even the slackened bounding box is farther.
  {
    const Eigen::Vector3d outside =
        ((lo_.array() - s) - q.array()).max(q.array() - (hi_.array() + s)).max(0.0).matrix();
    if (outside.squaredNorm() * (1.0 - kRadiusMargin) > max_distance * max_distance) {
      return std::nullopt;
    }
  }
  double best2 = max_distance * max_distance;  // accept d2 <= best2
  std::int64_t best = -1;
  auto scan = [&](const std::uint32_t* b, const std::uint32_t* e) {
    for (; b != e; ++b) {
      PrefetchAhead(points, b, e);
      const double d2 = SquaredDistance(points[*b], q);
      if (d2 < best2 || (d2 == best2 && (best < 0 || *b < best))) {
        best2 = d2;
        best = *b;
      }
    }
  };
  // Distances from q to the slackened slab of cell c along axis a: (nearest, farthest).
  auto slab = [&](std::int64_t c, int a) {
    const double b0 = lo_[a] + static_cast<double>(c) * h_ - s;
    const double b1 = lo_[a] + static_cast<double>(c + 1) * h_ + s;
    return std::pair<double, double>(std::max({0.0, b0 - q[a], q[a] - b1}),
                                     std::max(q[a] - b0, b1 - q[a]));
  };
  // The run of cell (i, j, k) (in range), empty when the cell is.
  auto run_of = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const std::uint32_t* base = indices_.data();
    if (!hashed_) {
      const auto c = static_cast<std::size_t>(i + dims_[0] * (j + dims_[1] * k));
      return std::pair<const std::uint32_t*, const std::uint32_t*>(base + cell_start_[c],
                                                                   base + cell_start_[c + 1]);
    }
    const CellRun* slot = table_.Find(PackKey(i, j, k));
    if (slot == nullptr) return std::pair<const std::uint32_t*, const std::uint32_t*>(base, base);
    return std::pair<const std::uint32_t*, const std::uint32_t*>(base + slot->begin,
                                                                 base + slot->begin + slot->count);
  };
  auto result = [&]() -> std::optional<Neighbor> {
    if (best < 0) return std::nullopt;
    return Neighbor{static_cast<std::uint32_t>(best), std::sqrt(best2)};
  };
  // Every occupied cell of a hashed grid, nearest first is not needed: bounded work M.
  auto scan_all_slots = [&]() {
    table_.ForEach([&](std::uint64_t key, const CellRun& run) {
      const std::array<std::int64_t, 3> c = UnpackCellKey(key);
      double lb2 = 0.0;
      for (int a = 0; a < 3; ++a) lb2 += std::pow(slab(c[a], a).first, 2);
      if (lb2 * (1.0 - kRadiusMargin) > best2) return;
      scan(indices_.data() + run.begin, indices_.data() + run.begin + run.count);
    });
    return result();
  };

  // Candidate cells are scanned nearest first (sorted by their lower bound, in a fixed buffer: no
  // allocation), so that best2 shrinks early and prunes the rest.
  struct Candidate {
    double bound2;
    const std::uint32_t* begin;
    const std::uint32_t* end;
  };
  std::array<Candidate, 256> buffer;
  std::size_t used = 0;
  auto flush = [&] {
    std::sort(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(used),
              [](const Candidate& a, const Candidate& b) { return a.bound2 < b.bound2; });
    for (std::size_t c = 0; c < used && buffer[c].bound2 <= best2; ++c) {
      scan(buffer[c].begin, buffer[c].end);
    }
    used = 0;
  };
  // Phase 1, when the search sphere spans many cells (max_distance > 2 cells, or infinite): the
  // first ring of cells around q's cell that holds a point is scanned, which bounds best2 (rings
  // are the cells at Chebyshev distance `ring` from q's unclamped cell c0). Phase 2 then only
  // covers the sphere of that radius.
  std::size_t probes = 0;
  if (!(max_distance <= 2.0 * h_)) {
    double cq[3];
    double k_first = 0.0, k_last = 0.0;  // rings meeting the grid: [k_first, k_last]
    for (int a = 0; a < 3; ++a) {
      // Clamp far queries to a bounded cell coordinate (beyond it rings are just empty).
      cq[a] = std::clamp(RawCell(q[a], a), -4.0 * kMaxCellsPerAxis, 5.0 * kMaxCellsPerAxis);
      const double n1 = static_cast<double>(dims_[a] - 1);
      k_first = std::max(k_first, std::max(-cq[a], cq[a] - n1));
      k_last = std::max(k_last, std::max(cq[a], n1 - cq[a]));
    }
    const std::int64_t c0[3] = {static_cast<std::int64_t>(cq[0]), static_cast<std::int64_t>(cq[1]),
                                static_cast<std::int64_t>(cq[2])};
    double upper2 = std::numeric_limits<double>::infinity();
    for (auto ring = static_cast<std::int64_t>(k_first);
         ring <= static_cast<std::int64_t>(k_last) && !std::isfinite(upper2); ++ring) {
      // Cells of this ring are at least m - h away (m: distance to the faces of cube `ring`).
      if (ring > static_cast<std::int64_t>(k_first)) {
        double m = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 3; ++a) {
          const double b0 = lo_[a] + static_cast<double>(c0[a] - ring) * h_ - s;
          const double b1 = lo_[a] + static_cast<double>(c0[a] + ring + 1) * h_ + s;
          m = std::min({m, q[a] - b0, b1 - q[a]});
        }
        const double m_prev = m - h_;
        if (m_prev > 0.0 && m_prev * m_prev * (1.0 - kRadiusMargin) > best2) return result();
      }
      const std::int64_t klo = std::max<std::int64_t>(0, c0[2] - ring);
      const std::int64_t khi = std::min<std::int64_t>(dims_[2] - 1, c0[2] + ring);
      const std::int64_t jlo = std::max<std::int64_t>(0, c0[1] - ring);
      const std::int64_t jhi = std::min<std::int64_t>(dims_[1] - 1, c0[1] + ring);
      const std::int64_t ilo = std::max<std::int64_t>(0, c0[0] - ring);
      const std::int64_t ihi = std::min<std::int64_t>(dims_[0] - 1, c0[0] + ring);
      for (std::int64_t k = klo; k <= khi; ++k) {
        const bool k_face = k == c0[2] - ring || k == c0[2] + ring;
        const auto [dz_min, dz_max] = slab(k, 2);
        for (std::int64_t j = jlo; j <= jhi; ++j) {
          const bool face = k_face || j == c0[1] - ring || j == c0[1] + ring;
          const auto [dy_min, dy_max] = slab(j, 1);
          const double dyz2 = dz_max * dz_max + dy_max * dy_max;
          const double dyz2_min = dz_min * dz_min + dy_min * dy_min;
          auto visit = [&](std::int64_t i) {
            ++probes;
            const auto [b, e] = run_of(i, j, k);
            if (b == e) return;
            const auto [dx_min, dx_max] = slab(i, 0);
            upper2 = std::min(upper2, dyz2 + dx_max * dx_max);
            const double bound2 = (dyz2_min + dx_min * dx_min) * (1.0 - kRadiusMargin);
            if (bound2 > best2) return;
            buffer[used++] = {bound2, b, e};
            if (used == buffer.size()) flush();
          };
          if (face) {
            for (std::int64_t i = ilo; i <= ihi; ++i) visit(i);
          } else {
            if (c0[0] - ring >= 0 && c0[0] - ring < dims_[0]) visit(c0[0] - ring);
            if (ring > 0 && c0[0] + ring >= 0 && c0[0] + ring < dims_[0]) visit(c0[0] + ring);
          }
        }
      }
      // Sparse hashed grids: once the rings cost more probes than there are occupied cells,
      // scan the occupied cells instead (bounded work whatever the extent).
      if (hashed_ && probes > 2 * occupied_ + 64) return scan_all_slots();
    }
    flush();  // scans the occupied cells of the first occupied ring: best2 <= upper2 now
    if (!std::isfinite(upper2)) return result();  // no occupied cell within max_distance
  }

  // Phase 2: the occupied cells that the sphere of radius sqrt(best2) meets, row by row along the
  // sphere's chords, nearest first.
  auto range = [&](double x0, double x1, int a, std::int64_t* c0, std::int64_t* c1) {
    const double f0 = std::max(0.0, RawCell(x0, a));
    const double f1 = std::min(static_cast<double>(dims_[a] - 1), RawCell(x1, a));
    if (!(f0 <= f1)) return false;
    *c0 = static_cast<std::int64_t>(f0);
    *c1 = static_cast<std::int64_t>(f1);
    return true;
  };
  const double reach2 = best2 * (1.0 + kRadiusMargin);
  const double reach = std::sqrt(reach2) + s;
  std::int64_t j0, j1, k0, k1, i_lo, i_hi;
  if (!range(q.y() - reach, q.y() + reach, 1, &j0, &j1) ||
      !range(q.z() - reach, q.z() + reach, 2, &k0, &k1) ||
      !range(q.x() - reach, q.x() + reach, 0, &i_lo, &i_hi)) {
    return result();
  }
  if (hashed_ && static_cast<double>(i_hi - i_lo + 1) * static_cast<double>(j1 - j0 + 1) *
                         static_cast<double>(k1 - k0 + 1) >
                     static_cast<double>(occupied_)) {
    return scan_all_slots();
  }
  for (std::int64_t k = k0; k <= k1; ++k) {
    const double dz = slab(k, 2).first;
    for (std::int64_t j = j0; j <= j1; ++j) {
      const double dyz2 = dz * dz + std::pow(slab(j, 1).first, 2);
      const double rem = reach2 - dyz2;
      if (rem < 0.0) continue;
      const double half = std::sqrt(rem) + s;
      std::int64_t ia, ib;
      if (!range(q.x() - half, q.x() + half, 0, &ia, &ib)) continue;
      for (std::int64_t i = ia; i <= ib; ++i) {
        const auto [b, e] = run_of(i, j, k);
        if (b == e) continue;
        const double bound2 = (dyz2 + std::pow(slab(i, 0).first, 2)) * (1.0 - kRadiusMargin);
        if (bound2 > best2) continue;
        buffer[used++] = {bound2, b, e};
        if (used == buffer.size()) flush();
      }
    }
  }
  flush();
  return result();
}

}  // namespace autotour
