#include "autotour/control/controller.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "autotour/core/error.h"

namespace autotour::control {

bool ControllerOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!flow_off && !(flow > 0)) return fail("flow must be > 0 pixels (or off)");
  if (!(max_step >= 0) || !(max_turn > 0)) return fail("max_step must be >= 0 and max_turn > 0");
  if (!(obstacle_weight >= 0)) return fail("obstacle_weight must be >= 0");
  if (!(svd_threshold > 0 && svd_threshold < 1)) return fail("svd_threshold must be in (0, 1)");
  if (!(safety_distance >= 0)) return fail("safety_distance must be >= 0");
  if (!(max_accel > 0)) return fail("max_accel must be > 0");
  if (!(smoothing > 0 && smoothing <= 1)) return fail("smoothing must be in (0, 1]");
  return true;
}

namespace {

// Pseudo-inverse solution x = -A^+ b by SVD, singular values below threshold * sigma_max dropped
// (ViSP's convention).
Eigen::VectorXd PseudoInverseSolve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                   double threshold) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sigma = svd.singularValues();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(A.cols());
  if (sigma.size() == 0 || !(sigma[0] > 0)) return x;
  const Eigen::VectorXd ub = svd.matrixU().transpose() * b;
  for (Eigen::Index i = 0; i < sigma.size(); ++i) {
    if (sigma[i] > threshold * sigma[0]) x += svd.matrixV().col(i) * (ub[i] / sigma[i]);
  }
  return -x;
}

// The image-motion metric, regularised so that it is invertible even where the view is empty
// (1e-6 of its trace on the diagonal).
Matrix5d RegularisedMetric(const Matrix5d& M) {
  const double floor = std::max(1e-6 * M.trace() / 5.0, 1e-12);
  return M + floor * Matrix5d::Identity();
}

}  // namespace

Matrix5d FlowMetric(const render::Frame& view, const Intrinsics& K,
                    const Eigen::Matrix<double, 6, 5>& J, int stride) {
  Matrix5d M = Matrix5d::Zero();
  std::int64_t n = 0;
  for (int v = 0; v < view.height; v += stride) {
    for (int u = 0; u < view.width; u += stride) {
      const float z = view.depth[static_cast<std::size_t>(v) * view.width + u];
      const Eigen::Matrix<double, 2, 5> LJ =
          InteractionMatrixUV(K, u, v,
                              std::isfinite(z) ? z : std::numeric_limits<double>::infinity()) *
          J;
      M.noalias() += LJ.transpose() * LJ;
      ++n;
    }
  }
  return n > 0 ? Matrix5d(M / static_cast<double>(n)) : Matrix5d::Identity();
}

