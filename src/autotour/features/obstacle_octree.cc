// The LOD-octree back end of ObstacleField (the octree constructor of obstacle.h): Eq. 3 and
// its gradient gathered from the octree's nodes at full resolution, without an index or a copy
// of the points, voxelised on the lattice of the cloud back end (obstacle.cc, whose top holds the
// cost, its gradient and the voxel normalisation).

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "autotour/cloud/cell_hash.h"
#include "autotour/core/error.h"
#include "autotour/features/obstacle.h"
#include "autotour/features/obstacle_internal.h"

namespace autotour::features {
namespace {

using obstacle_internal::kMinDistance;
using obstacle_internal::NodeVoxels;
using obstacle_internal::VoxelSum;

// Voxel sums by key, merged as they are added: a cell hash table (cloud/cell_hash.h) with
// Fibonacci hashing, whose slot order (the order ForEach gives the voxels in, hence the order of
// the cost's sum) is the one this field has always summed in.
class VoxelTable {
 public:
  // Empties the table, sized for `expected` voxels.
  void Reset(std::size_t expected) { table_.Reset(2 * expected + 64); }
  void Add(std::uint64_t key, double x, double y, double z, std::uint32_t count) {
    Sums& s = table_[key];
    s.x += x;
    s.y += y;
    s.z += z;
    s.count += count;
  }
  // Calls fn(const VoxelSum&) for every voxel, in slot order.
  template <typename Fn>
  void ForEach(Fn&& fn) const {
    table_.ForEach([&](std::uint64_t key, const Sums& s) {
      fn(VoxelSum{key, s.x, s.y, s.z, s.count});
    });
  }

 private:
  struct Sums {
    double x = 0, y = 0, z = 0;
    std::uint32_t count = 0;
  };
  CellHashTable<Sums, FibonacciCellSlot> table_;
};

// The nearest point of one octree node to `e` (cloud coordinates), lowering *nearest2 (squared
// distance) when nearer. A node's points are in Morton order of its cube's cells (cloud/octree.h):
// the search descends the cells nearest first, a run split at the next level's cells by `runs`
// (the node's MortonLeafRuns; unused for a node too small to be sorted), and skips a cell whose
// cube (padded for float rounding) is no nearer than the best so far. Runs of at most 32 points,
// and the cells of the 16^3 grid, are scanned. The result is the minimum of the same d^2 over every
// point, as a scan of the node gives.
void NearestInNode(const OctreeNode& n, std::span<const Point> points, const std::uint32_t* runs,
                   const Eigen::Vector3d& e, double* nearest2) {
  auto scan = [&](std::uint64_t a, std::uint64_t b) {
    for (std::uint64_t i = a; i < b; ++i) {
      const Point& p = points[i];
      const double dx = static_cast<double>(p.x) - e.x(), dy = static_cast<double>(p.y) - e.y(),
                   dz = static_cast<double>(p.z) - e.z();
      *nearest2 = std::min(*nearest2, dx * dx + dy * dy + dz * dz);
    }
  };
  if (n.count < kMortonSortedPoints) {
    scan(n.first, n.first + n.count);
    return;
  }
  const double pad = 1e-5 * n.side;
  auto descend = [&](auto&& self, std::uint64_t a, std::uint64_t b, int level, std::uint32_t cell,
                     const Eigen::Vector3d& lo, double side) -> void {
    if (b - a <= 32 || level == 4) {
      scan(a, b);
      return;
    }
    std::uint64_t bounds[9];  // cell 8 cell + k of level + 1, from the 16^3 runs
    const int shift = 3 * (3 - level);
    for (std::uint32_t k = 0; k <= 8; ++k) bounds[k] = n.first + runs[(8 * cell + k) << shift];
    const double half = 0.5 * side;
    std::pair<double, std::uint32_t> order[8];
    int m = 0;
    for (std::uint32_t k = 0; k < 8; ++k) {
      if (bounds[k + 1] == bounds[k]) continue;
      const Eigen::Vector3d clo =
          lo + Eigen::Vector3d((k & 1) ? half : 0.0, (k & 2) ? half : 0.0, (k & 4) ? half : 0.0);
      const Eigen::Vector3d d =
          (clo.array() - pad - e.array()).max(e.array() - (clo.array() + half + pad)).max(0.0);
      order[m++] = {d.squaredNorm(), k};
    }
    for (int j = 1; j < m; ++j) {  // insertion sort of at most 8 (std::sort trips -Warray-bounds)
      for (int q = j; q > 0 && order[q] < order[q - 1]; --q) std::swap(order[q], order[q - 1]);
    }
    for (int j = 0; j < m; ++j) {
      if (order[j].first > *nearest2) break;
      const std::uint32_t k = order[j].second;
      const Eigen::Vector3d clo =
          lo + Eigen::Vector3d((k & 1) ? half : 0.0, (k & 2) ? half : 0.0, (k & 4) ? half : 0.0);
      self(self, bounds[k], bounds[k + 1], level + 1, 8 * cell + k, clo, half);
    }
  };
  descend(descend, n.first, n.first + n.count, 0, 0, Eigen::Vector3d(n.lo[0], n.lo[1], n.lo[2]),
          n.side);
}

}  // namespace

ObstacleField::ObstacleField(const Octree& octree, const ObstacleOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "ObstacleOptions");
  impl_->octree = &octree;
  impl_->voxel = options.voxel;
}

