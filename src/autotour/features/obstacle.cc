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
#include <optional>
#include <span>
#include <vector>

#include "autotour/cloud/spatial_grid.h"
#include "autotour/core/error.h"
#include "autotour/features/obstacle_internal.h"

namespace autotour::features {
namespace {

using obstacle_internal::kMinDistance;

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
  if (impl_->octree != nullptr)
    return EvaluateOctree(*impl_->octree, eye, R, /*nearest_only=*/true).nearest;
  if (options_.voxel >
      0.0) {  // the point nearest to the eye within the radius, as Evaluate finds it
    const auto nearest = impl_->raw.Nearest(eye, options_.radius);
    return nearest ? nearest->distance : options_.radius;
  }
  return Evaluate(cam_from_world).nearest;
}

}  // namespace autotour::features
