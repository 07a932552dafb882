#pragma once

// The frontier search (issue 14, beyond the paper): where a tour should go next to see the part
// of the scan it has not seen yet. The paper alternates entropy maximisation with minimisation to
// leave a rich area, but a minimisation goes anywhere the view gets poorer, and over a long tour
// the alternation circles the same place. Here the leave half of the cycle has a destination: a
// viewpoint (eye and view direction) chosen among candidates in free space, reachable in a
// straight line that keeps the safety distance, and whose surroundings show the most surface the
// coverage map (features/coverage.h) has not marked seen.
//
// A candidate eye is scored by a cube map (six square views of 90 degrees, `face` pixels a side)
// rendered through the same renderer as the tour. Each face is an option: its gain g is the
// unseen voxels it shows within the reach (visible from there, counted once), the goal looks along
// their mean direction (tilt within +-max_tilt), and its cost is the steps the camera needs to
// get there at C px a step, T = focal (angle + distance / z) / C (the turn and the translation's
// image motion, 1/z the mean inverse depth around the eye), plus the steps of the maximisation
// that follows: score = g / (overhead_steps + T), unseen surface per step of the tour.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/features/coverage.h"
#include "autotour/features/obstacle.h"
#include "autotour/render/frame.h"

namespace autotour::control {

struct FrontierOptions {
  int candidates = 96;  // candidate eyes sampled per search
  double travel = 0.0;  // farthest goal from the eye, scene units; 0 = the coverage reach
  int face = 48;        // side of a cube-map face, pixels
  // A goal must show at least this fraction of the scan's surface voxels unseen (and at least 1
  // voxel); when no candidate does, the scan is explored from here (termination "explored").
  double min_gain = 0.002;
  double clearance = 2.0;      // a goal eye is at least this many safety distances from every point
  double max_tilt_deg = 75.0;  // the goal's view direction: at most this far above or below level
  int max_steps = 300;         // the longest leave phase heading for a goal (then maximisation)
  double overhead_steps = 100.0;  // steps a goal costs besides the way there (the maximisation)
  bool Check(std::string* why) const;
};

struct FrontierGoal {
  bool found = false;
  Pose5 pose;               // where to go and where to look
  std::int64_t gain = 0;    // distinct unseen voxels its cube-map face shows
  double distance = 0.0;    // from the eye the search started at, scene units
  double steps = 0.0;       // the way there, steps at C px a step (estimate)
  int free_candidates = 0;  // candidates in free space and reachable in a straight line
};

// Renders the view at cam_from_world with the given intrinsics (the explorer's renderer).
using ViewRenderer = std::function<void(const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                                        render::Frame* frame)>;

// The pose with eye `eye` looking along a direction, tilt within +-max_tilt (the inverse of
// AxesInWorld(q, frame).forward, pose5.h).
Pose5 LookingAlong(const Eigen::Vector3d& eye, const Eigen::Vector3d& direction,
                   const CameraFrame& frame, double max_tilt);

// Searches a goal from `from`. Candidates are drawn uniformly in the ball of radius `travel`
// around the eye, inside [box_lo, box_hi], by a generator seeded with `seed` (deterministic).
// `obstacles` may be null (no free-space or reachability test). `camera` and `flow` (C, px a
// step) are the tour's camera and step 2's. `place`, when set, moves a candidate eye where it may
// be or returns false to drop it (the walk style: to the middle of the band above its floor).
FrontierGoal FindFrontierGoal(const Pose5& from, const CameraFrame& frame,
                              const features::CoverageMap& map, const ViewRenderer& render,
                              const features::ObstacleField* obstacles, double safety_distance,
                              const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi,
                              const Intrinsics& camera, double flow, const FrontierOptions& options,
                              std::uint64_t seed,
                              const std::function<bool(Eigen::Vector3d*)>& place = nullptr);

}  // namespace autotour::control
