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
//   dynamics (beyond the paper, whose Eq. 24 applies every step as it comes): the step of 1 and 2
//           is the *target* velocity of a camera with second-order dynamics; its image speed and
//           its direction of motion (in the image-motion metric) change by a bounded amount per
//           step, so the camera never turns back from one frame to the next (CameraDynamics);
//   safety: the eye never comes closer than a safety distance to any point, and never crosses a
//           surface between two steps (the step is shortened); it brakes in time when the way
//           ahead is blocked within its stopping distance.

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/features/obstacle.h"
#include "autotour/render/frame.h"

namespace autotour::control {

struct ControllerOptions {
  // Step 2. Mean optical flow C, pixels per step (--flow); flow_off disables step 2 and the
  // camera dynamics (the raw step-1 step, bounded by max_step only), as the paper's comparison of
  // Fig. 8.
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
  // Camera dynamics (CameraDynamics; docs/control.md "Smooth motion"). Off: every step is the
  // target itself (the paper's Eq. 24).
  bool dynamics = true;
  // Largest change of the velocity from one step to the next, px/step^2, in the image-motion
  // metric M (|dq|_M = the RMS optical flow of a step): it bounds the change of speed and, at
  // speed sigma, the turn of the direction (asin(max_accel / sigma) a step).
  double max_accel = 0.4;
  // Fraction of the gap between the velocity and the target closed in one step (a first-order
  // filter of the step-1 direction, which is noisy from step to step), in (0, 1].
  double smoothing = 0.25;
  bool Check(std::string* why) const;
};

using Matrix5d = Eigen::Matrix<double, 5, 5>;

// The camera's second-order dynamics in the 5 operational DOF (a dolly or a drone: the control
// law's step is the velocity it is asked for, not the velocity it has). Velocities (dq per step)
// are measured in the image-motion metric M: |v|_M = sqrt(v^T M v) is the RMS optical flow of
// the step, px/step. One step from the velocity v and the filtered target w towards the target u
// (w is updated in place):
//   w  = w + smoothing (u - w)           a first-order low-pass of the noisy targets: steps that
//                                        disagree average out, a target flipping back and forth
//                                        (the camera at a maximum) averages to rest (confined);
//   confined:  v' = v + (w - v) min(1, max_accel / |w - v|_M)      (bounded acceleration)
//   regulated: |v'|_M = |v|_M + clamp(|u|_M - |v|_M, +-max_accel), the direction of v turned
//              towards w's by at most asin(max_accel / |v|_M)  (a constant visual speed whatever
//              the direction does, Sec. 3.4; the turn a bounded acceleration allows at speed).
// The image speed thus changes by at most max_accel a step, and the direction by at most
// asin(max_accel / |v|_M): at speed the camera turns in an arc and never reverses from one step
// to the next; it reverses only through rest. `metric` must be positive definite
// (DynamicsMetric).
Vector5d AdvanceVelocity(const Vector5d& velocity, Vector5d* filtered_target,
                         const Vector5d& target, const Matrix5d& metric,
                         const ControllerOptions& options, bool regulated = false);

// The metric the dynamics measure steps in: the image-motion metric M with a floor that makes a
// translation of `max_step` count at least 0.1 * flow pixels (where the view is nearly empty M
// barely sees translations, and a large translation must not pass for a slow one).
Matrix5d DynamicsMetric(const Matrix5d& flow_metric, double max_step, double flow);

// What step 1 and step 2 did at one step (written to the metrics and the summary).
struct StepDiagnostics {
  bool damped = false;             // Levenberg-Marquardt damping was needed for a descent direction
  bool gradient_fallback = false;  // the gradient replaced the Newton direction
  bool flow_clamped = false;       // step 2 could not reach C (max_step/max_turn bound hit)
  bool safety_clamped = false;     // the step was shortened to keep the safety distance
  bool braked = false;             // the way ahead is blocked within the stopping distance: slowed
  bool shifted = false;            // the entropy Hessian was shifted (modified Newton, convexify)
  bool escaping = false;           // inside the safety margin: an escape step (StepInput::escape)
  double lambda = 0.0;             // damping used (the Hessian shift mu when only shifted)
  double scale = 1.0;              // step-2 scale applied to the step-1 step
  double target_speed = 0.0;       // |target|_M of steps 1-2, px/step (before the dynamics)
  double target_flow = 0.0;        // mean optical flow of that target, px/step
};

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
  // The camera's velocity: the dq of the previous step (zero at the start). With
  // options.dynamics, steps 1-2 give the target and the velocity moves towards it
  // (AdvanceVelocity).
  Vector5d velocity = Vector5d::Zero();
  Vector5d filtered_target = Vector5d::Zero();  // the low-pass of the targets (AdvanceVelocity)
  // Maximisation: step 2 asks for at most flow_share * C (the explorer's confinement, in (0, 1]).
  double flow_share = 1.0;
  // When set, steps 1 and 2 are skipped and `target` is the velocity asked for (the explorer's
  // recovery turn), which then goes through the same dynamics, bounds and safety.
  bool target_override = false;
  Vector5d target = Vector5d::Zero();
  // When set, step 1 is skipped and `goal` (the whole move to a goal pose, dq) is its direction;
  // step 2 regulates it to `goal_flow` pixels (at most C) but never beyond the goal itself (the
  // goal is the step's natural length): the explorer's frontier-seeking leave phase. Goes
  // through the same dynamics (regulated), bounds and safety.
  bool to_goal = false;
  Vector5d goal = Vector5d::Zero();
  double goal_flow = 0.0;
  // Escaping dense geometry (the eye inside the safety margin): the target is taken as it is (no
  // dynamics: image-speed limits make no sense with points centimetres away), and the move may
  // go anywhere that stays at least `escape_floor` (half the nearest distance the eye had when it
  // entered the margin) from every point.
  bool escape = false;
  double escape_floor = 0.0;
  // The box the eye must stay in (world frame). At a face of it the direction's component that
  // would leave the box is dropped before step 2 (an active-set projection: step 2 then scales a
  // motion that can really be made), and the step is clamped into the box.
  Eigen::Vector3d eye_min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d eye_max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  // A band of heights the eye must stay in (eye . frame.up in [band_lo, band_hi]; the walk style:
  // a band above the floor): handled as the box is, the component leaving it dropped at its faces
  // and the step clamped into it (an eye outside it may come in, never goes farther out).
  double band_lo = -std::numeric_limits<double>::infinity();
  double band_hi = std::numeric_limits<double>::infinity();
};

