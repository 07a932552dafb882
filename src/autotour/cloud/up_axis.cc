#include "autotour/cloud/up_axis.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "autotour/cloud/spatial_grid.h"
#include "autotour/core/error.h"

namespace autotour {

bool UpOptions::Check(std::string* why) const {
  auto fail = [&](const char* what) {
    if (why) *why = what;
    return false;
  };
  if (samples < 100) return fail("up.samples must be at least 100");
  if (!(radius >= 0.0) || !std::isfinite(radius)) return fail("up.radius must be >= 0 (0: auto)");
  if (min_neighbours < 3) return fail("up.min_neighbours must be at least 3");
  if (!(planarity > 0.0 && planarity < 1.0 / 3.0)) return fail("up.planarity must be in (0, 1/3)");
  if (!(mode_angle_deg > 0.0 && mode_angle_deg < 45.0)) {
    return fail("up.mode_angle_deg must be in (0, 45)");
  }
  if (max_modes < 1) return fail("up.max_modes must be at least 1");
  if (!(snap_deg >= 0.0 && snap_deg < 45.0)) return fail("up.snap_deg must be in [0, 45)");
  if (!(depth_view_half_angle_deg > 0.0 && depth_view_half_angle_deg < 90.0)) {
    return fail("up.depth_view_half_angle_deg must be in (0, 90)");
  }
  return true;
}

namespace {

struct Patch {
  Eigen::Vector3d normal;  // unit, sign arbitrary
  Eigen::Vector3d at;      // the sample's position, local frame
};

// Directions spread evenly over the half sphere z >= 0 (a Fibonacci lattice): the candidates of
// the mode search (an axial mode is found among them, then refined).
std::vector<Eigen::Vector3d> HalfSphere(int n) {
  std::vector<Eigen::Vector3d> d;
  d.reserve(static_cast<std::size_t>(n));
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = (i + 0.5) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return d;
}

}  // namespace

UpEstimate EstimateUp(const PointCloud& cloud, const UpOptions& options) {
  std::string why;
  AT_CHECK(options.Check(&why));
  UpEstimate out;
  const std::size_t n = cloud.size();
  if (n < 100) return out;
  const BoundingBox box = ComputeBoundingBox(cloud);
  const double diagonal = box.Extent().norm();
  const double radius = options.radius > 0 ? options.radius : 0.01 * diagonal;
  if (!(radius > 0)) return out;
  SpatialGridOptions grid_options;
  grid_options.radius = radius;
  const SpatialGrid grid(cloud, grid_options);

  // 0. A single depth image in its camera's frame (a Kinect's PCD, z forward, y down): every
  // point ahead of the origin, within a cone a depth camera's field of view fits in.
  {
    std::size_t ahead = 0, finite = 0;
    const double tan_half = std::tan(options.depth_view_half_angle_deg * std::numbers::pi / 180.0);
    for (const Point& p : cloud.points) {
      const Eigen::Vector3d w = cloud.origin + Eigen::Vector3d(p.x, p.y, p.z);
      if (!w.allFinite()) continue;
      ++finite;
      ahead += w.z() > 0 && std::hypot(w.x(), w.y()) <= tan_half * w.z();
    }
    out.depth_view = finite > 0 && ahead >= 0.999 * static_cast<double>(finite);
  }

  // 1. Plane fits at samples drawn uniformly among the points.
  std::mt19937_64 rng(options.seed);
  std::vector<Patch> patches;
  std::vector<std::uint32_t> near;
  for (int s = 0; s < options.samples; ++s) {
    const std::size_t i = static_cast<std::size_t>(rng() % n);
    const Point& p = cloud.points[i];
    const Eigen::Vector3d at(p.x, p.y, p.z);
    if (!at.allFinite()) continue;
    if (grid.RadiusSearch(cloud.origin + at, radius, &near) <
        static_cast<std::size_t>(options.min_neighbours)) {
      continue;
    }
    ++out.samples;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::uint32_t k : near) {
      const Point& q = cloud.points[k];
      mean += Eigen::Vector3d(q.x, q.y, q.z);
    }
    mean /= static_cast<double>(near.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::uint32_t k : near) {
      const Point& q = cloud.points[k];
      const Eigen::Vector3d d = Eigen::Vector3d(q.x, q.y, q.z) - mean;
      cov.noalias() += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const double trace = eig.eigenvalues().sum();
    if (!(trace > 0) || eig.eigenvalues()[0] > options.planarity * trace) continue;
    patches.push_back({eig.eigenvectors().col(0).normalized(), at});
  }
  out.planar = static_cast<int>(patches.size());
  if (patches.size() < 50) {
    if (out.depth_view) {
      out.found = true;
      out.method = "depth view";
      out.up = -Eigen::Vector3d::UnitY();
    }
    return out;
  }

  // 2. Axial modes of the normals, strongest first; each mode's patches are removed before the
  // next search.
  const double cos_mode = std::cos(options.mode_angle_deg * std::numbers::pi / 180.0);
  const std::vector<Eigen::Vector3d> candidates = HalfSphere(4000);
  std::vector<bool> used(patches.size(), false);
  for (int m = 0; m < options.max_modes; ++m) {
    auto support = [&](const Eigen::Vector3d& d) {
      int c = 0;
      for (std::size_t i = 0; i < patches.size(); ++i) {
        c += !used[i] && std::abs(patches[i].normal.dot(d)) >= cos_mode;
      }
      return c;
    };
    Eigen::Vector3d best = candidates[0];
    int best_count = -1;
    for (const Eigen::Vector3d& d : candidates) {
      const int c = support(d);
      if (c > best_count) {
        best_count = c;
        best = d;
      }
    }
    // Refined: the principal axis of the supporting normals (sign-free), three times.
    for (int it = 0; it < 3; ++it) {
      Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
      for (std::size_t i = 0; i < patches.size(); ++i) {
        if (!used[i] && std::abs(patches[i].normal.dot(best)) >= cos_mode) {
          s.noalias() += patches[i].normal * patches[i].normal.transpose();
        }
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
      best = eig.eigenvectors().col(2).normalized();
    }
    std::vector<double> heights;
    for (std::size_t i = 0; i < patches.size(); ++i) {
      if (!used[i] && std::abs(patches[i].normal.dot(best)) >= cos_mode) {
        used[i] = true;
        heights.push_back(patches[i].at.dot(best));
      }
    }
    const double fraction = static_cast<double>(heights.size()) / patches.size();
    if (fraction < 0.03) break;
    UpMode mode;
    mode.axis = best;
    mode.support = fraction;
    double lo = 1e300, hi = -1e300;
    for (const Point& p : cloud.points) {
      const double h = Eigen::Vector3d(p.x, p.y, p.z).dot(best);
      if (!std::isfinite(h)) continue;
      lo = std::min(lo, h);
      hi = std::max(hi, h);
    }
    mode.extent = hi - lo;
    std::vector<int> bins(static_cast<std::size_t>(mode.extent / radius) + 1, 0);
    for (double h : heights) {
      mode.low_plane += h <= lo + 0.1 * mode.extent;
      mode.high_plane += h >= hi - 0.1 * mode.extent;
      ++bins[std::min(bins.size() - 1, static_cast<std::size_t>((h - lo) / radius))];
    }
    mode.low_plane /= heights.size();
    mode.high_plane /= heights.size();
    // The planes between the ends (table tops, seats, counters, shelves, steps): where they
    // gather, relative to mid-height, says where the floor is when the ends do not.
    std::vector<double> interior;
    for (double h : heights) {
      if (h > lo + 0.1 * mode.extent && h < hi - 0.1 * mode.extent) interior.push_back(h);
    }
    if (interior.size() >= std::max<std::size_t>(10, heights.size() / 100)) {
      std::nth_element(interior.begin(), interior.begin() + interior.size() / 2, interior.end());
      mode.interior = (interior[interior.size() / 2] - lo) / mode.extent;
    }
    for (int b : bins) mode.levels += b >= 0.02 * heights.size();
    // The floor: the end of the axis where the mode's planes gather (a ceiling may be missing,
    // walls come in pairs); up points away from it.
    // When neither end holds twice the other's planes (a closed room: floor and ceiling), the
    // floor is on the side of the planes between them (furniture stands on it).
    // Neither end nor the planes between them deciding (a bare closed box), the +Z convention's
    // sign.
    bool flip;
    if (mode.low_plane >= 2 * mode.high_plane && mode.low_plane > 0) {
      flip = false;
    } else if (mode.high_plane >= 2 * mode.low_plane && mode.high_plane > 0) {
      flip = true;
    } else if (mode.interior >= 0) {
      flip = mode.interior > 0.5;
    } else {
      flip = mode.axis.z() < 0;
    }
    if (flip) {
      mode.axis = -mode.axis;
      std::swap(mode.low_plane, mode.high_plane);
      if (mode.interior >= 0) mode.interior = 1.0 - mode.interior;
    }
    const double ends = mode.low_plane + mode.high_plane;
    const double one_sided = ends > 0 ? mode.low_plane / ends : 0.0;
    // Floor-ness: a strong mode whose planes gather at one end only, and the +Z convention of
    // most scan formats and tools as a prior (it breaks the tie of a long nave's walls).
    mode.score = mode.support * mode.low_plane * one_sided * (1.0 + 0.25 * std::abs(mode.axis.z()));
    out.modes.push_back(mode);
  }
  std::stable_sort(out.modes.begin(), out.modes.end(),
                   [](const UpMode& a, const UpMode& b) { return a.score > b.score; });
  if (out.depth_view) {
    // A single depth image in its camera's frame: the camera was held upright, its y axis points
    // down. The floor's mode refines that when there is one within 30 degrees.
    out.found = true;
    out.method = "depth view";
    out.up = -Eigen::Vector3d::UnitY();
    for (const UpMode& m : out.modes) {
      const double c = m.axis.dot(out.up);
      if (std::abs(c) > std::cos(30.0 * std::numbers::pi / 180.0)) {
        out.up = c > 0 ? m.axis : Eigen::Vector3d(-m.axis);
        break;
      }
    }
  } else if (!out.modes.empty() && out.modes[0].score > 0) {
    out.found = true;
    out.method = "planes";
    out.up = out.modes[0].axis;
    out.margin = out.modes.size() > 1 && out.modes[1].score > 0
                     ? out.modes[0].score / out.modes[1].score
                     : std::numeric_limits<double>::infinity();
  }
  // Most files whose up is a coordinate axis: an estimate this close to one is that axis (the
  // planes' scatter, not a real tilt).
  if (out.found) {
    Eigen::Index axis = 0;
    out.up.cwiseAbs().maxCoeff(&axis);
    if (std::abs(out.up[axis]) >= std::cos(options.snap_deg * std::numbers::pi / 180.0)) {
      const double sign = out.up[axis] > 0 ? 1.0 : -1.0;
      out.up = Eigen::Vector3d::Zero();
      out.up[axis] = sign;
      out.snapped = true;
    }
  }
  return out;
}

}  // namespace autotour
