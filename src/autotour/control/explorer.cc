#include "autotour/control/explorer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <optional>
#include <tuple>

#include "autotour/control/smoothness.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"

namespace autotour::control {

const char* ToString(Mode mode) { return NameOf(kModeNames, mode); }
std::optional<Mode> ParseMode(std::string_view name) { return ValueOf(kModeNames, name); }

const char* ToString(Phase phase) { return NameOf(kPhaseNames, phase); }
std::optional<Phase> ParsePhase(std::string_view name) { return ValueOf(kPhaseNames, name); }

const char* ToString(Leave leave) { return NameOf(kLeaveNames, leave); }
std::optional<Leave> ParseLeave(std::string_view name) { return ValueOf(kLeaveNames, name); }

const char* ToString(Style style) { return NameOf(kStyleNames, style); }
std::optional<Style> ParseStyle(std::string_view name) { return ValueOf(kStyleNames, name); }

const char* ToString(Termination termination) { return NameOf(kTerminationNames, termination); }

std::optional<Termination> ParseTermination(std::string_view name) {
  return ValueOf(kTerminationNames, name);
}

bool ExplorerOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (steps < 0) return fail("steps must be >= 0");
  if (window < 2) return fail("window must be >= 2");
  if (!(converge_bits >= 0)) return fail("converge_bits must be >= 0");
  if (settle_steps < 0) return fail("settle_steps must be >= 0");
  if (patience < 1) return fail("patience must be >= 1");
  if (!(leave_bits > 0) || max_min_steps < 1)
    return fail("leave_bits must be > 0 and max_min_steps >= 1");
  if (stall_window < 2 || !(stall_distance >= 0))
    return fail("stall_window must be >= 2, stall_distance >= 0");
  if (!(revisit_radius >= 0) || !(revisit_weight >= 0) || revisit_memory < 1) {
    return fail("revisit_radius and revisit_weight must be >= 0, revisit_memory >= 1");
  }
  if (threads < 0) return fail("threads must be >= 0");
  if (!(min_coverage >= 0 && min_coverage < 1)) return fail("min_coverage must be in [0, 1)");
  if (!(box_margin >= 0)) return fail("box_margin must be >= 0");
  if (explored_window < 0 || !(explored_gain >= 0))
    return fail("explored_window and explored_gain must be >= 0");
  if (!(walk.low > 0 && walk.high > walk.low) || !(walk.step >= 0)) {
    return fail("walk: low must be > 0, high > low and step >= 0");
  }
  std::string sub;
  if (!controller.Check(&sub)) return fail(sub);
  if (!entropy.Check(&sub)) return fail(sub);
  if (!render.Check(&sub)) return fail(sub);
  if (!lod.Check(&sub)) return fail(sub);
  if (!coverage.Check(&sub)) return fail(sub);
  if (!frontier.Check(&sub)) return fail(sub);
  return true;
}

Explorer::Explorer(const Scene& scene, const ExplorerOptions& options)
    : scene_(scene), options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError(why, "explore options");
  AT_CHECK(scene_.cloud != nullptr || scene_.lod != nullptr);
  options_.render.threads = options_.threads;
  surface_ =
      scene_.lod != nullptr
          ? std::make_shared<const features::SurfaceVoxels>(*scene_.lod, options_.coverage)
          : std::make_shared<const features::SurfaceVoxels>(*scene_.cloud, options_.coverage);
  floors_ = std::make_shared<const features::FloorMap>(*surface_, scene_.frame);
}

namespace {

constexpr double kStallTurn = 0.05;  // radians over the stall window

// The phase logic of Sec. 3.4: maximise until the entropy stops rising, then minimise to leave
// the area until it has fallen by leave_bits (or for max_min_steps), then maximise again.
class PhaseMachine {
 public:
  PhaseMachine(const ExplorerOptions& o) : o_(o) {
    phase_ = o.mode == Mode::kMinimise ? Phase::kMin : Phase::kMax;
  }
  // The machine's part of ExplorerState.
  void Save(ExplorerState* s) const {
    s->phase = phase_;
    s->phase_switches = switches_;
    s->in_phase = in_phase_;
    s->max_seen = max_seen_;
    s->left_at = left_at_;
    s->settling = settling_;
    s->actual_flows.assign(actual_.begin(), actual_.end());
    s->entropies.assign(history_.begin(), history_.end());
    s->flows.assign(steps_.begin(), steps_.end());
    s->eyes.assign(eyes_.begin(), eyes_.end());
    s->angles.assign(angles_.begin(), angles_.end());
  }
  void Restore(const ExplorerState& s) {
    phase_ = s.phase;
    switches_ = s.phase_switches;
    in_phase_ = s.in_phase;
    max_seen_ = s.max_seen;
    left_at_ = s.left_at;
    settling_ = s.settling;
    actual_.assign(s.actual_flows.begin(), s.actual_flows.end());
    history_.assign(s.entropies.begin(), s.entropies.end());
    steps_.assign(s.flows.begin(), s.flows.end());
    eyes_.assign(s.eyes.begin(), s.eyes.end());
    angles_.assign(s.angles.begin(), s.angles.end());
  }
  Phase phase() const { return phase_; }
  int switches() const { return switches_; }
  int in_phase() const { return in_phase_; }
  // The stall window holds stall_window steps (it is cleared at each phase switch).
  bool stall_window_full() const { return static_cast<int>(eyes_.size()) == o_.stall_window; }
  // The share of C the phase asks of step 2: 0 while the camera comes to rest at a converged
  // maximum (ExplorerOptions::settle_steps), else 1.
  double FlowShare() const { return settling_ >= 0 ? 0.0 : 1.0; }

  // Ends a minimisation phase early (the view is leaving the scene).
  void LeaveMinimisation() {
    if (phase_ == Phase::kMin && o_.mode == Mode::kAlternate) Switch(Phase::kMax);
  }

