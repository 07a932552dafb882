// Obstacle cost of the paper (Sec. 2.1, Eq. 3) and its gradient (Sec. 2.2, Eq. 13-14).
//
// ---- The cost ----------------------------------------------------------------------------------
//
//     O(eye) = sum_k 1 / (2 d_k^2),    d_k = |p_k - eye|,  over the obstacles p_k with d_k <= r
//     (Eq. 3)
//
// ---- The gradient, and how it relates to Eq. 14
// --------------------------------------------------
//
// With cP_k = cam_from_world * p_k = R (p_k - eye), d_k^2 = |cP_k|^2 and the twist convention of
// camera/se3.h (a static point moves as d(cP)/dt = -v - w x cP), a camera twist [v, w] changes
// d_k^2 at the rate 2 cP_k . (-v - w x cP_k) = -2 cP_k . v (the w term is orthogonal to cP_k), so
//
//     dO/dv = sum_k -1/(2 d_k^4) * (-2 cP_k) = sum_k cP_k / d_k^4,          dO/dw = 0,
//
// and with respect to the eye position in world coordinates (eye moves by R^T v for a twist v):
//
//     dO/d(eye) = sum_k (p_k - eye) / d_k^4 = R^T dO/dv.
//
// Both point *towards* the obstacles (moving closer raises O); the controller's step
// -[dO]^+ O (Eq. 17 restricted to the obstacle row) moves the eye away from them.
// The paper's Eq. 14 prints sum_k cP_k / |cP_k|^2, i.e. each unit direction cP_k/d_k weighted by
// 1/d_k instead of 1/d_k^3: that is the gradient of sum_k ln(d_k) up to sign, not of Eq. 3, and it
// differs from the true derivative by a factor d_k^2 per obstacle (x4 at 0.5 m, x100 at 10 cm).
// Eq. 17 stacks O and dO/dr as a first-order Taylor pair (Eq. 13: O(r0) + dO/dr dr = 0), which is
// only consistent with the true derivative of the very O that is stacked, so we implement the
// exact derivative of Eq. 3 (tested against central differences of O under Exp(xi)).
//
// ---- Normalisation for dense scans (ObstacleOptions::voxel)
// --------------------------------------
//
// With every point an obstacle (the paper's raw sum, voxel = 0), a surface of density rho
// (points / m^2) at distance D contributes O ~ pi rho ln(r / D): O scales with the scan density,
// and dense scans put 10^4..10^6 points inside 1 m, so the same room costs 10..1000x more in a
// denser scan and the obstacle row of Eq. 17 drowns the entropy rows. We group the points into
// cubic voxels of side `voxel` (5 cm by default) and sum Eq. 3 over the occupied voxels, each
// represented by the centroid of its points:
//   * density independent: once the spacing is below the voxel, a surface gives ~1/voxel^2
//     obstacles per m^2 whatever the scan density (measurement below);
//   * smooth: the centroids are fixed points, so O is a fixed sum of 1/(2 d^2) terms, C-infinity in
//     the eye except when a centroid crosses the radius sphere (a jump of 1/(2 r^2) = 0.5, as for
//     every raw point of the paper's sum, measured below). The nearest point of each voxel instead
//     would switch representatives as the eye moves (jumps of up to voxel*sqrt(3) in position,
//     a discontinuous O and a gradient that does not integrate to it);
//   * infinite at the obstacles: O -> infinity like 1/(2 D^2) as the eye approaches any centroid,
//     and the centroids lie on the surfaces (exactly on planes; on curved surfaces within the
//     sagitta voxel^2 / (8 R), 1.2 mm for the cathedral's 0.26 m columns, behind a convex surface
//     and in front of a concave one). Like the paper's sum between its points, the voxel sum stays
//     finite where the eye would cross a surface between centroids: there O grows like
//     pi rho_v ln(r / D) down to D ~ voxel / 2 (rho_v = 1 / voxel^2), reaching 4.4e3 at the
//     surface midway between 4 centroids (x4.7 its value 30 cm away; the raw sum of a 1 cm scan
//     midway between 4 points: x6.8), and its gradient like pi rho_v / D (tests
//     CostTendsToInfinityAtTheObstacles, GradientMatchesFiniteDiffNearASurface). The surface is
//     thus "porous" at the voxel scale (5 cm) rather than at the scan spacing (a controller step
//     that could jump 5 cm through a wall could jump the raw sum's 2 cm gaps as well).
// The obstacle count (ObstacleCost::points, the paper's Fig. 6b) stays the raw number of scan
// points within the radius, and `nearest` the distance to the nearest raw point.
//
// Measurement (obstacle_test.cc, DensityIndependenceOfTheVoxelNormalisation): the same surfaces
// jittered-sampled at 0.5 / 1 / 2 / 3 cm (40,000 .. 1,100 points per m^2), eye at `gap` from the
// surface, O with r = 1 m:
//
//   scene          gap | raw 0.5 cm    1 cm   2 cm   3 cm | voxel 0.5 cm  1 cm  2 cm  3 cm
//   wall           0.3 |    151,300  37,823  9,464  4,240 |        1,514 1,514 1,511 1,509
//   wall           0.6 |     64,189  16,047  4,005  1,802 |          643   643   642   641
//   slanted wall   0.3 |    151,286  37,816  9,453  4,245 |        2,276 2,157 1,947 1,691
//   slanted wall   0.6 |     64,185  16,039  4,011  1,796 |          967   915   824   720
//   pillar r 0.26  0.3 |    123,735  31,029  7,762  3,472 |        1,545 1,544 1,504 1,353
//   pillar r 0.26  0.6 |     39,036   9,789  2,453  1,095 |          493   492   480   432
//
// Raw: x36 from 3 cm to 0.5 cm (x4 per halving of the spacing). Voxelised: x1.00 on the
// axis-aligned wall, x1.14 on the pillar and x1.35 on the slanted wall from 3 cm to 0.5 cm (coarse
// samplings leave empty the voxels that a slanted or curved surface only clips at a corner), and
// within 6 % from 1 cm to 0.5 cm: it converges as scans get denser, where the raw sum diverges.
// Smoothness (CostAlongAnApproachIsSmooth, eye walking to a wall from 0.7 to 0.1 m in 1 mm
// steps): the largest step change not predicted by the gradient is 0.58 % of O voxelised at 1 cm
// (0.25 % raw), each obstacle entering the sphere adding 1/(2 r^2) = 0.5; over the whole walk the
// gradient explains 87.6 % of the change of O, as the continuum predicts for the hard cut-off of
// Eq. 3 (pi rho (ln 7 - 0.24) of pi rho ln 7): the rest is the flux of obstacles through the
// sphere, raw or voxelised alike, a property of Eq. 3 itself (its share grows as D^2 / (1 - D^2)
// with the distance D to a plane, r = 1).
// On the cathedral (2.15 cm spacing) the voxels halve the obstacles summed: 505 centroids for
// 1,125 points within 1 m on average (bench/radius_bench.cc).
//
// A point at distance 0 would make O infinite: distances are floored at kMinDistance * radius
// (O stays finite, 5e11 per obstacle at r = 1 m, and its gradient 0 for a coincident obstacle).