ObstacleCost ObstacleField::EvaluateOctree(const Octree& octree, const Eigen::Vector3d& eye,
                                           const Eigen::Matrix3d& R, bool nearest_only) const {
  const double r = options_.radius;
  const double v = impl_->voxel;
  const bool voxelised = v > 0.0;
  const double d2_floor = (kMinDistance * r) * (kMinDistance * r);
  // A voxel whose centroid is within r has all its points within r + v sqrt(3) (its diagonal);
  // a voxel with a point beyond that lies wholly beyond r, so a partly gathered voxel is never
  // summed.
  const double reach = voxelised ? r + v * std::sqrt(3.0) : r;
  const double reach2 = reach * reach, r2 = r * r;
  const Eigen::Vector3d e = eye - octree.origin();  // cloud coordinates
  const auto nodes = octree.nodes();
  const auto points = octree.points();
  auto box_distance2 = [&](const OctreeNode& n) {
    const Eigen::Vector3d lo(n.box_min[0], n.box_min[1], n.box_min[2]);
    const Eigen::Vector3d hi(n.box_max[0], n.box_max[1], n.box_max[2]);
    if (!(lo.array() <= hi.array()).all()) return std::numeric_limits<double>::infinity();  // empty
    return (lo - e).cwiseMax(e - hi).cwiseMax(0.0).squaredNorm();
  };
  // Nodes whose tight box meets the reach sphere, nearest first (the nearest point is then found
  // in the first few).
  thread_local std::vector<std::uint32_t> visit;
  visit.clear();
  {
    thread_local std::vector<std::uint32_t> stack;
    stack.clear();
    if (!octree.empty()) stack.push_back(0);
    while (!stack.empty()) {
      const std::uint32_t i = stack.back();
      stack.pop_back();
      const OctreeNode& n = nodes[i];
      if (box_distance2(n) > reach2 * (1.0 + 1e-9)) continue;
      visit.push_back(i);
      for (int k = 0; k < n.child_count(); ++k)
        stack.push_back(n.first_child + static_cast<std::uint32_t>(k));
    }
  }
  // Nodes decoded on demand (Octree::residency): every visited node is made resident for the
  // query (full resolution near the eye), released at its end.
  NodePins pins;
  for (const std::uint32_t i : visit) pins.Acquire(octree.residency(), i, /*force=*/true);
  ObstacleCost out;
  double cost = 0.0;
  Eigen::Vector3d grad_eye = Eigen::Vector3d::Zero();
  std::int64_t summed = 0, raw = 0;
  double nearest2 = std::numeric_limits<double>::infinity();
  auto add = [&](const Eigen::Vector3d& to_obstacle, std::uint32_t count) {
    const double d2 = to_obstacle.squaredNorm();
    if (d2 > r2) return;
    const double inv_d2 = 1.0 / std::max(d2, d2_floor);
    cost += 0.5 * inv_d2;
    grad_eye += to_obstacle * (inv_d2 * inv_d2);
    ++summed;
    if (voxelised) raw += count;
  };
  auto scan_nearest = [&](const OctreeNode& n, bool count_raw) {
    for (std::uint64_t i = n.first; i < n.first + n.count; ++i) {
      const Point& p = points[i];
      const double dx = static_cast<double>(p.x) - e.x(), dy = static_cast<double>(p.y) - e.y(),
                   dz = static_cast<double>(p.z) - e.z();
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 <= r2) {
        nearest2 = std::min(nearest2, d2);
        if (count_raw) {
          ++raw;
          add(Eigen::Vector3d(dx, dy, dz), 1);
        }
      }
    }
  };
  if (!voxelised) {
    for (const std::uint32_t i : visit) scan_nearest(nodes[i], true);
  } else {
    // The nearest point: nodes by increasing box distance, while they can beat the best so far;
    // among nodes at the same distance (the eye's ancestors, at 0) the deepest first (children
    // come after their parents), whose small cells give a tight bound that prunes the big nodes'
    // descents early.
    std::sort(visit.begin(), visit.end(), [&](std::uint32_t a, std::uint32_t b) {
      const double da = box_distance2(nodes[a]), db = box_distance2(nodes[b]);
      return da != db ? da < db : a > b;
    });
    // One lock for the whole query (the caches are shared between the threads that query).
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->node_runs.size() != nodes.size()) {
      impl_->node_runs.clear();
      impl_->node_runs.resize(nodes.size());
      impl_->cached_runs = 0;
    }
    for (const std::uint32_t i : visit) {
      if (box_distance2(nodes[i]) > std::min(nearest2, r2)) break;
      double best = std::min(nearest2, r2 * (1.0 + 1e-9));  // only points within r count
      const std::uint32_t* runs = nullptr;
      if (nodes[i].count >= kMortonSortedPoints) {
        if (impl_->node_runs[i] == nullptr) {
          if (impl_->cached_runs == Impl::kMaxCachedRuns) {
            for (auto& cached : impl_->node_runs) cached.reset();
            impl_->cached_runs = 0;
          }
          auto fresh = std::make_unique<std::vector<std::uint32_t>>(4097);
          MortonLeafRuns(nodes[i], points, fresh->data());
          impl_->node_runs[i] = std::move(fresh);
          ++impl_->cached_runs;
        }
        runs = impl_->node_runs[i]->data();
      }
      NearestInNode(nodes[i], points, runs, e, &best);
      if (best <= r2) nearest2 = std::min(nearest2, best);
    }
    if (nearest_only) {
      out.nearest = nearest2 <= r2 ? std::sqrt(nearest2) : r;
      return out;
    }
    // Voxel sums: each visited node's (cached), merged by voxel.
    const OctreeNode& root = nodes[0];
    const Eigen::Vector3d lattice(root.lo[0], root.lo[1], root.lo[2]);
    const double inv_v = 1.0 / v;
    auto key_of = [&](const Point& p) {
      auto cell = [&](float x, int a) {
        return static_cast<std::uint64_t>(
                   std::max(0.0, std::floor((static_cast<double>(x) - lattice[a]) * inv_v))) &
               kCellAxisMask;
      };
      // x in the high bits (the lists sort by x first, below); the + 1 is part of the hashed value.
      return PackCellKey(cell(p.z, 2), cell(p.y, 1), cell(p.x, 0)) + 1;
    };
    auto centre_distance2 = [&](std::uint64_t key) {
      const std::uint64_t k = key - 1;
      const double c[3] = {lattice[0] + (static_cast<double>(k >> 42) + 0.5) * v,
                           lattice[1] + (static_cast<double>((k >> 21) & kCellAxisMask) + 0.5) * v,
                           lattice[2] + (static_cast<double>(k & kCellAxisMask) + 0.5) * v};
      return (Eigen::Vector3d(c[0], c[1], c[2]) - e).squaredNorm();
    };
    // A voxel with a point within reach has its centre within reach + half its diagonal.
    const double keep = reach + 0.5 * v * std::sqrt(3.0) + 1e-9 * (1.0 + reach);
    const double keep2 = keep * keep;
    thread_local VoxelTable table;
    table.Reset(4096);
    // Per visited node, its points' voxel sums by cell of its 4^3 grid (each cell a run of the
    // Morton order, cloud/octree.h; one list for a small node, NodeVoxels): a cell whose
    // cube misses the reach sphere is skipped, a cell wholly within reach adds all its voxels,
    // any other those whose centre is within `keep`. A voxel with a point within reach has that
    // point's cell visited, so every voxel summed below is summed whole. The lists are computed
    // when a query first reaches the cell and kept.
    const double diagonal = v * std::sqrt(3.0);
    const auto cell_range = [&](int axis, std::uint64_t* lo, std::uint64_t* hi) {
      const double a0 = std::floor((e[axis] - keep - lattice[axis]) * inv_v),
                   a1 = std::floor((e[axis] + keep - lattice[axis]) * inv_v);
      *lo = static_cast<std::uint64_t>(std::clamp(a0, 0.0, 2097151.0));
      *hi = static_cast<std::uint64_t>(std::clamp(a1, 0.0, 2097151.0));
    };
    std::uint64_t x0, x1, y0, y1, z0, z1;  // the reach sphere's bounding box in voxel indices
    cell_range(0, &x0, &x1);
    cell_range(1, &y0, &y1);
    cell_range(2, &z0, &z1);
    const std::uint64_t end_key = ((x1 << 42) | 0x3ffffffffffULL) + 1;
    if (impl_->node_voxels.size() != nodes.size()) {
      impl_->node_voxels.clear();
      impl_->node_voxels.resize(nodes.size());
    }
    for (const std::uint32_t i : visit) {
      const OctreeNode& n = nodes[i];
      if (impl_->node_voxels[i] == nullptr) {
        auto fresh = std::make_unique<NodeVoxels>();
        // Cells of at least four voxels across (smaller ones would split most voxels between
        // them, and each part is added on its own).
        const bool by_cells = n.count >= kMortonSortedPoints && 0.25 * n.side >= 4.0 * v;
        fresh->bounds.assign(by_cells ? 65 : 2, 0);
        fresh->sums.resize(by_cells ? 64 : 1);
        if (by_cells) {
          MortonGridRuns(n, points, fresh->bounds.data());
        } else {
          fresh->bounds = {n.first, n.first + n.count};
        }
        impl_->node_voxels[i] = std::move(fresh);
      }
      NodeVoxels* node = impl_->node_voxels[i].get();
      const std::size_t cells = node->sums.size();
      const double cell_side = cells == 64 ? 0.25 * n.side : n.side;
      for (std::size_t k = 0; k < cells; ++k) {
        const std::uint64_t begin = node->bounds[k], end = node->bounds[k + 1];
        if (begin == end) continue;
        const Eigen::Vector3d lo =
            MortonCellCorner(n, cells == 64 ? 2 : 0, static_cast<std::uint32_t>(k));
        const double pad =
            1e-5 * n.side;  // the sort's arithmetic may put a boundary point next door
        const Eigen::Vector3d cube_lo = lo.array() - pad, cube_hi = lo.array() + cell_side + pad;
        if ((cube_lo - e).cwiseMax(e - cube_hi).cwiseMax(0.0).squaredNorm() > reach2 * (1.0 + 1e-9))
          continue;
        if (node->sums[k] == nullptr) {
          thread_local VoxelTable local;
          local.Reset((end - begin) / 4 + 16);
          for (std::uint64_t q = begin; q < end; ++q) {
            const Point& p = points[q];
            local.Add(key_of(p), p.x, p.y, p.z, 1);
          }
          auto built = std::make_unique<std::vector<VoxelSum>>();
          local.ForEach([&](const VoxelSum& s) { built->push_back(s); });
          std::sort(built->begin(), built->end(),
                    [](const VoxelSum& a, const VoxelSum& b) { return a.key < b.key; });
          if (impl_->cached_voxels + built->size() > Impl::kMaxCachedVoxels) {
            for (auto& other : impl_->node_voxels) {
              if (other != nullptr) std::fill(other->sums.begin(), other->sums.end(), nullptr);
            }
            impl_->cached_voxels = 0;
          }
          impl_->cached_voxels += built->size();
          node->sums[k] = std::move(built);
        }
        const std::vector<VoxelSum>& sums = *node->sums[k];
        const Eigen::Vector3d far = (cube_lo - e).cwiseAbs().cwiseMax((cube_hi - e).cwiseAbs());
        if (far.norm() + diagonal < reach) {  // the whole cell within reach: no filter needed
          for (const VoxelSum& s : sums) table.Add(s.key, s.x, s.y, s.z, s.count);
          continue;
        }
        // The list is sorted by key = (x index << 42 | y index << 21 | z index) + 1: the voxels
        // of the sphere's bounding box lie between the keys of its x range (one binary search),
        // and integer tests on the y and z indices reject most others before the distance.
        auto it =
            std::lower_bound(sums.begin(), sums.end(), (x0 << 42) + 1,
                             [](const VoxelSum& s, std::uint64_t key) { return s.key < key; });
        for (; it != sums.end() && it->key <= end_key; ++it) {
          const std::uint64_t key = it->key - 1;
          const std::uint64_t y = (key >> 21) & kCellAxisMask, z = key & kCellAxisMask;
          if (y < y0 || y > y1 || z < z0 || z > z1 || centre_distance2(it->key) > keep2) continue;
          table.Add(it->key, it->x, it->y, it->z, it->count);
        }
      }
    }
    table.ForEach([&](const VoxelSum& s) {
      add(Eigen::Vector3d(s.x, s.y, s.z) / static_cast<double>(s.count) - e, s.count);
    });
  }
  out.cost = cost;
  out.grad_eye_in_world = grad_eye;
  out.grad6.head<3>() = R * grad_eye;
  out.voxels = summed;
  out.points = raw;
  out.nearest = nearest2 <= r2 ? std::sqrt(nearest2) : r;
  return out;
}

}  // namespace autotour::features