  // The flow of every step taken, recovering or not (the settling test reads the last window).
  void NoteFlow(double actual) {
    actual_.push_back(actual);
    if (static_cast<int>(actual_.size()) > o_.window) actual_.pop_front();
  }

  // `flow` is the flow the control law asked for, `actual` the flow of the step taken.
  // `heading`: the leave phase is heading for a frontier goal (it ends when the explorer says the
  // goal is reached, after frontier.max_steps, or on a stall; not on the entropy it left).
  bool Update(double entropy, double flow, double actual, const Pose5& pose, bool* stalled,
              bool heading = false) {
    if (settling_ >= 0) {
      // Coming to rest at the maximum: done when the camera has slowed down (or after
      // settle_steps), then the phase switches as it would have at convergence.
      ++settling_;
      double mean = 0;
      for (double f : actual_) mean += f / static_cast<double>(actual_.size());
      const double C = o_.controller.flow;
      if ((mean < C / 3.0 && actual < 0.1 * C) || settling_ >= o_.settle_steps) {
        settling_ = -1;
        *stalled = false;
        if (o_.mode == Mode::kMaximise) return true;
        left_at_ = max_seen_;
        Switch(Phase::kMin);
      }
      return false;
    }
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
    // risen over the window after `patience` windows at full speed (a plain wall: the camera backs
    // away at full speed for a while before anything richer comes into view).
    double mean_flow = 0;
    for (double f : steps_) mean_flow += f / static_cast<double>(steps_.size());
    const bool flat = full && history_.back() - history_.front() < o_.converge_bits;
    const bool converged =
        flat && (mean_flow < 0.5 * o_.controller.flow || in_phase_ >= o_.patience * o_.window);
    if (phase_ == Phase::kMax && converged && !*stalled && o_.settle_steps > 0 &&
        o_.mode != Mode::kMinimise) {
      settling_ = 0;  // come to rest first (Update above ends it)
      return false;
    }
    if (o_.mode == Mode::kMaximise) return converged || *stalled;
    if (o_.mode == Mode::kMinimise) return false;
    if (phase_ == Phase::kMax && (converged || *stalled)) {
      left_at_ = max_seen_;  // (before Switch, which forgets it)
      Switch(Phase::kMin);
    } else if (phase_ == Phase::kMin && heading) {
      if (in_phase_ >= o_.frontier.max_steps || *stalled) Switch(Phase::kMax);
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
  int settling_ = -1;
  std::deque<double> history_, steps_, actual_;
  std::deque<Eigen::Vector3d> eyes_;
  std::deque<Eigen::Vector2d> angles_;
};

}  // namespace

RevisitCost EvaluateRevisit(const Eigen::Vector3d& eye,
                            const std::vector<Eigen::Vector3d>& landmarks, double radius) {
  RevisitCost c;
  const double r2 = radius * radius;
  for (const Eigen::Vector3d& m : landmarks) {
    const Eigen::Vector3d d = eye - m;
    const double x = d.squaredNorm() / r2;
    if (x >= 1.0) continue;
    c.cost += (1.0 - x) * (1.0 - x);
    c.grad += -4.0 * (1.0 - x) / r2 * d;  // d/d eye of (1 - |d|^2/R^2)^2
    ++c.near;
  }
  return c;
}

namespace {

// The pose with the same eye turned by at most max_turn towards looking at `target`.
Pose5 TurnTowards(const Pose5& q, const Eigen::Vector3d& target, const CameraFrame& frame,
                  double max_turn) {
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

void SummariseCoverage(const features::CoverageMap& map, const Eigen::Vector3d& start_eye,
                       ExplorerSummary* summary) {
  summary->surface_seen.clear();
  summary->surface_unseen.clear();
  for (std::size_t i = 0; i < map.total(); ++i) {
    (map.IsSeen(i) ? summary->surface_seen : summary->surface_unseen)
        .push_back(map.voxels().Center(i));
  }
  std::tie(summary->near_start_voxels, summary->near_start_seen) =
      map.Within(start_eye, map.voxels().reach());
}

ExplorerState Explorer::InitialState(const Pose5& start) const {
  ExplorerState state;
  PhaseMachine(options_).Save(&state);
  state.pose = ClampTilt(start);
  state.start_eye = state.pose.eye;
  // A start outside the box the eye keeps to (the scan's, grown by box_margin of its diagonal)
  // stays as given: the eye may come in but never goes farther out (no step jumps into the box).
  return state;
}

void Explorer::RenderView(const Rigid3& cam_from_world, render::Frame* frame) const {
  RenderView(cam_from_world, scene_.intrinsics, frame);
}

void Explorer::RenderView(const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                          render::Frame* frame) const {
  // Exactly as the loop renders (the same renderer and options, hence the same bytes).
  SceneRenderer(scene_, options_.render, options_.lod).Render(cam_from_world, intrinsics, frame);
}

SceneRenderer::SceneRenderer(const Scene& scene, const render::RenderOptions& render,
                             const render::LodOptions& lod)
    : scene_(scene), splat_(render), lod_(render, lod) {}

void SceneRenderer::Render(const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                           render::Frame* frame) {
  if (scene_.lod != nullptr) {
    lod_.Render(*scene_.lod, cam_from_world, intrinsics, frame);
  } else {
    splat_.Render(*scene_.cloud, static_cast<float>(scene_.spacing), cam_from_world, intrinsics,
                  frame);
  }
}

double Explorer::PanCoverage(const Pose5& at, int views) const {
  features::CoverageMap map(surface_.get());
  SceneRenderer renderer(scene_, options_.render, options_.lod);
  render::Frame frame;
  Pose5 q = ClampTilt(at);
  for (int i = 0; i < views; ++i) {
    q.pan = at.pan + 2.0 * M_PI * i / views;
    const Rigid3 cam_from_world = CamFromWorld(q, scene_.frame);
    renderer.Render(cam_from_world, scene_.intrinsics, &frame);
    map.Update(frame, scene_.intrinsics, cam_from_world);
  }
  return map.fraction();
}

ExplorerSummary Explorer::Run(const Pose5& start, const StepObserver& observer,
                              const std::atomic<bool>* stop) {
  return Run(InitialState(start), observer, stop, nullptr);
}

namespace {

// The escape from inside the safety margin (a start in dense geometry): the clearest of the 26
// directions around the eye, the one whose nearest point is farthest when probed at the safety
// distance (zero when none is clearer than the eye itself).
Eigen::Vector3d ClearestDirection(const Pose5& q, double nearest,
                                  const features::ObstacleField& obstacles,
                                  const CameraFrame& frame, double safety_distance,
                                  const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi) {
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double clearest = nearest;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Eigen::Vector3d dir = Eigen::Vector3d(dx, dy, dz).normalized();
        Pose5 probe = q;
        probe.eye = (q.eye + safety_distance * dir).cwiseMax(box_lo).cwiseMin(box_hi);
        const double d = obstacles.Nearest(CamFromWorld(probe, frame));
        if (d > clearest) {
          clearest = d;
          best = dir;
        }
      }
    }
  }
  return best;
}

// One run of the explorer's loop (Explorer::Run): the loop's state between two steps
// (ExplorerState, unpacked) and the parts of a step, in the order a step takes them.
class TourLoop {
 public:
  TourLoop(const Scene& scene, const ExplorerOptions& options,
           const features::SurfaceVoxels* surface, const features::FloorMap& floor_map,
           const ExplorerState& state, ExplorerSummary* summary);