#include "autotour/features/obstacle.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <queue>
#include <span>
#include <vector>

#include "autotour/cloud/spatial_grid.h"
#include "autotour/core/error.h"

namespace autotour::features {
namespace {

// Distances below kMinDistance * radius count as that distance (see the top of the file).
constexpr double kMinDistance = 1e-6;

// Points fetched ahead when reading a cell's points through the index (memory-level parallelism
// for scans whose point order is not spatial).
constexpr std::size_t kPrefetch = 16;

// Voxel centroids of `cloud`: one point per occupied cubic voxel of side `voxel` (a lattice
// aligned at the cloud's minimum corner), at the mean position of its points, with their mean
// colour; same origin as the cloud. O(N): the points are bucketed by a grid of coarse cells of
// m x m x m voxels (m in 1..16), then each coarse cell's points are accumulated into its m^3
// voxels. `grid` is reused as the coarse grid when its cell is a whole number m of voxels (the
// default: r/4 = 25 cm = 5 voxels), otherwise a coarse grid is built here. The centroids come out
// coarse cell by coarse cell (spatially coherent in memory). *voxel_used is the side actually
// used: `voxel`, unless the coarse grid had to enlarge its cells (over 2^21 cells per axis), in
// which case the voxels grow with them.
PointCloud VoxelCentroids(const PointCloud& cloud, const SpatialGrid& grid, double voxel,
                          double* voxel_used) {
  const double ratio = grid.cell_size() / voxel;
  int m = static_cast<int>(std::round(ratio));
  std::optional<SpatialGrid> own;
  if (m < 1 || m > 16 || std::abs(ratio - m) > 1e-9 * ratio) {
    m = static_cast<int>(std::clamp(std::floor(grid.cell_size() / voxel), 1.0, 16.0));
    SpatialGridOptions coarse;
    coarse.radius = grid.cell_size() * 4.0;
    coarse.cell_size = m * voxel;
    own.emplace(cloud, coarse);
  }
  const SpatialGrid& buckets = own ? *own : grid;
  const double v = buckets.cell_size() / m;
  *voxel_used = v;
  const double inv_v = 1.0 / v;
  const Eigen::Vector3d lo = buckets.lower_corner();
  struct Sum {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    Eigen::Vector3d rgb = Eigen::Vector3d::Zero();
    std::uint32_t count = 0;
  };
  std::vector<Sum> sums(static_cast<std::size_t>(m) * m * m);
  std::vector<std::uint32_t> touched;
  touched.reserve(sums.size());
  PointCloud centroids;
  centroids.origin = cloud.origin;
  buckets.ForEachCell(
      [&](std::span<const std::uint32_t> run, const std::array<std::int64_t, 3>& cell) {
        for (std::size_t n = 0; n < run.size(); ++n) {
          // The run's points are scattered in memory (shuffled scans): fetch ahead.
          if (n + kPrefetch < run.size()) __builtin_prefetch(&cloud.points[run[n + kPrefetch]]);
          const Point& p = cloud.points[run[n]];
          const Eigen::Vector3d x(p.x, p.y, p.z);
          std::uint32_t slot = 0;
          for (int a = 2; a >= 0; --a) {
            // Voxel within the coarse cell (clamped: rounding at a coarse cell's bound).
            const double f = std::floor((x[a] - lo[a]) * inv_v) - static_cast<double>(cell[a] * m);
            slot = slot * static_cast<std::uint32_t>(m) +
                   static_cast<std::uint32_t>(std::clamp(f, 0.0, static_cast<double>(m - 1)));
          }
          Sum& sum = sums[slot];
          if (sum.count == 0) touched.push_back(slot);
          sum.position += x;
          sum.rgb += Eigen::Vector3d(p.r, p.g, p.b);
          ++sum.count;
        }
        std::sort(touched.begin(), touched.end());
        for (const std::uint32_t slot : touched) {
          Sum& sum = sums[slot];
          const double inv = 1.0 / static_cast<double>(sum.count);
          const Eigen::Vector3d c = sum.position * inv;
          const Eigen::Vector3d rgb = (sum.rgb * inv).array().round();
          centroids.points.push_back(
              Point{static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()),
                    static_cast<std::uint8_t>(rgb.x()), static_cast<std::uint8_t>(rgb.y()),
                    static_cast<std::uint8_t>(rgb.z()), 0});
          sum = Sum{};
        }
        touched.clear();
      });
  return centroids;
}

// Voxel sums keyed by packed lattice coordinates (+1, so that 0 marks an empty slot), in an
// open-addressing hash table; iteration in slot order (deterministic).
struct VoxelSum {
  std::uint64_t key = 0;
  double x = 0, y = 0, z = 0;
  std::uint32_t count = 0;
};

class VoxelTable {
 public:
  void Reset(std::size_t expected) {
    bits_ = 6;
    while ((std::size_t{1} << bits_) < 2 * expected + 64) ++bits_;
    slots_.assign(std::size_t{1} << bits_, VoxelSum{});
    used_ = 0;
  }
  void Add(std::uint64_t key, double x, double y, double z, std::uint32_t count) {
    if (2 * (used_ + 1) > slots_.size()) Grow();
    const std::size_t mask = slots_.size() - 1;
    std::size_t i = static_cast<std::size_t>((key * 0x9e3779b97f4a7c15ULL) >> (64 - bits_));
    while (slots_[i].key != 0 && slots_[i].key != key) i = (i + 1) & mask;
    VoxelSum& s = slots_[i];
    if (s.key == 0) {
      s.key = key;
      ++used_;
    }
    s.x += x;
    s.y += y;
    s.z += z;
    s.count += count;
  }
  template <typename Fn>
  void ForEach(Fn&& fn) const {
    for (const VoxelSum& s : slots_) {
      if (s.key != 0) fn(s);
    }
  }