double MeanReprojectionFlow(const render::Frame& view, const Intrinsics& K,
                            const Rigid3& cam_from_world, const Rigid3& new_cam_from_world,
                            int stride) {
  // new_cam_from_old = new_cam_from_world * world_from_old_cam.
  const Rigid3 new_from_old = new_cam_from_world * cam_from_world.Inverse();
  const Eigen::Matrix3d& R = new_from_old.rotation;
  const Eigen::Vector3d& t = new_from_old.translation;
  double sum = 0;
  std::int64_t n = 0;
  for (int v = 0; v < view.height; v += stride) {
    for (int u = 0; u < view.width; u += stride) {
      const float z = view.depth[static_cast<std::size_t>(v) * view.width + u];
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      // A point at depth z (or at infinity: direction only) seen from the new camera.
      const Eigen::Vector3d p =
          std::isfinite(z) ? Eigen::Vector3d(R * (ray * z) + t) : Eigen::Vector3d(R * ray);
      if (!(p.z() > 1e-9)) continue;  // behind the new camera: no flow defined
      const double du = K.fx * p.x() / p.z() + K.cx - u, dv = K.fy * p.y() / p.z() + K.cy - v;
      sum += std::sqrt(du * du + dv * dv);
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

void ReprojectionFlowField(const render::Frame& view, const Intrinsics& K,
                           const Rigid3& cam_from_world, const Rigid3& new_cam_from_world,
                           int stride, std::vector<Eigen::Vector2f>* field) {
  const Rigid3 new_from_old = new_cam_from_world * cam_from_world.Inverse();
  const Eigen::Matrix3d& R = new_from_old.rotation;
  const Eigen::Vector3d& t = new_from_old.translation;
  field->clear();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < view.height; v += stride) {
    for (int u = 0; u < view.width; u += stride) {
      const float z = view.depth[static_cast<std::size_t>(v) * view.width + u];
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d p =
          std::isfinite(z) ? Eigen::Vector3d(R * (ray * z) + t) : Eigen::Vector3d(R * ray);
      if (!(p.z() > 1e-9)) {
        field->emplace_back(nan, nan);
        continue;
      }
      field->emplace_back(static_cast<float>(K.fx * p.x() / p.z() + K.cx - u),
                          static_cast<float>(K.fy * p.y() / p.z() + K.cy - v));
    }
  }
}

double FlowFieldCosine(const std::vector<Eigen::Vector2f>& a,
                       const std::vector<Eigen::Vector2f>& b) {
  double ab = 0, aa = 0, bb = 0;
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!a[i].allFinite() || !b[i].allFinite()) continue;
    ab += static_cast<double>(a[i].dot(b[i]));
    aa += static_cast<double>(a[i].squaredNorm());
    bb += static_cast<double>(b[i].squaredNorm());
  }
  if (!(aa > 0) || !(bb > 0)) return std::numeric_limits<double>::quiet_NaN();
  return std::clamp(ab / std::sqrt(aa * bb), -1.0, 1.0);
}

Matrix5d DynamicsMetric(const Matrix5d& flow_metric, double max_step, double flow) {
  Matrix5d M = RegularisedMetric(flow_metric);
  if (max_step > 0 && flow > 0) {
    // |dt| = max_step must weigh at least (0.1 flow)^2 px^2.
    const double floor = (0.1 * flow / max_step) * (0.1 * flow / max_step);
    for (int i = 0; i < 3; ++i) M(i, i) += floor;
  }
  return M;
}

Vector5d AdvanceVelocity(const Vector5d& v, Vector5d* filtered, const Vector5d& u,
                         const Matrix5d& M, const ControllerOptions& o, bool regulated) {
  auto norm = [&](const Vector5d& x) { return std::sqrt(std::max(x.dot(M * x), 0.0)); };
  // The filtered target: a first-order low-pass of the control law's steps, which are noisy from
  // step to step (render noise, LOD changes); steps that disagree average out, and a target that
  // flips back and forth (the camera at a maximum) averages to rest.
  *filtered += o.smoothing * (u - *filtered);
  if (!regulated) {
    // Confined (maximisation): the velocity follows the filtered target with bounded acceleration
    // (|v' - v|_M <= max_accel): targets that disagree slow the camera down.
    Vector5d change = *filtered - v;
    const double c = norm(change);
    if (c > o.max_accel) change *= o.max_accel / c;
    const Vector5d next = v + change;
    // A velocity that would reverse stops at rest for a step first (stop, then go back: never
    // two successive moves in opposite directions).
    return next.dot(M * v) < 0.0 ? Vector5d::Zero() : next;
  }
  // Regulated (minimisation: a constant visual speed, Sec. 3.4): the speed goes to the target's
  // own, |u|_M, by at most max_accel a step; the direction turns towards the filtered target's
  // by at most asin(max_accel / speed) a step (the turn a bounded acceleration allows at speed).
  constexpr double kRest = 1e-9;  // px/step
  const double sigma = norm(v), target_speed = norm(u), filtered_speed = norm(*filtered);
  const double speed =
      std::max(0.0, sigma + std::clamp(target_speed - sigma, -o.max_accel, o.max_accel));
  if (!(filtered_speed > kRest))
    return sigma > kRest ? Vector5d(v * (speed / sigma)) : Vector5d::Zero();
  const Vector5d e_star = *filtered / filtered_speed;
  if (!(sigma > kRest)) return speed * e_star;  // from rest: the filtered direction
  const Vector5d e = v / sigma;
  const double cos_theta = std::clamp(e.dot(M * e_star), -1.0, 1.0);
  const double theta = std::acos(cos_theta);
  const double max_turn = sigma > o.max_accel ? std::asin(o.max_accel / sigma) : 0.5 * M_PI;
  Vector5d heading = e;
  const Vector5d w = e_star - cos_theta * e;
  const double w_norm = norm(w);
  if (theta > 0 && w_norm > 1e-12) {
    const double phi = std::min(theta, max_turn);
    heading = std::cos(phi) * e + std::sin(phi) * (w / w_norm);
  }
  // As above: a reversal stops at rest for a step first.
  if (heading.dot(M * e) < 0.0) return Vector5d::Zero();
  return speed * heading;
}

