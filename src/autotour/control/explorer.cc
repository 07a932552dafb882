#include "autotour/control/explorer.h"

#include <chrono>
#include <cmath>
#include <deque>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"

namespace autotour::control {

const char* ToString(Mode mode) {
  switch (mode) {
    case Mode::kMaximise: return "max";
    case Mode::kMinimise: return "min";
    case Mode::kAlternate: return "alternate";
  }
  return "?";
}

const char* ToString(Phase phase) { return phase == Phase::kMax ? "max" : "min"; }

bool ExplorerOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (steps < 0) return fail("steps must be >= 0");
  if (window < 2) return fail("window must be >= 2");
  if (!(converge_bits >= 0)) return fail("converge_bits must be >= 0");
  if (!(leave_bits > 0) || max_min_steps < 1) return fail("leave_bits must be > 0 and max_min_steps >= 1");
  if (stall_window < 2 || !(stall_distance >= 0)) return fail("stall_window must be >= 2, stall_distance >= 0");
  if (threads < 0) return fail("threads must be >= 0");
  if (!(min_coverage >= 0 && min_coverage < 1)) return fail("min_coverage must be in [0, 1)");
  if (!(box_margin >= 0)) return fail("box_margin must be >= 0");
  std::string sub;
  if (!controller.Check(&sub)) return fail(sub);
  if (!entropy.Check(&sub)) return fail(sub);
  if (!render.Check(&sub)) return fail(sub);
  if (!lod.Check(&sub)) return fail(sub);
  return true;
}

Explorer::Explorer(const Scene& scene, const ExplorerOptions& options) : scene_(scene), options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError(why, "explore options");
  AT_CHECK(scene_.cloud != nullptr || scene_.lod != nullptr);
  options_.render.threads = options_.threads;
}

namespace {

// The phase logic of Sec. 3.4: maximise until the entropy stops rising, then minimise to leave
// the area until it has fallen by leave_bits (or for max_min_steps), then maximise again.
class PhaseMachine {
 public:
  PhaseMachine(const ExplorerOptions& o) : o_(o) {
    phase_ = o.mode == Mode::kMinimise ? Phase::kMin : Phase::kMax;
  }
  Phase phase() const { return phase_; }
  int switches() const { return switches_; }

  // Updates with the step just taken; returns true when a --mode max tour has converged.
  // Ends a minimisation phase early (the view is leaving the scene).
  void LeaveMinimisation() {
    if (phase_ == Phase::kMin && o_.mode == Mode::kAlternate) Switch(Phase::kMax);
  }

  bool Update(double entropy, double flow, const Pose5& pose, bool* stalled) {
    const Eigen::Vector3d eye = pose.eye;
    angles_.push_back(Eigen::Vector2d(pose.pan, pose.tilt));
    if (static_cast<int>(angles_.size()) > o_.stall_window) angles_.pop_front();
    history_.push_back(entropy);
    steps_.push_back(flow);
    eyes_.push_back(eye);
    ++in_phase_;
    if (static_cast<int>(eyes_.size()) > o_.stall_window) eyes_.pop_front();
    if (static_cast<int>(history_.size()) > o_.window + 1) {
      history_.pop_front();
      steps_.pop_front();
    }
    max_seen_ = std::max(max_seen_, entropy);
    // Stall: the eye barely moved over the stall window and the view barely changed.
    *stalled = static_cast<int>(eyes_.size()) == o_.stall_window &&
               (eyes_.back() - eyes_.front()).norm() < o_.stall_distance &&
               (angles_.back() - angles_.front()).norm() < kStallTurn &&
               std::abs(entropy - history_.front()) <= o_.converge_bits;
    const bool full = static_cast<int>(history_.size()) == o_.window + 1 && in_phase_ > o_.window;
    // Converged: the entropy stopped rising over the window and the camera slowed down (the
    // confined flow fell below half of C: the Newton steps became short), or the entropy has not
    // risen for four windows at full speed.
    double mean_flow = 0;
    for (double f : steps_) mean_flow += f / static_cast<double>(steps_.size());
    const bool flat = full && history_.back() - history_.front() < o_.converge_bits;
    const bool converged = flat && (mean_flow < 0.5 * o_.controller.flow || in_phase_ >= 4 * o_.window);
    if (o_.mode == Mode::kMaximise) return converged || *stalled;
    if (o_.mode == Mode::kMinimise) return false;
    if (phase_ == Phase::kMax && (converged || *stalled)) {
      Switch(Phase::kMin);
      left_at_ = max_seen_;
    } else if (phase_ == Phase::kMin &&
               (entropy < left_at_ - o_.leave_bits || in_phase_ >= o_.max_min_steps || *stalled)) {
      Switch(Phase::kMax);
    }
    return false;
  }

 private:
  void Switch(Phase p) {
    phase_ = p;
    in_phase_ = 0;
    ++switches_;
    max_seen_ = -1e300;
    history_.clear();
    steps_.clear();
    eyes_.clear();
    angles_.clear();
  }
  const ExplorerOptions& o_;
  Phase phase_;
  int switches_ = 0, in_phase_ = 0;
  double max_seen_ = -1e300, left_at_ = 0;
  std::deque<double> history_, steps_;
  std::deque<Eigen::Vector3d> eyes_;
  std::deque<Eigen::Vector2d> angles_;
  static constexpr double kStallTurn = 0.05;  // radians over the stall window
};

// The pose with the same eye turned by at most max_turn towards looking at `target`.
Pose5 TurnTowards(const Pose5& q, const Eigen::Vector3d& target, const CameraFrame& frame, double max_turn) {
  const Eigen::Vector3d d = target - q.eye;
  if (d.norm() < 1e-12) return q;
  const double up = d.dot(frame.up);
  const Eigen::Vector3d h = d - up * frame.up;
  const double pan = std::atan2(h.dot(frame.l0), h.dot(frame.f0));
  const double tilt = std::atan2(up, h.norm());
  Pose5 next = q;
  double dpan = std::remainder(pan - q.pan, 2 * M_PI);
  double dtilt = tilt - q.tilt;
  const double n = std::hypot(dpan, dtilt);
  if (n > max_turn) {
    dpan *= max_turn / n;
    dtilt *= max_turn / n;
  }
  next.pan += dpan;
  next.tilt += dtilt;
  return ClampTilt(next);
}

}  // namespace