 private:
  void Grow() {
    std::vector<VoxelSum> old;
    old.swap(slots_);
    ++bits_;
    slots_.assign(std::size_t{1} << bits_, VoxelSum{});
    used_ = 0;
    for (const VoxelSum& s : old) {
      if (s.key != 0) Add(s.key, s.x, s.y, s.z, s.count);
    }
  }
  std::vector<VoxelSum> slots_;
  std::size_t bits_ = 6, used_ = 0;
};

// The nearest point of one octree node to `e` (cloud coordinates), lowering *nearest2 (squared
// distance) when nearer. A node's points are in Morton order of its cube's cells (cloud/octree.h):
// the search descends the cells nearest first, a run split at the next level's cells by `runs`
// (the node's MortonLeafRuns; unused for a node too small to be sorted), and skips a cell whose
// cube (padded for float rounding) is no nearer than the best so far. Runs of at most 32 points, and the cells of the 16^3 grid, are scanned. The
// result is the minimum of the same d^2 over every point, as a scan of the node gives.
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
      const Eigen::Vector3d clo = lo + Eigen::Vector3d((k & 1) ? half : 0.0, (k & 2) ? half : 0.0, (k & 4) ? half : 0.0);
      const Eigen::Vector3d d = (clo.array() - pad - e.array()).max(e.array() - (clo.array() + half + pad)).max(0.0);
      order[m++] = {d.squaredNorm(), k};
    }
    for (int j = 1; j < m; ++j) {  // insertion sort of at most 8 (std::sort trips -Warray-bounds)
      for (int q = j; q > 0 && order[q] < order[q - 1]; --q) std::swap(order[q], order[q - 1]);
    }
    for (int j = 0; j < m; ++j) {
      if (order[j].first > *nearest2) break;
      const std::uint32_t k = order[j].second;
      const Eigen::Vector3d clo = lo + Eigen::Vector3d((k & 1) ? half : 0.0, (k & 2) ? half : 0.0, (k & 4) ? half : 0.0);
      self(self, bounds[k], bounds[k + 1], level + 1, 8 * cell + k, clo, half);
    }
  };
  descend(descend, n.first, n.first + n.count, 0, 0, Eigen::Vector3d(n.lo[0], n.lo[1], n.lo[2]), n.side);
}

}  // namespace