Vector5d DirectionStep(const StepInput& in, const ControllerOptions& o, StepDiagnostics* diag) {
  // The objective f of the phase: -E (maximise E) or +E (minimise E).
  const double s = in.objective == Objective::kMaximiseEntropy ? 1.0 : -1.0;
  const Vector5d g = s * in.grad_neg_entropy;
  Matrix5d H = s * in.hess_neg_entropy;
  double shift = 0.0;
  if (o.convexify) {
    // Modified Newton: where the Hessian of the phase objective is not positive definite (far
    // from an optimum), the plain Newton step heads for a saddle point or a maximum of the local
    // model. Shift it, in the image-motion metric M, until its smallest generalised eigenvalue is
    // a fraction of its largest: H + mu M (a Levenberg-Marquardt shift chosen from the spectrum).
    const Matrix5d M = RegularisedMetric(in.flow_metric);
    const Eigen::GeneralizedSelfAdjointEigenSolver<Matrix5d> eig(0.5 * (H + H.transpose()), M);
    if (eig.info() == Eigen::Success) {
      const double lo = eig.eigenvalues()[0], hi = eig.eigenvalues()[4];
      const double floor = 0.1 * std::max(std::abs(hi), std::abs(lo));
      if (lo < floor) {
        shift = floor - lo;
        H += shift * M;
      }
    }
  }
  const double w = o.obstacle_weight;
  // Eq. 17 in 5 DOF (Eq. 22): the entropy Newton system H dq = -g stacked with the obstacle
  // row grad_O dq = -O (the first-order Taylor expansion of O, Eq. 13, driven to zero).
  Eigen::MatrixXd A(6, 5);
  Eigen::VectorXd b(6);
  A.topRows<5>() = H;
  A.row(5) = w * in.grad_obstacle.transpose();
  b.head<5>() = g;
  b[5] = w * in.obstacle_cost;
  // The merit the step must decrease: f + w O (its directional derivative along dq).
  const Vector5d merit_grad = g + w * in.grad_obstacle;
  auto descends = [&](const Vector5d& dq) { return merit_grad.dot(dq) < 0.0; };
  Vector5d dq = PseudoInverseSolve(A, b, o.svd_threshold);
  // A shifted Hessian keeps a natural length: the step is the minimiser of the shifted (convex)
  // model, which shortens near the optimum, so step 2 confines it in maximisation as a plain
  // Newton step (the camera settles at a maximum instead of oscillating across it at C).
  diag->shifted = shift > 0.0;
  diag->damped = false;
  diag->gradient_fallback = false;
  diag->lambda = shift;
  if (merit_grad.squaredNorm() == 0.0) return Vector5d::Zero();  // at a stationary point
  if (descends(dq) && dq.allFinite()) return dq;
  // Far from an optimum H is indefinite and the Newton direction can point uphill: damp
  // (Levenberg-Marquardt on the stacked system, [A; sqrt(lambda) D] dq = -[b; 0]).
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const double sigma_max = std::max(svd.singularValues()[0], 1e-12);
  const Matrix5d metric = RegularisedMetric(in.flow_metric);
  const Eigen::LLT<Matrix5d> metric_llt(metric);
  const Matrix5d metric_root = metric_llt.matrixU();  // metric = U^T U
  for (double lambda = 1e-3 * sigma_max * sigma_max; lambda < 1e6 * sigma_max * sigma_max;
       lambda *= 10) {
    Eigen::MatrixXd Ad(11, 5);
    Eigen::VectorXd bd = Eigen::VectorXd::Zero(11);
    Ad.topRows<6>() = A;
    Ad.bottomRows<5>() = std::sqrt(lambda) * metric_root;
    bd.head<6>() = b;
    const Vector5d damped = PseudoInverseSolve(Ad, bd, o.svd_threshold);
    if (descends(damped) && damped.allFinite()) {
      diag->damped = true;
      diag->lambda = lambda;
      return damped;
    }
  }
  // Fallback: steepest descent of the merit in the image-motion metric (length set by step 2).
  diag->gradient_fallback = true;
  return -metric_llt.solve(merit_grad);
}