  // Step k: renders and evaluates the view at the pose, takes the control step, hands the step's
  // record to `observer`, advances the phase machine and the leave phase, moves the camera and
  // hands the state after the step to `checkpoint` (if set). Returns why the tour ends after this
  // step (nullopt: it goes on).
  std::optional<Termination> Step(int k, const StepObserver& observer,
                                  const StateObserver& checkpoint);
  // The summary's figures of the whole run (phase switches, the coverage map).
  void Summarise();

 private:
  // The view at the pose and what the features make of it.
  struct View {
    Rigid3 cam_from_world;
    Eigen::Matrix<double, 6, 5> J;  // cJc (the robot Jacobian)
    features::ObstacleCost obstacle;
  };
  // What the phase machine made of a step.
  struct PhaseStep {
    bool done = false;           // --mode max: the tour converged
    bool stalled = false;        // the stall window stalled
    Phase before = Phase::kMax;  // the phase before the machine's update
    bool switched = false;       // the update switched the phase
    // The step left a converged maximum (it becomes a landmark; the frontier search runs).
    bool left_max = false;
  };

  View RenderAndEvaluate();
  // Step 1's input from the view (Eq. 17/22): the entropy task, the obstacle row, the box and the
  // camera's dynamics.
  StepInput ControlInput(const View& view) const;
  // Inside the safety margin: the escape target (true); just out of it: the dynamics restart
  // from rest.
  bool EscapeOrRejoin(StepInput* in);
  // Walking: the band above the floor beneath the eye (`floor`) that the step keeps to.
  void KeepToBand(double floor, StepInput* in) const;
  // Heading for the frontier goal: the whole move left is step 1's direction. Returns the flow
  // of the move left (px, linearised).
  double AimAtGoal(StepInput* in) const;
  // The control step, with the revisit repulsion added to the obstacle row (maximisation) and
  // dropped again where it would make the step go downhill in entropy.
  // (The term stays in *in: an empty view's turn below steps from the same input.)
  StepOutput ControlWithRevisit(StepInput* in, bool inside) const;
  void WarnIfInsideMargin(int k, const features::ObstacleCost& obstacle);
  // An (almost) empty view: the step turns towards the scan's centre instead.
  StepOutput TurnToScan(StepInput* in) const;
  // Never a NaN pose: a step that is not finite is replaced by standing still (false).
  bool KeepFinite(StepOutput* out) const;
  // The eye stays in the scan's box grown by box_margin (the step length reports the step taken).
  void KeepInBox(StepOutput* out) const;
  // Walking: the eye follows the floor beneath the next eye into the band above it.
  void FollowFloor(StepOutput* out) const;
  // The step's record (the coverage map is updated with the view here).
  StepRecord Record(int k, const View& view, const StepInput& in, const StepOutput& out,
                    double coverage, bool recovering, bool to_goal, double goal_remaining,
                    double floor);
  // The phase machine's step: the leave phase ended by the view or at the goal, then the update.
  PhaseStep AdvancePhase(const StepOutput& out, double coverage, bool recovering, bool to_goal,
                         double goal_remaining);
  // A switch's bookkeeping: the landmark of a converged maximum, the poses and entropy ranges of
  // the last phases (the stuck tests).
  void NoteSwitch(const PhaseStep& phase, const Pose5& at, double entropy);
  // Leaving a converged maximum with the frontier leave: the goal from `from`, or the tour is
  // explored.
  std::optional<Termination> ChooseGoal(int k, const Pose5& from, const PhaseStep& phase);
  // The explored test's block (explored_window steps) ended at step k: did the coverage grow?
  std::optional<Termination> CheckCoverageGrowth(int k, bool explored);
  // Moves the camera to the step's next pose (its dynamics state, the smoothness references).
  void Advance(const StepOutput& out, bool finite, bool recovering);
  void CountStallsAndEmptyViews(int k, const PhaseStep& phase, bool recovering, double coverage);
  ExplorerState Save(int next_step) const;
  // Stuck in place (the alternation no longer moves the camera or changes its view).
  std::optional<Termination> CheckStuck(const PhaseStep& phase) const;

  TourLoop(const TourLoop&) = delete;  // the view renderers' callbacks hold `this`
  TourLoop& operator=(const TourLoop&) = delete;