bool ObstacleOptions::Check(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(std::isfinite(radius) && radius > 0.0)) {
    return fail("obstacle radius must be positive and finite (scene units)");
  }
  if (!(std::isfinite(voxel) && voxel >= 0.0)) {
    return fail("obstacle voxel must be finite and >= 0 (0 = every point counts)");
  }
  return true;
}

// The scan's grid (raw counts, nearest point, and the cost when voxel = 0) and, when voxel > 0,
// the voxel centroids with their own grid (the cost). Heap-held so that the grids' pointers to
// The voxel sums of one octree node's points, by cell of its 4^3 grid (one list when the node
// is not sorted or its cells are less than four voxels across): bounds[k] .. bounds[k + 1] is
// cell k's run of points.
struct NodeVoxels {
  std::vector<std::uint64_t> bounds;
  std::vector<std::unique_ptr<const std::vector<VoxelSum>>> sums;  // null until computed
};

// `voxels` survive moves of the ObstacleField.
struct ObstacleField::Impl {
  const PointCloud* cloud = nullptr;  // the scan (not owned, must outlive the field)
  SpatialGrid raw;                    // over the scan
  PointCloud voxels;                  // voxel centroids (empty when voxel = 0)
  SpatialGrid voxel_grid;             // over `voxels`
  double voxel = 0.0;                 // voxel side used (options.voxel unless enlarged)
  const Octree* octree = nullptr;     // LOD mode: queries gather from the octree instead
  // LOD mode, voxelised: per node, the voxel sums of its own points by cell, computed when a
  // query first reaches the cell and kept (dropped all at once past kMaxCachedVoxels).
  std::mutex mutex;
  std::vector<std::unique_ptr<NodeVoxels>> node_voxels;
  std::size_t cached_voxels = 0;
  static constexpr std::size_t kMaxCachedVoxels = 20'000'000;
  // LOD mode: per sorted node, its MortonLeafRuns (16 KiB), computed when the nearest-point search
  // first reaches it and kept (dropped all at once past kMaxCachedRuns nodes).
  std::vector<std::unique_ptr<const std::vector<std::uint32_t>>> node_runs;
  std::size_t cached_runs = 0;
  static constexpr std::size_t kMaxCachedRuns = 4096;
};