ExplorerSummary Explorer::Run(const Pose5& start, const StepObserver& observer, const std::atomic<bool>* stop) {
  ExplorerSummary summary;
  summary.termination = "steps";
  render::SplatRenderer renderer(options_.render);
  render::LodRenderer lod_renderer(options_.render, options_.lod);
  features::EntropyEvaluator entropy(options_.entropy);
  render::Frame frame;
  features::EntropyResult er;
  PhaseMachine phases(options_);
  Pose5 q = ClampTilt(start);
  int stalls_in_a_row = 0;
  ControllerOptions controller_options = options_.controller;
  const BoundingBox box = scene_.lod != nullptr ? scene_.lod->box() : ComputeBoundingBox(*scene_.cloud);
  const double diagonal = box.Extent().norm();
  if (controller_options.max_step == 0.0) {
    // Where the view is nearly empty a few far points must move C pixels: bound the step by 5 %
    // of the scan's diagonal (also the step of --flow off).
    controller_options.max_step = 0.05 * std::max(diagonal, 1e-9);
  }
  const Eigen::Vector3d box_lo = box.min.array() - options_.box_margin * diagonal;
  const Eigen::Vector3d box_hi = box.max.array() + options_.box_margin * diagonal;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < options_.steps; ++k) {
    if (stop != nullptr && stop->load()) {
      summary.termination = "interrupted";
      summary.interrupted = true;
      break;
    }
    const Rigid3 cam_from_world = CamFromWorld(q, scene_.frame);
    if (scene_.lod != nullptr) {
      lod_renderer.Render(*scene_.lod, cam_from_world, scene_.intrinsics, &frame);
    } else {
      renderer.Render(*scene_.cloud, static_cast<float>(scene_.spacing), cam_from_world, scene_.intrinsics, &frame);
    }
    const Eigen::Matrix<double, 6, 5> J = CameraTwistFromQDot(q, scene_.frame);
    entropy.Evaluate(frame, scene_.intrinsics, J, &er);
    features::ObstacleCost obstacle;
    if (scene_.obstacles != nullptr) obstacle = scene_.obstacles->Evaluate(cam_from_world);

    StepInput in;
    in.pose = q;
    in.frame = scene_.frame;
    in.intrinsics = scene_.intrinsics;
    in.view = &frame;
    in.grad_neg_entropy = er.grad5;
    in.hess_neg_entropy = er.hess5;
    in.obstacle_cost = obstacle.cost;
    in.grad_obstacle = J.transpose() * obstacle.grad6;  // dO/dq = cJc^T dO/dxi (Eq. 22)
    in.nearest_obstacle = obstacle.points > 0 ? obstacle.nearest : std::numeric_limits<double>::infinity();
    in.flow_metric = FlowMetric(frame, scene_.intrinsics, J);
    in.objective = phases.phase() == Phase::kMax ? Objective::kMaximiseEntropy : Objective::kMinimiseEntropy;
    StepOutput out = ControlStep(in, controller_options, scene_.obstacles);
    const double coverage = frame.Coverage();
    const bool recovering = coverage < 0.01;
    if (recovering) {
      // Nothing to see, hence no gradient: turn towards the scan's centre.
      out.next = TurnTowards(q, box.Center(), scene_.frame, controller_options.max_turn);
      out.step_length = 0.0;
      out.flow_mean = MeanReprojectionFlow(frame, scene_.intrinsics, cam_from_world, CamFromWorld(out.next, scene_.frame));
    }
    // Keep the eye near the scan.
    out.next.eye = out.next.eye.cwiseMax(box_lo).cwiseMin(box_hi);

    StepRecord record;
    record.step = k;
    record.phase = phases.phase();
    record.pose = q;
    record.cam_from_world = cam_from_world;
    record.entropy = er.entropy;
    record.obstacle_cost = obstacle.cost;
    record.obstacles = obstacle.points;
    record.nearest_obstacle = obstacle.points > 0 ? obstacle.nearest : (scene_.obstacles ? scene_.obstacles->options().radius : 0.0);
    record.flow_mean = out.flow_mean;
    record.step_length = out.step_length;
    record.diagnostics = out.diagnostics;
    record.coverage = coverage;
    record.recovering = recovering;
    if (observer) observer(record, frame);
    summary.steps = k + 1;

    bool stalled = false;
    if (coverage < options_.min_coverage) phases.LeaveMinimisation();
    const bool done = !recovering && phases.Update(er.entropy, out.flow_mean, q, &stalled);
    q = out.next;
    if (done) {
      summary.termination = stalled ? "converged (stalled: the view stopped changing)" : "converged";
      break;
    }
    stalls_in_a_row = stalled ? stalls_in_a_row + 1 : 0;
    if (stalls_in_a_row >= 3 * options_.stall_window) {
      summary.termination = "stalled: the camera stopped moving in both phases";
      break;
    }
  }
  summary.phase_switches = phases.switches();
  summary.control_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace autotour::control