  const Scene& scene_;
  const ExplorerOptions& options_;
  ExplorerSummary& summary_;
  const features::FloorMap& floor_map_;
  SceneRenderer views_;
  features::EntropyEvaluator entropy_;
  render::Frame frame_;
  features::EntropyResult er_;
  PhaseMachine phases_;
  Pose5 q_;
  const Eigen::Vector3d start_eye_;
  Vector5d velocity_;
  Vector5d filtered_target_;
  double escape_floor_;
  features::CoverageMap coverage_map_;
  Vector5d last_direction_;
  bool has_previous_;
  Pose5 previous_pose_;
  // The flow field of the last step (from previous_pose_ to q_), for the flow-field cosine; after a
  // resume it is computed again from the view at previous_pose_ (the renderer is deterministic).
  std::vector<Eigen::Vector2f> last_field_, field_;
  static constexpr int kFieldStride = 4;
  int stalls_in_a_row_;
  int recovering_steps_;
  int max_recovering_steps_ = 0;
  // The poses at the last phase switches (stall test) and the eyes of the converged maxima
  // (revisit repulsion).
  std::deque<Pose5> switch_poses_;
  // The entropy range of the current phase and of the last four phases (lo, hi): a view that does
  // not change through two max-min cycles stops the tour as a camera that does not move does.
  double phase_lo_, phase_hi_;
  std::deque<Eigen::Vector2d> phase_ranges_;
  std::vector<Eigen::Vector3d> landmarks_;
  // The frontier goal of the leave phase (ExplorerOptions::leave) and the explored test's block.
  const bool frontier_;
  bool has_goal_;
  Pose5 goal_;
  int explored_mark_step_;
  std::int64_t explored_mark_seen_;
  // Walking, a frontier goal is in the middle of the band above the floor beneath it.
  std::function<bool(Eigen::Vector3d*)> walkable_;
  // The frontier search's small views (their own renderers: the loop's keep their buffers).
  SceneRenderer search_views_;
  ViewRenderer render_view_;
  ControllerOptions controller_options_;
  BoundingBox box_;
  double revisit_radius_ = 0.0;
  bool revisit_ = false;
  Eigen::Vector3d box_lo_, box_hi_;
  bool warned_close_ = false;
};

TourLoop::TourLoop(const Scene& scene, const ExplorerOptions& options,
                   const features::SurfaceVoxels* surface, const features::FloorMap& floor_map,
                   const ExplorerState& state, ExplorerSummary* summary)
    : scene_(scene),
      options_(options),
      summary_(*summary),
      floor_map_(floor_map),
      views_(scene, options.render, options.lod),
      entropy_(options.entropy),
      phases_(options),
      q_(state.pose),
      start_eye_(state.start_eye),
      velocity_(state.velocity),
      filtered_target_(state.filtered_target),
      escape_floor_(state.escape_floor),
      coverage_map_(surface),
      last_direction_(state.last_direction),
      has_previous_(state.has_previous),
      previous_pose_(state.previous_pose),
      stalls_in_a_row_(state.stalls_in_a_row),
      recovering_steps_(state.recovering_steps),
      switch_poses_(state.switch_poses.begin(), state.switch_poses.end()),
      phase_lo_(state.phase_entropy_range.x()),
      phase_hi_(state.phase_entropy_range.y()),
      phase_ranges_(state.phase_ranges.begin(), state.phase_ranges.end()),
      landmarks_(state.landmarks),
      frontier_(options.mode == Mode::kAlternate && options.leave == Leave::kFrontier),
      has_goal_(state.has_goal),
      goal_(state.goal),
      explored_mark_step_(state.explored_mark_step),
      explored_mark_seen_(state.explored_mark_seen),
      search_views_(scene, options.render, options.lod),
      controller_options_(options.controller) {
  summary_.steps = state.next_step;
  summary_.landmarks = state.landmarks_total;
  summary_.goals = state.goals;
  summary_.goals_reached = state.goals_reached;
  phases_.Restore(state);
  if (!state.coverage_bits.empty() && !coverage_map_.FromHex(state.coverage_bits)) {
    throw InputError("the checkpoint's coverage map does not fit this scan's surface voxels",
                     "state.json");
  }
  if (has_previous_) {
    // The view at the previous pose exactly as the loop rendered it (Explorer::RenderView).
    SceneRenderer(scene_, options_.render, options_.lod)
        .Render(CamFromWorld(previous_pose_, scene_.frame), scene_.intrinsics, &frame_);
    ReprojectionFlowField(frame_, scene_.intrinsics, CamFromWorld(previous_pose_, scene_.frame),
                          CamFromWorld(q_, scene_.frame), kFieldStride, &last_field_);
  }
  // Turning round to face the scan takes at most pi / max_turn steps; a view still (almost) empty
  // after that (a scan too small or too far to cover 1 % of the view) ends the tour.
  // With the camera's dynamics the turn builds up at max_accel (about max_accel / fx rad/step^2
  // of angular acceleration): half a turn, accelerating then braking, takes 2 sqrt(pi / a) steps.
  max_recovering_steps_ = static_cast<int>(std::ceil(M_PI / options_.controller.max_turn)) + 10;
  if (options_.controller.dynamics) {
    const double angular_accel =
        options_.controller.max_accel / std::max(scene_.intrinsics.fx, 1e-9);
    max_recovering_steps_ += static_cast<int>(std::ceil(2.0 * std::sqrt(M_PI / angular_accel)));
  }
  if (options_.style == Style::kWalk) {
    walkable_ = [this](Eigen::Vector3d* eye) {
      const double f = floor_map_.Floor(*eye, options_.walk.step, 0);
      if (!std::isfinite(f)) return false;
      const double target = f + 0.5 * (options_.walk.low + options_.walk.high);
      *eye += (target - floor_map_.Height(*eye)) * scene_.frame.up;
      return true;
    };
  }
  render_view_ = [this](const Rigid3& cam_from_world, const Intrinsics& K, render::Frame* f) {
    search_views_.Render(cam_from_world, K, f);
  };
  box_ = scene_.lod != nullptr ? scene_.lod->box() : ComputeBoundingBox(*scene_.cloud);
  const double diagonal = box_.Extent().norm();
  revisit_radius_ = options_.revisit_radius > 0 ? options_.revisit_radius : 0.15 * diagonal;
  revisit_ =
      options_.mode == Mode::kAlternate && options_.revisit_weight > 0 && revisit_radius_ > 0;
  if (controller_options_.max_step == 0.0) {
    // Where the view is nearly empty a few far points must move C pixels: bound the step by 5 %
    // of the scan's diagonal (also the step of --flow off).
    controller_options_.max_step = 0.05 * std::max(diagonal, 1e-9);
  }
  box_lo_ = box_.min.array() - options_.box_margin * diagonal;
  box_hi_ = box_.max.array() + options_.box_margin * diagonal;
}

std::optional<Termination> TourLoop::Step(int k, const StepObserver& observer,
                                          const StateObserver& checkpoint) {
  const View view = RenderAndEvaluate();
  StepInput in = ControlInput(view);
  const bool inside = EscapeOrRejoin(&in);
  // The floor beneath the eye; walking, the band above it the eye stays in.
  const double floor = floor_map_.Floor(q_.eye, options_.walk.step);
  KeepToBand(floor, &in);
  const bool to_goal = has_goal_ && !inside && phases_.phase() == Phase::kMin;
  const double goal_remaining = to_goal ? AimAtGoal(&in) : 0.0;
  StepOutput out = ControlWithRevisit(&in, inside);
  WarnIfInsideMargin(k, view.obstacle);
  const double coverage = frame_.Coverage();
  const bool recovering = coverage < 0.01;
  if (recovering) out = TurnToScan(&in);
  const bool finite = KeepFinite(&out);
  KeepInBox(&out);
  if (options_.style == Style::kWalk && finite && !inside) FollowFloor(&out);

  const StepRecord record =
      Record(k, view, in, out, coverage, recovering, to_goal, goal_remaining, floor);
  if (observer) observer(record, frame_);
  summary_.steps = k + 1;
  if (!finite) {
    spdlog::error(
        "step {}: {} (entropy {}, obstacle cost {}); the tour stops at the last finite pose", k,
        ToString(Termination::kNumericalFailure), er_.entropy, view.obstacle.cost);
    return Termination::kNumericalFailure;
  }

  const PhaseStep phase = AdvancePhase(out, coverage, recovering, to_goal, goal_remaining);
  NoteSwitch(phase, q_, er_.entropy);
  if (phases_.phase() != Phase::kMin) has_goal_ = false;  // the leave phase ended
  std::optional<Termination> explored = ChooseGoal(k, out.next, phase);
  if (const std::optional<Termination> e = CheckCoverageGrowth(k, explored.has_value()))
    explored = e;
  Advance(out, finite, recovering);
  CountStallsAndEmptyViews(k, phase, recovering, coverage);
  if (checkpoint) checkpoint(Save(k + 1));

  if (phase.done) return phase.stalled ? Termination::kConvergedStalled : Termination::kConverged;
  if (explored) {
    spdlog::info("step {}: {} ({:.1f} % of the surface seen)", k, ToString(*explored),
                 100.0 * coverage_map_.fraction());
    return explored;
  }
  if (recovering_steps_ >= max_recovering_steps_) {
    spdlog::warn("{} (after {} steps)", ToString(Termination::kEmptyView), recovering_steps_);
    return Termination::kEmptyView;
  }
  return CheckStuck(phase);
}

TourLoop::View TourLoop::RenderAndEvaluate() {
  View view;
  view.cam_from_world = CamFromWorld(q_, scene_.frame);
  views_.Render(view.cam_from_world, scene_.intrinsics, &frame_);
  view.J = CameraTwistFromQDot(q_, scene_.frame);
  entropy_.Evaluate(frame_, scene_.intrinsics, view.J, &er_);
  if (scene_.obstacles != nullptr) view.obstacle = scene_.obstacles->Evaluate(view.cam_from_world);
  return view;
}

StepInput TourLoop::ControlInput(const View& view) const {
  StepInput in;
  in.pose = q_;
  in.frame = scene_.frame;
  in.intrinsics = scene_.intrinsics;
  in.view = &frame_;
  in.grad_neg_entropy = er_.grad5;
  in.hess_neg_entropy = er_.hess5;
  in.obstacle_cost = view.obstacle.cost;
  in.grad_obstacle = view.J.transpose() * view.obstacle.grad6;  // dO/dq = cJc^T dO/dxi (Eq. 22)
  in.nearest_obstacle =
      view.obstacle.points > 0 ? view.obstacle.nearest : std::numeric_limits<double>::infinity();
  in.flow_metric = FlowMetric(frame_, scene_.intrinsics, view.J);
  in.eye_min = box_lo_;
  in.eye_max = box_hi_;
  in.objective =
      phases_.phase() == Phase::kMax ? Objective::kMaximiseEntropy : Objective::kMinimiseEntropy;
  in.velocity = velocity_;
  in.filtered_target = filtered_target_;
  in.flow_share = phases_.FlowShare();
  return in;
}

bool TourLoop::EscapeOrRejoin(StepInput* in) {
  const bool inside =
      scene_.obstacles != nullptr && in->nearest_obstacle < controller_options_.safety_distance;
  if (inside) {
    // Inside the safety margin (a start in dense geometry): escape towards the clearest of 26
    // directions (the nearest point farthest at the safety distance), a tenth of the safety
    // distance a step, never closer to a point than half the distance it had on entering the
    // margin (a fixed floor: no sequence of steps can creep through a surface).
    if (!std::isfinite(escape_floor_))
      escape_floor_ = 0.5 * in->nearest_obstacle;  // entering the margin
    const Eigen::Vector3d best =
        ClearestDirection(q_, in->nearest_obstacle, *scene_.obstacles, scene_.frame,
                          controller_options_.safety_distance, box_lo_, box_hi_);
    in->target_override = true;
    in->escape = true;
    in->escape_floor = escape_floor_;
    in->target.setZero();
    in->target.head<3>() = 0.1 * controller_options_.safety_distance * best;
  } else if (std::isfinite(escape_floor_)) {
    // Out of the margin: the escape's velocity (in scene units, not image speed) is dropped and
    // the camera's dynamics start again from rest.
    escape_floor_ = std::numeric_limits<double>::infinity();
    velocity_.setZero();
    filtered_target_.setZero();
    in->velocity.setZero();
    in->filtered_target.setZero();
  }
  return inside;
}

void TourLoop::KeepToBand(double floor, StepInput* in) const {
  if (std::isfinite(floor) && options_.style == Style::kWalk) {
    in->band_lo = floor + options_.walk.low;
    in->band_hi = floor + options_.walk.high;
  }
}

double TourLoop::AimAtGoal(StepInput* in) const {
  // Heading for the frontier goal: step 1's direction is the whole move left (eye, pan,
  // tilt together, so that the view turns as the eye travels), step 2 regulates it to C and
  // brakes in time: at most sqrt(2 a D) px for D px left, a the camera's max_accel (it stops
  // at the goal with the deceleration its dynamics allow).
  in->to_goal = true;
  in->goal = goal_.ToVector() - q_.ToVector();
  in->goal[3] = std::remainder(in->goal[3], 2 * M_PI);
  const double goal_remaining = std::sqrt(std::max(in->goal.dot(in->flow_metric * in->goal), 0.0));
  in->goal_flow = std::min(controller_options_.flow,
                           std::sqrt(2.0 * controller_options_.max_accel * goal_remaining));
  return goal_remaining;
}

StepOutput TourLoop::ControlWithRevisit(StepInput* in, bool inside) const {
  StepInput without_revisit;
  bool revisiting = false;
  if (revisit_ && !inside && phases_.phase() == Phase::kMax && !landmarks_.empty()) {
    // Stacked with the obstacles in the row of Eq. 17 (the same first-order law drives the
    // sum to zero): V pushes the eye away from the maxima already visited.
    const RevisitCost v = EvaluateRevisit(q_.eye, landmarks_, revisit_radius_);
    if (v.near > 0) {
      without_revisit = *in;
      revisiting = true;
      in->obstacle_cost += options_.revisit_weight * v.cost;
      in->grad_obstacle.head<3>() += options_.revisit_weight * v.grad;  // q = (eye, pan, tilt)
    }
  }
  StepOutput out = ControlStep(*in, controller_options_, scene_.obstacles);
  if (revisiting && phases_.in_phase() >= options_.window &&
      out.delta.dot(in->grad_neg_entropy) >= 0.0) {
    // For the first window of a maximisation phase the revisit term pushes the camera out of the
    // old maximum's basin; after that it is a preference among the ways up, never a reason to go
    // down: when the step it produces would not raise the entropy (to first order), it is dropped.
    out = ControlStep(without_revisit, controller_options_, scene_.obstacles);
  }
  return out;
}

void TourLoop::WarnIfInsideMargin(int k, const features::ObstacleCost& obstacle) {
  if (obstacle.points > 0 && obstacle.nearest < controller_options_.safety_distance &&
      !warned_close_) {
    // Inside dense geometry: the safety clamp keeps every step short until the eye is out.
    spdlog::warn(
        "step {}: the eye is {:.3g} from the nearest point, inside the safety distance {:.3g} ({} "
        "points "
        "within the obstacle radius): steps stay short until it is out",
        k, obstacle.nearest, controller_options_.safety_distance, obstacle.points);
    warned_close_ = true;
  }
}

StepOutput TourLoop::TurnToScan(StepInput* in) const {
  // Nothing to see, hence no gradient: turn towards the scan's centre, through the camera's
  // dynamics, braking and safety like any other step (ControlStep with a given target).
  const Pose5 facing = TurnTowards(q_, box_.Center(), scene_.frame, controller_options_.max_turn);
  const Eigen::Vector3d escape_translation = in->target.head<3>();  // non-zero only when escaping
  in->target_override = true;
  in->target = facing.ToVector() - q_.ToVector();
  if (in->escape) in->target.head<3>() = escape_translation;
  return ControlStep(*in, controller_options_, scene_.obstacles);
}

bool TourLoop::KeepFinite(StepOutput* out) const {
  // A step that is not finite (a degenerate view the safeguards missed) ends the tour at the
  // last finite pose.
  const bool finite = out->next.ToVector().allFinite() && std::isfinite(out->flow_mean) &&
                      std::isfinite(out->step_length);
  if (!finite) {
    out->next = q_;
    out->flow_mean = 0.0;
    out->step_length = 0.0;
  }
  return finite;
}

void TourLoop::KeepInBox(StepOutput* out) const {
  const Eigen::Vector3d unclamped = out->next.eye;
  out->next.eye =
      out->next.eye.cwiseMax(box_lo_.cwiseMin(q_.eye)).cwiseMin(box_hi_.cwiseMax(q_.eye));
  if (out->next.eye != unclamped) out->step_length = (out->next.eye - q_.eye).norm();
}

void TourLoop::FollowFloor(StepOutput* out) const {
  // Walking: the floor beneath the next eye may be lower or higher than the one beneath this
  // eye (a step, a slope, a scan's noise): the eye follows it into the band above it, by at
  // most a tenth of the band a step (a smooth climb or descent), where that keeps the safety
  // distance.
  const double next_floor = floor_map_.Floor(out->next.eye, options_.walk.step);
  if (!std::isfinite(next_floor)) return;
  const double h = floor_map_.Height(out->next.eye);
  const double lo = next_floor + options_.walk.low, hi = next_floor + options_.walk.high;
  const double rate = 0.1 * (options_.walk.high - options_.walk.low);
  const double dh = h < lo ? std::min(lo - h, rate) : h > hi ? -std::min(h - hi, rate) : 0.0;
  if (dh == 0.0) return;
  Pose5 moved = out->next;
  moved.eye += dh * scene_.frame.up;
  if (scene_.obstacles == nullptr || scene_.obstacles->Nearest(CamFromWorld(moved, scene_.frame)) >=
                                         controller_options_.safety_distance) {
    out->next = moved;
    out->step_length = (out->next.eye - q_.eye).norm();
  }
}

StepRecord TourLoop::Record(int k, const View& view, const StepInput& in, const StepOutput& out,
                            double coverage, bool recovering, bool to_goal, double goal_remaining,
                            double floor) {
  const features::ObstacleCost& obstacle = view.obstacle;
  StepRecord record;
  record.step = k;
  record.phase = phases_.phase();
  record.pose = q_;
  record.cam_from_world = view.cam_from_world;
  record.entropy = er_.entropy;
  record.obstacle_cost = obstacle.cost;
  record.obstacles = obstacle.points;
  record.nearest_obstacle = obstacle.points > 0
                                ? obstacle.nearest
                                : (scene_.obstacles ? scene_.obstacles->options().radius : 0.0);
  record.flow_mean = out.flow_mean;
  record.step_length = out.step_length;
  record.diagnostics = out.diagnostics;
  record.coverage = coverage;
  record.recovering = recovering;
  record.next_pose = out.next;
  record.to_goal = to_goal && !recovering;
  if (std::isfinite(floor)) record.above_floor = floor_map_.Height(q_.eye) - floor;
  record.goal_flow = goal_remaining;
  coverage_map_.Update(frame_, scene_.intrinsics, view.cam_from_world);
  record.surface_seen = coverage_map_.fraction();
  record.surface_seen_voxels = coverage_map_.seen();
  // Smoothness: this step's flow field against the last one's, its eye move against the last
  // one, its raw direction against the last one (in the image-motion metric).
  ReprojectionFlowField(frame_, scene_.intrinsics, view.cam_from_world,
                        CamFromWorld(out.next, scene_.frame), kFieldStride, &field_);
  if (has_previous_) {
    record.flow_cosine = FlowFieldCosine(last_field_, field_);
    record.move_angle = MoveAngle(q_.eye - previous_pose_.eye, out.next.eye - q_.eye);
  }
  const Matrix5d& M = in.flow_metric;
  const double a = out.direction.dot(M * out.direction),
               b = last_direction_.dot(M * last_direction_);
  if (a > 0 && b > 0)
    record.direction_cosine =
        std::clamp(out.direction.dot(M * last_direction_) / std::sqrt(a * b), -1.0, 1.0);
  return record;
}

TourLoop::PhaseStep TourLoop::AdvancePhase(const StepOutput& out, double coverage, bool recovering,
                                           bool to_goal, double goal_remaining) {
  if (coverage < options_.min_coverage && !to_goal) phases_.LeaveMinimisation();
  if (to_goal && goal_remaining < 0.5) {
    // At the goal (less than half a pixel of image motion left): maximise from here.
    phases_.LeaveMinimisation();
    ++summary_.goals_reached;
  }
  PhaseStep phase;
  phase.before = phases_.phase();
  const int switches_before = phases_.switches();
  // The convergence test reads the speed the control law asks for: with the camera's dynamics
  // the camera's own speed lags behind it (from rest it builds up over several steps).
  const double asked = controller_options_.dynamics ? out.target_flow : out.flow_mean;
  phases_.NoteFlow(out.flow_mean);
  phase.done =
      !recovering && phases_.Update(er_.entropy, asked, out.flow_mean, q_, &phase.stalled, to_goal);
  phase.switched = phases_.switches() != switches_before;
  phase.left_max = phase.before == Phase::kMax && phases_.phase() == Phase::kMin;
  return phase;
}

void TourLoop::NoteSwitch(const PhaseStep& phase, const Pose5& at, double entropy) {
  if (revisit_ && phase.left_max) {
    std::erase_if(landmarks_, [&](const Eigen::Vector3d& m) {
      return (m - at.eye).norm() < 0.5 * revisit_radius_;
    });
    landmarks_.push_back(at.eye);
    if (static_cast<int>(landmarks_.size()) > options_.revisit_memory)
      landmarks_.erase(landmarks_.begin());
    ++summary_.landmarks;
  }
  phase_lo_ = std::min(phase_lo_, entropy);
  phase_hi_ = std::max(phase_hi_, entropy);
  if (phase.switched) {
    switch_poses_.push_back(at);
    if (switch_poses_.size() > 4) switch_poses_.pop_front();
    phase_ranges_.emplace_back(phase_lo_, phase_hi_);
    if (phase_ranges_.size() > 4) phase_ranges_.pop_front();
    phase_lo_ = std::numeric_limits<double>::infinity();
    phase_hi_ = -std::numeric_limits<double>::infinity();
  }
}

std::optional<Termination> TourLoop::ChooseGoal(int k, const Pose5& from, const PhaseStep& phase) {
  if (!frontier_ || !phase.left_max) return std::nullopt;
  // Leaving a converged maximum: where next? (from the pose the step takes the camera to)
  const FrontierGoal g =
      FindFrontierGoal(from, scene_.frame, coverage_map_, render_view_, scene_.obstacles,
                       controller_options_.safety_distance, box_.min, box_.max, scene_.intrinsics,
                       controller_options_.flow, options_.frontier,
                       0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(k + 1), walkable_);
  if (!g.found) return Termination::kExploredNoGoal;
  has_goal_ = true;
  goal_ = g.pose;
  ++summary_.goals;
  spdlog::info(
      "step {}: heading for a view {:.3g} away that shows {} unseen surface voxels (about {:.0f} "
      "steps; "
      "{} of {} candidates free)",
      k, g.distance, g.gain, g.steps, g.free_candidates, options_.frontier.candidates);
  return std::nullopt;
}

std::optional<Termination> TourLoop::CheckCoverageGrowth(int k, bool explored) {
  if (!frontier_ || options_.explored_window <= 0 ||
      k + 1 - explored_mark_step_ < options_.explored_window) {
    return std::nullopt;
  }
  // The explored test's block is over: did the coverage map grow enough?
  const double gained = static_cast<double>(coverage_map_.seen() - explored_mark_seen_) /
                        static_cast<double>(std::max<std::size_t>(coverage_map_.total(), 1));
  explored_mark_step_ = k + 1;
  explored_mark_seen_ = coverage_map_.seen();
  if (gained < options_.explored_gain && !explored) return Termination::kExploredNoGain;
  return std::nullopt;
}

void TourLoop::Advance(const StepOutput& out, bool finite, bool recovering) {
  previous_pose_ = q_;
  has_previous_ = true;
  velocity_ = finite ? Vector5d(out.next.ToVector() - q_.ToVector()) : Vector5d::Zero();
  filtered_target_ =
      finite && out.filtered_target.allFinite() ? out.filtered_target : Vector5d::Zero();
  if (!recovering) last_direction_ = out.direction;
  std::swap(last_field_, field_);
  q_ = out.next;
}

void TourLoop::CountStallsAndEmptyViews(int k, const PhaseStep& phase, bool recovering,
                                        double coverage) {
  // Stalled steps in a row (--mode min) or stall-ended phases in a row (--mode alternate: a
  // stall switches the phase and clears the window; only a full window that did not stall
  // resets the count).
  if (phase.stalled) {
    ++stalls_in_a_row_;
  } else if (phases_.stall_window_full()) {
    stalls_in_a_row_ = 0;
  }
  if (recovering && recovering_steps_ == 0) {
    spdlog::warn(
        "step {}: the view is (almost) empty (coverage {:.2f} %): turning towards the scan", k,
        100.0 * coverage);
  }
  recovering_steps_ = recovering ? recovering_steps_ + 1 : 0;
}

ExplorerState TourLoop::Save(int next_step) const {
  ExplorerState next;
  next.next_step = next_step;
  next.pose = q_;
  next.start_eye = start_eye_;
  next.stalls_in_a_row = stalls_in_a_row_;
  next.recovering_steps = recovering_steps_;
  next.switch_poses.assign(switch_poses_.begin(), switch_poses_.end());
  next.phase_entropy_range = {phase_lo_, phase_hi_};
  next.phase_ranges.assign(phase_ranges_.begin(), phase_ranges_.end());
  next.landmarks = landmarks_;
  next.landmarks_total = summary_.landmarks;
  next.velocity = velocity_;
  next.filtered_target = filtered_target_;
  next.escape_floor = escape_floor_;
  next.coverage_bits = coverage_map_.ToHex();
  next.has_goal = has_goal_;
  next.goal = goal_;
  next.goals = summary_.goals;
  next.goals_reached = summary_.goals_reached;
  next.explored_mark_step = explored_mark_step_;
  next.explored_mark_seen = explored_mark_seen_;
  next.last_direction = last_direction_;
  next.has_previous = has_previous_;
  next.previous_pose = previous_pose_;
  phases_.Save(&next);
  return next;
}

std::optional<Termination> TourLoop::CheckStuck(const PhaseStep& phase) const {
  // Stuck in place: in min mode a stall ends the tour; in alternate mode, the poses at the
  // last four phase switches (two max-min cycles) all within the stall distance and turn of
  // each other mean the alternation no longer moves the camera.
  bool stuck = options_.mode == Mode::kMinimise && stalls_in_a_row_ >= 3 * options_.stall_window;
  bool unchanged = false;
  if (phase.switched) {
    stuck = switch_poses_.size() == 4;
    for (const Pose5& p : switch_poses_) {
      stuck = stuck && (p.eye - switch_poses_.front().eye).norm() < options_.stall_distance &&
              std::hypot(p.pan - switch_poses_.front().pan, p.tilt - switch_poses_.front().tilt) <
                  kStallTurn;
    }
    // Or the camera moves but the view never changes (a uniform scene, no gradient anywhere):
    // the entropy stayed within converge_bits through the last two max-min cycles.
    if (phase_ranges_.size() == 4) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const Eigen::Vector2d& r : phase_ranges_) {
        lo = std::min(lo, r.x());
        hi = std::max(hi, r.y());
      }
      unchanged = hi - lo <= options_.converge_bits;
    }
  }
  if (stuck) return Termination::kStalledCamera;
  if (unchanged) return Termination::kStalledView;
  return std::nullopt;
}

void TourLoop::Summarise() {
  summary_.phase_switches = phases_.switches();
  SummariseCoverage(coverage_map_, start_eye_, &summary_);
}

}  // namespace

ExplorerSummary Explorer::Run(const ExplorerState& state, const StepObserver& observer,
                              const std::atomic<bool>* stop, const StateObserver& checkpoint) {
  ExplorerSummary summary;
  summary.termination = Termination::kSteps;
  TourLoop loop(scene_, options_, surface_.get(), *floors_, state, &summary);
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = state.next_step; k < options_.steps; ++k) {
    if (stop != nullptr && stop->load()) {
      summary.termination = Termination::kInterrupted;
      summary.interrupted = true;
      break;
    }
    if (const std::optional<Termination> end = loop.Step(k, observer, checkpoint)) {
      summary.termination = *end;
      break;
    }
  }
  loop.Summarise();
  summary.control_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace autotour::control
