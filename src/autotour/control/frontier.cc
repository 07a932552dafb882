#include "autotour/control/frontier.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "autotour/control/controller.h"
#include "autotour/core/random.h"

namespace autotour::control {

bool FrontierOptions::Check(std::string* why) const {
  if (candidates < 1 || face < 4 || !(travel >= 0) || !(min_gain >= 0 && min_gain < 1) ||
      !(clearance >= 1) || !(max_tilt_deg > 0 && max_tilt_deg < 90) || max_steps < 1 ||
      !(overhead_steps >= 0)) {
    if (why != nullptr) {
      *why =
          "frontier: candidates must be >= 1, face >= 4, travel >= 0, min_gain in [0, 1), "
          "clearance >= 1, "
          "max_tilt_deg in (0, 90), max_steps >= 1, overhead_steps >= 0";
    }
    return false;
  }
  return true;
}

Pose5 LookingAlong(const Eigen::Vector3d& eye, const Eigen::Vector3d& d, const CameraFrame& frame,
                   double max_tilt) {
  Pose5 q;
  q.eye = eye;
  const double up = d.dot(frame.up);
  const Eigen::Vector3d h = d - up * frame.up;
  q.pan = std::atan2(h.dot(frame.l0), h.dot(frame.f0));
  q.tilt = std::clamp(std::atan2(up, h.norm()), -max_tilt, max_tilt);
  return ClampTilt(q);
}

FrontierGoal FindFrontierGoal(const Pose5& from, const CameraFrame& frame,
                              const features::CoverageMap& map, const ViewRenderer& render,
                              const features::ObstacleField* obstacles, double safety_distance,
                              const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi,
                              const Intrinsics& camera, double flow, const FrontierOptions& o,
                              std::uint64_t seed,
                              const std::function<bool(Eigen::Vector3d*)>& place) {
  FrontierGoal best;
  const features::SurfaceVoxels& voxels = map.voxels();
  const double travel = o.travel > 0 ? o.travel : voxels.reach();
  const std::int64_t min_gain = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(std::ceil(o.min_gain * static_cast<double>(voxels.size()))));
  const Intrinsics face = Intrinsics::FromFov(o.face, o.face, 90.0);
  const double max_tilt = o.max_tilt_deg * M_PI / 180.0;
  // Where the search starts may be closer than the safety distance (just out of an escape): the
  // way out never has to be clearer than the start.
  double start_nearest = safety_distance;
  if (obstacles != nullptr) start_nearest = obstacles->Nearest(CamFromWorld(from, frame));
  const double required = std::min(safety_distance, 0.999 * start_nearest);
  std::mt19937_64 rng(seed);
  render::Frame view;
  std::vector<std::int64_t> unseen;
  const Eigen::Vector3d looking = AxesInWorld(from, frame).forward;
  double inverse_depth = 0.0;  // the mean 1/z of the cube map at the eye (translation -> pixels)
  double best_score = 0.0;
  for (int c = 0; c < o.candidates; ++c) {
    // Candidate 0 is the eye itself (looking elsewhere from here may be the best next view).
    Eigen::Vector3d eye = from.eye;
    if (c > 0) {
      // Uniform in the ball and the box (rejection; a candidate the box rejects 32 times is the
      // last one drawn, clamped into the box).
      for (int attempt = 0; attempt < 32; ++attempt) {
        Eigen::Vector3d u;
        do {
          u = 2.0 * UniformUnitCube(&rng) - Eigen::Vector3d::Ones();
        } while (u.squaredNorm() > 1.0);
        eye = from.eye + travel * u;
        if ((eye.array() >= box_lo.array()).all() && (eye.array() <= box_hi.array()).all()) break;
      }
      eye = eye.cwiseMax(box_lo).cwiseMin(box_hi);
      if (place && !place(&eye)) continue;
      if (obstacles != nullptr) {
        Pose5 at;
        at.eye = eye;
        if (obstacles->Nearest(CamFromWorld(at, frame)) < o.clearance * safety_distance) continue;
        if (FreeFraction(from.eye, eye, from, frame, required, *obstacles) < 1.0) continue;
      }
    }
    ++best.free_candidates;
    const double distance = (eye - from.eye).norm();
    // The cube map: four level faces around the current pan, one up, one down. Each face is an
    // option: its gain g is the unseen voxels it shows (counted once), the goal looks along their
    // mean direction, its cost is the steps to get there at C px a step, T = D / C with
    // D = focal (angle + distance / z) px (the turn and the translation's image motion, 1/z the
    // mean inverse depth around the eye), plus the overhead of the maximisation that follows:
    // score = g / (overhead + T), the gain per step of the tour.
    for (int f = 0; f < 6; ++f) {
      Pose5 q;
      q.eye = eye;
      q.pan = from.pan + (f < 4 ? 0.5 * M_PI * f : 0.0);
      q.tilt = f < 4 ? 0.0 : (f == 4 ? 0.5 * M_PI : -0.5 * M_PI);
      q = ClampTilt(q);
      const Rigid3 cam_from_world = CamFromWorld(q, frame);
      render(cam_from_world, face, &view);
      if (c == 0) {
        for (std::size_t i = 0; i < view.depth.size(); ++i) {
          if (std::isfinite(view.depth[i]) && view.depth[i] > 0)
            inverse_depth += 1.0 / view.depth[i] / (6.0 * view.depth.size());
        }
      }
      unseen.clear();
      map.Unseen(view, face, cam_from_world, 1, &unseen);
      std::sort(unseen.begin(), unseen.end());
      unseen.erase(std::unique(unseen.begin(), unseen.end()), unseen.end());
      const auto gain = static_cast<std::int64_t>(unseen.size());
      if (gain < min_gain) continue;
      Eigen::Vector3d direction = Eigen::Vector3d::Zero();
      for (std::int64_t i : unseen)
        direction += (voxels.Center(static_cast<std::size_t>(i)) - eye).normalized();
      const Pose5 goal = LookingAlong(eye, direction, frame, max_tilt);
      const double angle =
          std::acos(std::clamp(AxesInWorld(goal, frame).forward.dot(looking), -1.0, 1.0));
      const double steps = camera.fx * (angle + distance * inverse_depth) / std::max(flow, 1e-9);
      const double score = static_cast<double>(gain) / (o.overhead_steps + steps);
      if (score <= best_score) continue;
      best_score = score;
      best.found = true;
      best.pose = goal;
      best.gain = gain;
      best.distance = distance;
      best.steps = steps;
    }
  }
  return best;
}

}  // namespace autotour::control