struct StepOutput {
  Pose5 next;                                   // q_{k+1} = q_k + dq (Eq. 24), tilt clamped
  Vector5d direction = Vector5d::Zero();        // step 1's dq before scaling
  Vector5d target = Vector5d::Zero();           // steps 1-2's dq: the velocity asked for
  Vector5d filtered_target = Vector5d::Zero();  // its low-pass after this step (AdvanceVelocity)
  Vector5d delta = Vector5d::Zero();            // the dq applied (the camera's new velocity)
  double flow_mean = 0.0;  // mean optical flow of `delta`, pixels (reprojection)
  // Mean optical flow of `target`, pixels: how fast the control law asks the camera to move (the
  // explorer's convergence test reads it: with the dynamics the camera's own speed lags behind).
  double target_flow = 0.0;
  double step_length = 0.0;  // |delta eye|, scene units
  StepDiagnostics diagnostics;
};

// Mean optical flow (pixels) between the view rendered at cam_from_world (with its depth) and the
// view after moving to new_cam_from_world, by reprojecting every `stride`-th pixel's 3-D point
// (Fig. 3b); background pixels (depth +inf) move with the rotation only.
double MeanReprojectionFlow(const render::Frame& view, const Intrinsics& intrinsics,
                            const Rigid3& cam_from_world, const Rigid3& new_cam_from_world,
                            int stride = 2);

// The optical flow field of the same move: for every `stride`-th pixel (row-major over the
// sampled grid) the displacement (du, dv) to its reprojection, or NaN where none is defined.
void ReprojectionFlowField(const render::Frame& view, const Intrinsics& intrinsics,
                           const Rigid3& cam_from_world, const Rigid3& new_cam_from_world,
                           int stride, std::vector<Eigen::Vector2f>* field);

// The cosine of two flow fields of the same pixel grid: sum a.b / sqrt(sum |a|^2 sum |b|^2) over
// the pixels defined in both (NaN when either field is zero there): 1 when the image keeps moving
// the same way, -1 when it moves back.
double FlowFieldCosine(const std::vector<Eigen::Vector2f>& a,
                       const std::vector<Eigen::Vector2f>& b);

// M = mean over every `stride`-th pixel of (L_u J)^T (L_u J), L_u the pixel interaction matrix at
// its rendered depth (Eq. 9-10, background at infinity), J = cJc (Eq. 21).
Matrix5d FlowMetric(const render::Frame& view, const Intrinsics& intrinsics,
                    const Eigen::Matrix<double, 6, 5>& J_xi_q, int stride = 4);

// The largest fraction of the eye's straight move from `from` to `to` (the view of `pose`) along
// which every scan point stays at least `required` away (never crossing a surface): the segment
// sampled every half `required` (at least every 0.5 mm). The safety check of ControlStep and the
// frontier search's reachability test.
double FreeFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to, const Pose5& pose,
                    const CameraFrame& frame, double required,
                    const features::ObstacleField& obstacles);

// Step 1 (Eq. 17/22) with the descent safeguard: returns dq and fills the diagnostics.
Vector5d DirectionStep(const StepInput& in, const ControllerOptions& options,
                       StepDiagnostics* diag);

// One whole control step: direction (step 1), magnitude (step 2), the camera dynamics (towards
// that target from in.velocity), bounds and safety. The
// obstacle field (may be null: no safety check) answers the nearest-point queries along the step.
StepOutput ControlStep(const StepInput& in, const ControllerOptions& options,
                       const features::ObstacleField* obstacles);

}  // namespace autotour::control
