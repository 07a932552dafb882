#include "autotour/control/controller.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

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
  return true;
}

namespace {

// Pseudo-inverse solution x = -A^+ b by SVD, singular values below threshold * sigma_max dropped
// (ViSP's convention).
Eigen::VectorXd PseudoInverseSolve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double threshold) {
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

Matrix5d FlowMetric(const render::Frame& view, const Intrinsics& K, const Eigen::Matrix<double, 6, 5>& J, int stride) {
  Matrix5d M = Matrix5d::Zero();
  std::int64_t n = 0;
  for (int v = 0; v < view.height; v += stride) {
    for (int u = 0; u < view.width; u += stride) {
      const float z = view.depth[static_cast<std::size_t>(v) * view.width + u];
      const Eigen::Matrix<double, 2, 5> LJ = InteractionMatrixUV(K, u, v, std::isfinite(z) ? z : std::numeric_limits<double>::infinity()) * J;
      M.noalias() += LJ.transpose() * LJ;
      ++n;
    }
  }
  return n > 0 ? Matrix5d(M / static_cast<double>(n)) : Matrix5d::Identity();
}

double MeanReprojectionFlow(const render::Frame& view, const Intrinsics& K, const Rigid3& cam_from_world,
                            const Rigid3& new_cam_from_world, int stride) {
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
      const Eigen::Vector3d p = std::isfinite(z) ? Eigen::Vector3d(R * (ray * z) + t) : Eigen::Vector3d(R * ray);
      if (!(p.z() > 1e-9)) continue;  // behind the new camera: no flow defined
      const double du = K.fx * p.x() / p.z() + K.cx - u, dv = K.fy * p.y() / p.z() + K.cy - v;
      sum += std::sqrt(du * du + dv * dv);
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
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
  // A shifted Hessian is a Levenberg-Marquardt damping: its step has no natural length either, and
  // step 2 regulates it (as the damped steps below).
  diag->damped = shift > 0.0;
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
  for (double lambda = 1e-3 * sigma_max * sigma_max; lambda < 1e6 * sigma_max * sigma_max; lambda *= 10) {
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
                    const features::ObstacleField& obstacles) {
  const double length = (to - from).norm();
  if (length == 0.0) return 1.0;
  // Never require more than the start had (a start inside the safety margin may move away).
  const double required = std::min(o.safety_distance, 0.999 * start_nearest);
  const double probe = std::max(1e-6, 0.5 * std::max(required, 1e-3));
  const int samples = std::max(1, static_cast<int>(std::ceil(length / probe)));
  Pose5 at = pose;
  for (int i = 1; i <= samples; ++i) {
    const double f = static_cast<double>(i) / samples;
    at.eye = from + f * (to - from);
    // The nearest scan point (the radius when none is within it) is all this check needs.
    const double nearest = obstacles.Nearest(CamFromWorld(at, frame));
    if (nearest < std::min(required, obstacles.options().radius)) return static_cast<double>(i - 1) / samples;
  }
  return 1.0;
}

}  // namespace

StepOutput ControlStep(const StepInput& in, const ControllerOptions& o, const features::ObstacleField* obstacles) {
  AT_CHECK(in.view != nullptr);
  StepOutput out;
  out.direction = DirectionStep(in, o, &out.diagnostics);
  for (int i = 0; i < 3; ++i) {
    if ((in.pose.eye[i] <= in.eye_min[i] && out.direction[i] < 0) ||
        (in.pose.eye[i] >= in.eye_max[i] && out.direction[i] > 0)) {
      out.direction[i] = 0.0;  // at a face of the box: that motion cannot be made
    }
  }
  const Rigid3 cam_now = CamFromWorld(in.pose, in.frame);
  auto flow_of = [&](const Vector5d& dq) {
    return MeanReprojectionFlow(*in.view, in.intrinsics, cam_now, CamFromWorld(Apply(in.pose, dq), in.frame));
  };
  // Step 2 (Eq. 18-20, 23): keep the direction, set the magnitude from the mean optical flow.
  double scale = 1.0;
  const Vector5d d = out.direction;
  if (!o.flow_off && d.squaredNorm() > 0) {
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
      // step may be shorter near the optimum: the camera slows down in rich areas).
      // A damped or gradient direction has no natural length: it is regulated too.
      const bool newton = !out.diagnostics.damped && !out.diagnostics.gradient_fallback;
      scale = in.objective == Objective::kMaximiseEntropy && newton ? std::min(1.0, s) : s;
    }
  }
  // Bounds of one step.
  Vector5d delta = scale * d;
  const double t = delta.head<3>().norm(), r = delta.tail<2>().norm();
  const double bound = std::min(o.max_step > 0 && t > o.max_step ? o.max_step / t : 1.0, r > o.max_turn ? o.max_turn / r : 1.0);
  if (bound < 1.0) {
    delta *= bound;
    out.diagnostics.flow_clamped = true;
  }
  // Safety: never closer than the safety distance, never through a surface.
  if (obstacles != nullptr && delta.head<3>().squaredNorm() > 0) {
    const Pose5 next = Apply(in.pose, delta);
    const double f = SafeFraction(in.pose.eye, next.eye, in.pose, in.frame, in.nearest_obstacle, o, *obstacles);
    if (f < 1.0) {
      delta.head<3>() *= f;  // keep turning, move only as far as is safe
      out.diagnostics.safety_clamped = true;
    }
  }
  out.diagnostics.scale = scale;
  out.next = Apply(in.pose, delta);
  out.next.eye = out.next.eye.cwiseMax(in.eye_min).cwiseMin(in.eye_max);
  out.delta.head<3>() = out.next.eye - in.pose.eye;
  out.delta.tail<2>() = delta.tail<2>();
  out.step_length = (out.next.eye - in.pose.eye).norm();
  out.flow_mean = MeanReprojectionFlow(*in.view, in.intrinsics, cam_now, CamFromWorld(out.next, in.frame));
  return out;
}

}  // namespace autotour::control