ObstacleField::ObstacleField(const PointCloud& cloud, const ObstacleOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "ObstacleOptions");
  SpatialGridOptions grid_options;
  grid_options.radius = options.radius;
  impl_->cloud = &cloud;
  impl_->raw = SpatialGrid(cloud, grid_options);
  if (options.voxel > 0.0) {
    impl_->voxels = VoxelCentroids(cloud, impl_->raw, options.voxel, &impl_->voxel);
    impl_->voxel_grid = SpatialGrid(impl_->voxels, grid_options);
  }
}

ObstacleField::ObstacleField(const Octree& octree, const ObstacleOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "ObstacleOptions");
  impl_->octree = &octree;
  impl_->voxel = options.voxel;
}

ObstacleField::~ObstacleField() = default;
ObstacleField::ObstacleField(ObstacleField&&) noexcept = default;
ObstacleField& ObstacleField::operator=(ObstacleField&&) noexcept = default;

ObstacleCost ObstacleField::Evaluate(const Rigid3& cam_from_world) const {
  const Eigen::Matrix3d& R = cam_from_world.rotation;
  const Eigen::Vector3d eye = -R.transpose() * cam_from_world.translation;  // world
  AT_CHECK_MSG(eye.allFinite(), "ObstacleField::Evaluate: the camera pose is not finite");
  if (impl_->octree != nullptr) return EvaluateOctree(*impl_->octree, eye, R);
  const double r = options_.radius;
  const bool voxelised = options_.voxel > 0.0;
  const PointCloud& obstacles = voxelised ? impl_->voxels : *impl_->cloud;
  const SpatialGrid& grid = voxelised ? impl_->voxel_grid : impl_->raw;
  const Eigen::Vector3d eye_local = eye - obstacles.origin;
  const double d2_floor = (kMinDistance * r) * (kMinDistance * r);

  // Eq. 3 and its eye gradient sum_k (p_k - eye) / d_k^4 (top of the file).
  double cost = 0.0;
  Eigen::Vector3d grad_eye = Eigen::Vector3d::Zero();
  std::int64_t count = 0;
  double nearest2 = std::numeric_limits<double>::infinity();  // nearest obstacle, squared
  const Point* points = obstacles.points.data();
  grid.ForEachInRadius(eye, r, [&](std::uint32_t i, double d2) {
    const Point& p = points[i];
    const Eigen::Vector3d to_obstacle(p.x - eye_local.x(), p.y - eye_local.y(),
                                      p.z - eye_local.z());  // p_k - eye
    const double inv_d2 = 1.0 / std::max(d2, d2_floor);
    cost += 0.5 * inv_d2;
    grad_eye += to_obstacle * (inv_d2 * inv_d2);
    nearest2 = std::min(nearest2, d2);
    ++count;
  });

  ObstacleCost out;
  out.cost = cost;
  out.grad_eye_in_world = grad_eye;
  // dO/dv = R dO/d(eye) = sum cP_k / d_k^4 (the true derivative of Eq. 3, where Eq. 14 prints
  // 1/d_k^2: see the top); dO/dw = 0, the camera being a point (paper Sec. 2.2).
  out.grad6.head<3>() = R * grad_eye;
  out.voxels = count;
  out.points = voxelised ? static_cast<std::int64_t>(impl_->raw.CountInRadius(eye, r)) : count;
  // The nearest scan point. Raw: the nearest obstacle summed. Voxelised: a voxel's points lie
  // within voxel * sqrt(3) of its centroid, so the nearest point is no farther than the nearest
  // centroid plus that (a bound that keeps the search local); with no centroid within the
  // radius a point may still be (its centroid beyond it), so search the whole radius.
  if (!voxelised) {
    out.nearest = count > 0 ? std::sqrt(nearest2) : r;
  } else {
    const double bound = (std::sqrt(nearest2) + impl_->voxel * std::sqrt(3.0)) * (1.0 + 1e-9);
    const double search = count > 0 ? std::min(r, bound) : r;
    const auto nearest = impl_->raw.Nearest(eye, search);
    out.nearest = nearest ? nearest->distance : r;
  }
  return out;
}

