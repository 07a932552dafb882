#pragma once

// The hierarchical control step of the paper (Sec. 2.2, Fig. 2-3), in the 5 operational DOF
// q = (tx, ty, tz, pan, tilt):
//   step 1, direction: stack the entropy Newton system and the obstacle row (Eq. 17, in 5 DOF
//           Eq. 22) and solve by SVD pseudo-inverse; the direction must decrease the objective of
//           the phase, else it is damped (Levenberg-Marquardt) or replaced by the gradient;
//   step 2, magnitude: scale the step, keeping its direction, so that the mean optical flow
//           between the current view and the view after the step (reprojection of the pixels'
//           3-D points, Fig. 3b) is C pixels: at most C while maximising (confined), exactly C
//           while minimising (regulated) (Eq. 18-20, 23);
//   safety: the eye never comes closer than a safety distance to any point, and never crosses a
//           surface between two steps (the step is shortened).

#include <Eigen/Core>
#include <limits>
#include <string>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/features/obstacle.h"
#include "autotour/render/frame.h"

namespace autotour::control {

struct ControllerOptions {
  // Step 2. Mean optical flow C, pixels per step (--flow); flow_off disables step 2 (the raw
  // step-1 step, bounded by max_step only), as the paper's comparison of Fig. 8.
  double flow = 3.0;
  bool flow_off = false;
  // Bounds of one step: translation (scene units; 0 = none, the flow bounds it; the explorer sets
  // 5 % of the scan's diagonal) and rotation (radians), after step 2.
  double max_step = 0.0;
  double max_turn = 0.1;
  // Step 1. Weight of the obstacle row in Eq. 17 (bits per unit of O), SVD relative threshold.
  double obstacle_weight = 1.0;
  // Shift an indefinite entropy Hessian (in the image-motion metric) until it is positive
  // definite before solving Eq. 17 (modified Newton).
  bool convexify = true;
  double svd_threshold = 1e-6;
  // Safety distance: the eye stays at least this far from every point (scene units).
  double safety_distance = 0.3;
  bool Check(std::string* why) const;
};

// What step 1 and step 2 did at one step (written to the metrics and the summary).
struct StepDiagnostics {
  bool damped = false;          // Levenberg-Marquardt damping was needed for a descent direction
  bool gradient_fallback = false;  // the gradient replaced the Newton direction
  bool flow_clamped = false;    // step 2 could not reach C (max_step/max_turn bound hit)
  bool safety_clamped = false;  // the step was shortened to keep the safety distance
  double lambda = 0.0;          // damping used
  double scale = 1.0;           // step-2 scale applied to the step-1 step
};

using Matrix5d = Eigen::Matrix<double, 5, 5>;

// The task of a phase: maximise the entropy (minimise -E) or minimise it.
enum class Objective { kMaximiseEntropy, kMinimiseEntropy };

// What one control step needs: the pose, the view rendered there and the task derivatives in
// 5 DOF (q order), of -E (as EntropyResult's grad5/hess5) and of the obstacle cost O.
struct StepInput {
  Pose5 pose;
  CameraFrame frame;
  Intrinsics intrinsics;
  const render::Frame* view = nullptr;  // depth for the optical flow of step 2
  Vector5d grad_neg_entropy = Vector5d::Zero();
  Matrix5d hess_neg_entropy = Matrix5d::Zero();
  double obstacle_cost = 0.0;
  Vector5d grad_obstacle = Vector5d::Zero();  // dO/dq = cJc^T dO/dxi
  double nearest_obstacle = 0.0;              // distance from the eye to the nearest point
  // The image-motion metric M = mean over pixels of (L_u cJc)^T (L_u cJc) (px^2 per unit q^2,
  // FlowMetric): the damping and the gradient fallback measure steps by the image motion they
  // cause, which makes them independent of the scene units and of the pan/tilt scale.
  Matrix5d flow_metric = Matrix5d::Identity();
  Objective objective = Objective::kMaximiseEntropy;
  // The box the eye must stay in (world frame). At a face of it the direction's component that
  // would leave the box is dropped before step 2 (an active-set projection: step 2 then scales a
  // motion that can really be made), and the step is clamped into the box.
  Eigen::Vector3d eye_min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d eye_max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
};

struct StepOutput {
  Pose5 next;                   // q_{k+1} = q_k + dq (Eq. 24), tilt clamped
  Vector5d direction = Vector5d::Zero();  // step 1's dq before scaling
  Vector5d delta = Vector5d::Zero();      // the dq applied
  double flow_mean = 0.0;       // mean optical flow of `delta`, pixels (reprojection)
  double step_length = 0.0;     // |delta eye|, scene units
  StepDiagnostics diagnostics;
};

// Mean optical flow (pixels) between the view rendered at cam_from_world (with its depth) and the
// view after moving to new_cam_from_world, by reprojecting every `stride`-th pixel's 3-D point
// (Fig. 3b); background pixels (depth +inf) move with the rotation only.
double MeanReprojectionFlow(const render::Frame& view, const Intrinsics& intrinsics,
                            const Rigid3& cam_from_world, const Rigid3& new_cam_from_world,
                            int stride = 2);

// M = mean over every `stride`-th pixel of (L_u J)^T (L_u J), L_u the pixel interaction matrix at
// its rendered depth (Eq. 9-10, background at infinity), J = cJc (Eq. 21).
Matrix5d FlowMetric(const render::Frame& view, const Intrinsics& intrinsics,
                    const Eigen::Matrix<double, 6, 5>& J_xi_q, int stride = 4);

// Step 1 (Eq. 17/22) with the descent safeguard: returns dq and fills the diagnostics.
Vector5d DirectionStep(const StepInput& in, const ControllerOptions& options, StepDiagnostics* diag);

// One whole control step: direction (step 1), magnitude (step 2), bounds and safety. The
// obstacle field (may be null: no safety check) answers the nearest-point queries along the step.
StepOutput ControlStep(const StepInput& in, const ControllerOptions& options,
                       const features::ObstacleField* obstacles);

}  // namespace autotour::control