namespace {

Pose5 Apply(const Pose5& q, const Vector5d& dq) { return ClampTilt(q + dq); }

// The largest fraction of the eye's move from `from` to `to` that keeps the safety distance all
// along (never crossing a surface): samples the segment at steps below the safety distance.
double SafeFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to, const Pose5& pose,
                    const CameraFrame& frame, double start_nearest, const ControllerOptions& o,
                    const features::ObstacleField& obstacles, double escape_floor = -1.0) {
  if (to == from) return 1.0;
  const double radius = obstacles.options().radius;
  // Never require more than the start had (a start inside the safety margin may move away); an
  // escape step (escape_floor >= 0) only never comes closer than the floor.
  double required = std::min({o.safety_distance, 0.999 * start_nearest, radius});
  if (escape_floor >= 0.0) required = std::min(required, escape_floor);
  return FreeFraction(from, to, pose, frame, required, obstacles);
}

}  // namespace

double FreeFraction(const Eigen::Vector3d& from, const Eigen::Vector3d& to, const Pose5& pose,
                    const CameraFrame& frame, double required,
                    const features::ObstacleField& obstacles) {
  const double length = (to - from).norm();
  if (length == 0.0) return 1.0;
  const double probe = std::max(1e-6, 0.5 * std::max(required, 1e-3));
  const int samples = std::max(1, static_cast<int>(std::ceil(length / probe)));
  Pose5 at = pose;
  for (int i = 1; i <= samples; ++i) {
    const double f = static_cast<double>(i) / samples;
    at.eye = from + f * (to - from);
    // The nearest scan point (the radius when none is within it) is all this check needs.
    const double nearest = obstacles.Nearest(CamFromWorld(at, frame));
    if (nearest < required) return static_cast<double>(i - 1) / samples;
  }
  return 1.0;
}