double ObstacleField::Nearest(const Rigid3& cam_from_world) const {
  const Eigen::Matrix3d& R = cam_from_world.rotation;
  const Eigen::Vector3d eye = -R.transpose() * cam_from_world.translation;  // world
  AT_CHECK_MSG(eye.allFinite(), "ObstacleField::Nearest: the camera pose is not finite");
  if (impl_->octree != nullptr) return EvaluateOctree(*impl_->octree, eye, R, /*nearest_only=*/true).nearest;
  if (options_.voxel > 0.0) {  // the point nearest to the eye within the radius, as Evaluate finds it
    const auto nearest = impl_->raw.Nearest(eye, options_.radius);
    return nearest ? nearest->distance : options_.radius;
  }
  return Evaluate(cam_from_world).nearest;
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
      for (int k = 0; k < n.child_count(); ++k) stack.push_back(n.first_child + static_cast<std::uint32_t>(k));
    }
  }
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
        return static_cast<std::uint64_t>(std::max(0.0, std::floor((static_cast<double>(x) - lattice[a]) * inv_v))) &
               0x1fffff;
      };
      return ((cell(p.x, 0) << 42) | (cell(p.y, 1) << 21) | cell(p.z, 2)) + 1;
    };
    auto centre_distance2 = [&](std::uint64_t key) {
      const std::uint64_t k = key - 1;
      const double c[3] = {lattice[0] + (static_cast<double>(k >> 42) + 0.5) * v,
                           lattice[1] + (static_cast<double>((k >> 21) & 0x1fffff) + 0.5) * v,
                           lattice[2] + (static_cast<double>(k & 0x1fffff) + 0.5) * v};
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
      const double a0 = std::floor((e[axis] - keep - lattice[axis]) * inv_v), a1 = std::floor((e[axis] + keep - lattice[axis]) * inv_v);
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
        const Eigen::Vector3d lo = MortonCellCorner(n, cells == 64 ? 2 : 0, static_cast<std::uint32_t>(k));
        const double pad = 1e-5 * n.side;  // the sort's arithmetic may put a boundary point next door
        const Eigen::Vector3d cube_lo = lo.array() - pad, cube_hi = lo.array() + cell_side + pad;
        if ((cube_lo - e).cwiseMax(e - cube_hi).cwiseMax(0.0).squaredNorm() > reach2 * (1.0 + 1e-9)) continue;
        if (node->sums[k] == nullptr) {
          thread_local VoxelTable local;
          local.Reset((end - begin) / 4 + 16);
          for (std::uint64_t q = begin; q < end; ++q) {
            const Point& p = points[q];
            local.Add(key_of(p), p.x, p.y, p.z, 1);
          }
          auto built = std::make_unique<std::vector<VoxelSum>>();
          local.ForEach([&](const VoxelSum& s) { built->push_back(s); });
          std::sort(built->begin(), built->end(), [](const VoxelSum& a, const VoxelSum& b) { return a.key < b.key; });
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
        auto it = std::lower_bound(sums.begin(), sums.end(), (x0 << 42) + 1,
                                   [](const VoxelSum& s, std::uint64_t key) { return s.key < key; });
        for (; it != sums.end() && it->key <= end_key; ++it) {
          const std::uint64_t key = it->key - 1, y = (key >> 21) & 0x1fffff, z = key & 0x1fffff;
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