StepOutput ControlStep(const StepInput& in, const ControllerOptions& o,
                       const features::ObstacleField* obstacles) {
  AT_CHECK(in.view != nullptr);
  StepOutput out;
  out.direction = in.target_override ? in.target
                  : in.to_goal       ? in.goal
                                     : DirectionStep(in, o, &out.diagnostics);
  // At a face of the box a motion that would leave it cannot be made.
  const double height = in.pose.eye.dot(in.frame.up);
  auto project_on_box = [&](Vector5d* dq) {
    for (int i = 0; i < 3; ++i) {
      if ((in.pose.eye[i] <= in.eye_min[i] && (*dq)[i] < 0) ||
          (in.pose.eye[i] >= in.eye_max[i] && (*dq)[i] > 0)) {
        (*dq)[i] = 0.0;
      }
    }
    const double climb = dq->head<3>().dot(in.frame.up);
    if ((height <= in.band_lo && climb < 0) || (height >= in.band_hi && climb > 0)) {
      dq->head<3>() -= climb * in.frame.up;
    }
  };
  project_on_box(&out.direction);
  const Rigid3 cam_now = CamFromWorld(in.pose, in.frame);
  auto flow_of = [&](const Vector5d& dq) {
    return MeanReprojectionFlow(*in.view, in.intrinsics, cam_now,
                                CamFromWorld(Apply(in.pose, dq), in.frame));
  };
  // Step 2 (Eq. 18-20, 23): keep the direction, set the magnitude from the mean optical flow.
  double scale = 1.0;
  const Vector5d d = out.direction;
  if (!o.flow_off && !in.target_override && d.squaredNorm() > 0) {
    // Probe with a small step to stay in the linear range, then correct once for nonlinearity.
    // A probe step of about 0.1 px of predicted image motion (d^T M d = mean squared flow).
    const double predicted = std::sqrt(std::max(d.dot(in.flow_metric * d), 1e-30));
    const double probe = 0.1 / predicted;
    const double f_probe = flow_of(probe * d);
    if (f_probe > 0) {
      double s = probe * o.flow / f_probe;
      const double f1 = flow_of(s * d);
      if (f1 > 0) s *= o.flow / f1;
      // Minimisation: regulated, the flow is C. Maximisation: confined, at most C (the Newton
      // step, plain or shifted, shortens near the optimum: the camera slows down in rich areas).
      // A damped or gradient direction has no natural length: it is regulated.
      const bool newton = !out.diagnostics.damped && !out.diagnostics.gradient_fallback;
      if (in.to_goal) {
        // Towards a goal: goal_flow pixels (the explorer brakes in time by lowering it), never
        // past the goal.
        scale = std::min(1.0, s * std::clamp(in.goal_flow / o.flow, 0.0, 1.0));
      } else if (in.objective == Objective::kMaximiseEntropy) {
        s *= std::clamp(in.flow_share, 0.0, 1.0);
        scale = newton ? std::min(1.0, s) : s;
      } else {
        scale = s;
      }
    }
  }
  // Bounds of one step.
  auto bound_step = [&](Vector5d* dq) {
    const double t = dq->head<3>().norm(), r = dq->tail<2>().norm();
    const double bound = std::min(o.max_step > 0 && t > o.max_step ? o.max_step / t : 1.0,
                                  r > o.max_turn ? o.max_turn / r : 1.0);
    if (bound < 1.0) {
      *dq *= bound;
      out.diagnostics.flow_clamped = true;
    }
  };
  Vector5d target = scale * d;
  bound_step(&target);
  out.target = target;
  out.target_flow = target.squaredNorm() > 0 ? flow_of(target) : 0.0;
  out.diagnostics.target_flow = out.target_flow;
  // The camera's dynamics: the target is the velocity asked for; the velocity moves towards it
  // with bounded acceleration and turning (AdvanceVelocity).
  const Matrix5d metric = DynamicsMetric(in.flow_metric, o.max_step, o.flow_off ? 3.0 : o.flow);
  out.diagnostics.target_speed = std::sqrt(std::max(target.dot(metric * target), 0.0));
  Vector5d delta = target;
  out.diagnostics.escaping = in.escape;
  if (o.dynamics && !o.flow_off && !in.escape) {
    const bool regulated =
        in.objective == Objective::kMinimiseEntropy || in.target_override || in.to_goal;
    out.filtered_target = in.filtered_target;
    delta = AdvanceVelocity(in.velocity, &out.filtered_target, target, metric, o, regulated);
    if (regulated && !in.target_override && delta.squaredNorm() > 0 && out.target_flow > 0) {
      // Step 2 on the dynamics' direction: its mean optical flow is the target's (C, or less
      // where a bound clamps it), reached from the last step's flow by at most max_accel a step.
      const double last_flow = in.velocity.squaredNorm() > 0 ? flow_of(in.velocity) : 0.0;
      const double wanted =
          std::clamp(out.target_flow, last_flow - o.max_accel, last_flow + o.max_accel);
      const double f0 = flow_of(delta);
      if (f0 > 0 && wanted > 0) {
        double k = wanted / f0;
        const double f1 = flow_of(k * delta);
        if (f1 > 0) k *= wanted / f1;
        delta *= k;
      }
    }
    project_on_box(&delta);
    bound_step(&delta);
    // No reversal from one step to the next, for the eye's path and for the view direction
    // separately: the translation (or the turn) that would go back on the last step's stops for
    // this step first. (The whole motion never reverses at speed, above, but a small translation
    // under a large turn, or the reverse, could: the image would stay coherent while the eye, or
    // the view, wobbled back and forth.) The view direction's move is weighted as the forward axis
    // moves: d pan by cos(tilt), d tilt by 1.
    if (delta.head<3>().dot(in.velocity.head<3>()) < 0.0) delta.head<3>().setZero();
    const double c2 = std::cos(in.pose.tilt) * std::cos(in.pose.tilt);
    if (c2 * delta[3] * in.velocity[3] + delta[4] * in.velocity[4] < 0.0) delta.tail<2>().setZero();
  }
  const bool inside_margin =
      in.nearest_obstacle < o.safety_distance;  // the escape rule governs there
  if (obstacles != nullptr && o.dynamics && !o.flow_off && !inside_margin && !in.escape &&
      delta.head<3>().squaredNorm() > 0) {
    // Brake in time: the way ahead must be free over the stopping distance at max_accel (with
    // sigma px/step and |t| units/step, stopping takes sigma / a steps and |t| sigma / (2 a)
    // units). Where it is blocked after D units, the speed factor k solves
    // k |t| + k^2 |t| sigma / (2 a) = D (one step, then stopping).
    const double t = delta.head<3>().norm();
    const double sigma = std::sqrt(std::max(delta.dot(metric * delta), 1e-30));
    const double ahead = t * (1.0 + sigma / (2.0 * o.max_accel));
    const Eigen::Vector3d to = in.pose.eye + delta.head<3>() * (ahead / t);
    const double f =
        SafeFraction(in.pose.eye, to, in.pose, in.frame, in.nearest_obstacle, o, *obstacles);
    if (f < 1.0) {
      const double D = f * ahead, a = t * sigma / (2.0 * o.max_accel);
      const double k = std::clamp((-t + std::sqrt(t * t + 4.0 * a * D)) / (2.0 * a), 0.0, 1.0);
      if (k < 1.0) {
        // The translation slows down, and the rotation with it (by at most half: scaling the
        // translation alone would leave a rotation it was compensating in the image, and the flow
        // would jump; stopping the rotation too would leave no way to turn away).
        delta.head<3>() *= k;
        delta.tail<2>() *= std::max(k, 0.5);
        out.diagnostics.braked = true;
      }
    }
  }
  // Safety: never closer than the safety distance, never through a surface.
  if (obstacles != nullptr && delta.head<3>().squaredNorm() > 0) {
    const Pose5 next = Apply(in.pose, delta);
    const double f = SafeFraction(in.pose.eye, next.eye, in.pose, in.frame, in.nearest_obstacle, o,
                                  *obstacles, in.escape ? in.escape_floor : -1.0);
    if (f < 1.0) {
      delta.head<3>() *= f;  // keep turning, move only as far as is safe
      out.diagnostics.safety_clamped = true;
    }
  }
  out.diagnostics.scale = scale;
  out.next = Apply(in.pose, delta);
  // Into the box, never out of it: an eye already outside (a start outside the scan) may not go
  // farther out, but is not pulled in by a jump either.
  out.next.eye = out.next.eye.cwiseMax(in.eye_min.cwiseMin(in.pose.eye))
                     .cwiseMin(in.eye_max.cwiseMax(in.pose.eye));
  {
    // Into the band likewise (never farther out of it).
    const double h = out.next.eye.dot(in.frame.up);
    const double clamped =
        std::clamp(h, std::min(in.band_lo, height), std::max(in.band_hi, height));
    if (clamped != h) out.next.eye += (clamped - h) * in.frame.up;
  }
  out.delta.head<3>() = out.next.eye - in.pose.eye;
  out.delta.tail<2>() = out.next.ToVector().tail<2>() - in.pose.ToVector().tail<2>();
  out.step_length = (out.next.eye - in.pose.eye).norm();
  out.flow_mean =
      MeanReprojectionFlow(*in.view, in.intrinsics, cam_now, CamFromWorld(out.next, in.frame));
  return out;
}

}  // namespace autotour::control
