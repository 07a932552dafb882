#pragma once

// The explorer: the paper's whole navigation loop (Sec. 2-3). At every step it renders the view
// at the current 5-DOF pose q_k, evaluates the entropy task and the obstacle constraint, takes the
// hierarchical control step (controller.h: direction from Eq. 17/22, magnitude from the optical
// flow, Eq. 18-20/23) and alternates entropy maximisation and minimisation (Sec. 3.4) to make a
// long tour. Each finished step is handed to an observer (the tour recorder writes the outputs).

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/control/auto_start.h"
#include "autotour/control/controller.h"
#include "autotour/control/frontier.h"
#include "autotour/core/enum_names.h"
#include "autotour/features/coverage.h"
#include "autotour/features/entropy.h"
#include "autotour/features/floor_map.h"
#include "autotour/features/obstacle.h"
#include "autotour/render/frame.h"
#include "autotour/render/lod_traversal.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::control {

// Each enum's names (the config file, the CLI, the outputs) are its table below: ToString writes
// them, Parse<Enum> reads them back (nullopt for any other string), NameList / JoinNames list them.

// The entropy task (--mode, config "mode").
enum class Mode { kMaximise, kMinimise, kAlternate };
inline constexpr EnumName<Mode> kModeNames[] = {
    {Mode::kMaximise, "max"}, {Mode::kMinimise, "min"}, {Mode::kAlternate, "alternate"}};
const char* ToString(Mode mode);
std::optional<Mode> ParseMode(std::string_view name);
// The phase of a step: "max" / "min" (metrics.csv's phase column, the checkpoint).
enum class Phase { kMax, kMin };
inline constexpr EnumName<Phase> kPhaseNames[] = {{Phase::kMax, "max"}, {Phase::kMin, "min"}};
const char* ToString(Phase phase);
std::optional<Phase> ParsePhase(std::string_view name);
// How the leave half of an alternate tour's cycle (phase "min") leaves a converged maximum: by
// minimising the entropy (the paper, Sec. 3.4), or by heading for the viewpoint the frontier
// search chooses, the one that sees the most surface not seen yet (frontier.h; the default).
enum class Leave { kFrontier, kEntropy };
inline constexpr EnumName<Leave> kLeaveNames[] = {{Leave::kFrontier, "frontier"},
                                                  {Leave::kEntropy, "entropy"}};
const char* ToString(Leave leave);
std::optional<Leave> ParseLeave(std::string_view name);
// How the camera moves: flying anywhere in free space (the paper), or walking: the eye stays in a
// band of heights above the floor beneath it (features/floor_map.h), as a person visiting a
// building sees it (issue 19).
enum class Style { kFly, kWalk };
inline constexpr EnumName<Style> kStyleNames[] = {{Style::kFly, "fly"}, {Style::kWalk, "walk"}};
const char* ToString(Style style);
std::optional<Style> ParseStyle(std::string_view name);
struct WalkOptions {
  double low = 1.2;   // the eye at least this far above the floor beneath it, scene units
  double high = 1.9;  // and at most this far
  // A column's lowest surface at most this far above the scan's main floor is the floor there (a
  // step, a platform); higher, it is furniture standing on the main floor (features/floor_map.h).
  double step = 0.5;
};
struct ExplorerOptions {
  Mode mode = Mode::kAlternate;
  int steps = 500;               // control steps to run
  ControllerOptions controller;  // step 1 / step 2 (controller.h)
  // Convergence of a maximisation phase: the entropy gained over the last `window` steps is
  // below `converge_bits` and the camera slowed down (mean flow below half of C), or the entropy
  // has not risen over the last window after `patience` windows at full speed.
  int window = 15;
  double converge_bits = 0.02;
  int patience = 8;
  // Confinement of a maximisation phase (Sec. 3.4: "the optical flow is confined in order to spend
  // more time in rich information parts"): once the phase has converged, the camera comes to rest
  // there (step 2 asks for no motion, the dynamics brake at max_accel) before the phase switches
  // (or a --mode max tour ends): until the mean flow over the last window is below C/3 and the
  // last step's below C/10, or for settle_steps steps at most. 0 = switch at once (the paper).
  int settle_steps = 60;
  // A minimisation phase lasts until the entropy fell by `leave_bits` below the maximum it left,
  // or `max_min_steps` steps, whichever first (then maximisation starts again).
  double leave_bits = 0.5;
  int max_min_steps = 60;
  // Stall: the eye moved less than `stall_distance` (scene units) over `stall_window` steps while
  // the view's entropy did not change by more than converge_bits: the tour stops (--mode max
  // converged) or, in alternate mode, is recorded as stalled and the phase is switched.
  int stall_window = 40;
  double stall_distance = 0.05;
  // Minimisation drives the view towards empty space (white background has the lowest entropy):
  // a minimisation phase ends as soon as the scene covers less than this fraction of the view.
  double min_coverage = 0.5;
  // The eye stays inside the scan's bounding box grown by this fraction of its diagonal.
  double box_margin = 0.05;
  // Revisit repulsion (alternate mode; beyond the paper, which has no memory of where it has
  // been): the eye of every converged maximum becomes a landmark, and in later maximisation phases
  // the cost V = revisit_weight * sum_j (1 - d_j^2 / R^2)^2 over the landmarks closer than
  // R = revisit_radius is added to the obstacle row of Eq. 17, so the camera seeks a new maximum
  // instead of returning to the last one. revisit_radius 0 = 15 % of the scan's diagonal;
  // revisit_weight 0 turns it off (the paper's alternation). Only the last `revisit_memory`
  // landmarks are kept (a new one closer than R/2 to an old one replaces it), so that a region
  // full of old maxima does not push the camera out of the scan.
  double revisit_radius = 0.0;
  double revisit_weight = 1.0;
  int revisit_memory = 4;
  Style style = Style::kFly;
  WalkOptions walk;
  // The leave phase of --mode alternate (Leave) and its frontier search.
  Leave leave = Leave::kFrontier;
  FrontierOptions frontier;
  // Explored (alternate mode): the tour ends ("explored") when the frontier search finds no
  // viewpoint that would add surface, or when the coverage map gained less than explored_gain
  // (a fraction of the scan's surface voxels) over a block of explored_window steps (0 = never).
  int explored_window = 400;
  double explored_gain = 0.005;
  int threads = 0;  // rendering threads (0 = all)
  features::EntropyOptions entropy;
  features::CoverageOptions coverage;  // the coverage map (features/coverage.h)
  render::RenderOptions render;
  render::LodOptions lod;  // used when the scene has an octree (Scene::lod)
  bool Check(std::string* why) const;
};

// What the explorer explores: the scan and how to look at it. The cloud (or octree) and the
// obstacle field must outlive the explorer.
struct Scene {
  const PointCloud* cloud = nullptr;  // every point, rendered brute force (--no-lod), or
  const Octree* lod = nullptr;        // the LOD octree (used when set)
  double spacing = 0.0;               // median point spacing (EstimateSpacing)
  const features::ObstacleField* obstacles = nullptr;
  CameraFrame frame;  // world up
  Intrinsics intrinsics;
};

// Renders views of a scene as the explorer does: through the LOD octree when the scene has one,
// else every point (brute force). Keeps the renderers (and their buffers) between views.
class SceneRenderer {
 public:
  SceneRenderer(const Scene& scene, const render::RenderOptions& render,
                const render::LodOptions& lod);
  void Render(const Rigid3& cam_from_world, const Intrinsics& intrinsics, render::Frame* frame);

 private:
  const Scene& scene_;
  render::SplatRenderer splat_;
  render::LodRenderer lod_;
};

// Everything known about one step (one line of metrics.csv, one pose of trajectory.tum).
struct StepRecord {
  int step = 0;
  Phase phase = Phase::kMax;
  Pose5 pose;  // q_k, the pose the view was rendered at
  Rigid3 cam_from_world;
  double entropy = 0.0;  // bits
  double obstacle_cost = 0.0;
  std::int64_t obstacles = 0;     // scan points within the obstacle radius
  double nearest_obstacle = 0.0;  // scene units
  double flow_mean = 0.0;         // mean optical flow (px) between this view and the next
  double step_length = 0.0;       // |delta eye| (scene units) of the step taken from here
  double coverage = 0.0;          // fraction of the view showing the scene (points or fills)
  bool recovering = false;        // the view was (almost) empty: turning back to the scan
  // Smoothness (control/smoothness.h): the cosine between the flow field of the step from here
  // and that of the step before (NaN at the first step or where a field is empty), the angle
  // between this step's eye move and the previous one (radians, NaN when either is zero), and the
  // M-cosine between this step's raw step-1 direction and the previous step's (how noisy the
  // direction is from step to step, before the dynamics; NaN when either is zero).
  double flow_cosine = std::numeric_limits<double>::quiet_NaN();
  double move_angle = std::numeric_limits<double>::quiet_NaN();
  double direction_cosine = std::numeric_limits<double>::quiet_NaN();
  Pose5 next_pose;  // q_{k+1}, the pose the step took the camera to
  // The coverage map after this step's view (features/coverage.h): the fraction of the scan's
  // surface voxels seen so far within the reach, and their count.
  double surface_seen = 0.0;
  std::int64_t surface_seen_voxels = 0;
  // The leave phase is heading for a frontier goal (ExplorerOptions::leave), which is this far
  // from the pose in image terms (px of optical flow of the whole remaining move; 0 otherwise).
  bool to_goal = false;
  double goal_flow = 0.0;
  // The eye's height above the floor beneath it (features/floor_map.h; NaN where the scan has no
  // surface below within two columns).
  double above_floor = std::numeric_limits<double>::quiet_NaN();
  StepDiagnostics diagnostics;  // what step 1 / step 2 did (damping, fallback, clamps)
};

// The revisit cost V at an eye (ExplorerOptions::revisit_radius) and its gradient dV/d eye
// (world frame; unweighted): V = sum_j (1 - d_j^2 / R^2)^2 over the landmarks with d_j < R, a
// bump of height 1 at each landmark that vanishes with its gradient at d = R.
struct RevisitCost {
  double cost = 0.0;
  Eigen::Vector3d grad = Eigen::Vector3d::Zero();
  int near = 0;  // landmarks closer than R
};
RevisitCost EvaluateRevisit(const Eigen::Vector3d& eye,
                            const std::vector<Eigen::Vector3d>& landmarks, double radius);

// Why a tour ended. Its name (ToString) is summary.json's "termination" and is logged; the names
// are a contract (docs/outputs.md; `explore --resume` reads them back with ParseTermination).
enum class Termination {
  kSteps,             // all the steps done
  kConverged,         // --mode max: the maximisation converged
  kConvergedStalled,  // --mode max: the eye and the view stopped changing before it converged
  kStalledCamera,     // the poses at the last four phase switches within the stall bounds (or
                      // --mode min: 3 stall windows of stalled steps in a row)
  kStalledView,       // the entropy within converge_bits through the last four phases
  kExploredNoGoal,    // the frontier search found no free viewpoint showing unseen surface
  kExploredNoGain,    // the coverage gained less than explored_gain over explored_window steps
  kEmptyView,         // the view stayed (almost) empty even facing the scan
  kNumericalFailure,  // a control step that was not finite (the tour stops at the last finite pose)
  kInterrupted,       // the stop flag (Ctrl-C)
};
inline constexpr EnumName<Termination> kTerminationNames[] = {
    {Termination::kSteps, "steps"},
    {Termination::kConverged, "converged"},
    {Termination::kConvergedStalled, "converged (stalled: the view stopped changing)"},
    {Termination::kStalledCamera, "stalled: the camera stopped moving in both phases"},
    {Termination::kStalledView, "stalled: the view stopped changing in both phases"},
    {Termination::kExploredNoGoal, "explored: no free viewpoint within reach shows unseen surface"},
    {Termination::kExploredNoGain, "explored: the coverage stopped growing"},
    {Termination::kEmptyView,
     "empty view: the scan covers less than 1 % of the view even facing it"},
    {Termination::kNumericalFailure, "numerical failure: the control step was not finite"},
    {Termination::kInterrupted, "interrupted"},
};
const char* ToString(Termination termination);
// The termination named `name` (ToString's inverse), nullopt for any other string.
std::optional<Termination> ParseTermination(std::string_view name);

struct ExplorerSummary {
  int steps = 0;          // steps done
  int landmarks = 0;      // converged maxima that became landmarks (revisit repulsion)
  int goals = 0;          // frontier goals chosen (leave phases heading for one)
  int goals_reached = 0;  // of which the camera reached
  Termination termination = Termination::kSteps;
  bool interrupted = false;
  int phase_switches = 0;
  double control_seconds = 0.0;  // wall time of the loop (steps_per_second = steps / this)
  // The coverage map at the end: the centres of the surface voxels seen and not seen; and the
  // surface near the start: the voxels within the coverage reach of the start's eye, and of which
  // seen.
  std::vector<Eigen::Vector3d> surface_seen, surface_unseen;
  std::int64_t near_start_voxels = 0, near_start_seen = 0;
};

// The coverage map's part of the summary at the end of a tour from `start_eye`: the centres of
// the voxels seen and not seen, and the surface near the start (within the reach).
void SummariseCoverage(const features::CoverageMap& map, const Eigen::Vector3d& start_eye,
                       ExplorerSummary* summary);

// Called after every step with the record and the frame the step saw (valid only during the call).
using StepObserver = std::function<void(const StepRecord&, const render::Frame&)>;

// The explorer's loop state between two steps: everything the next step depends on besides the
// scene and the options (the renderer and the entropy evaluator keep no state across steps). A
// tour continued from the state after step k gives the same steps k + 1, ... as the uninterrupted
// tour (the checkpoint of `autotour explore --resume`, tour/checkpoint.h).
struct ExplorerState {
  int next_step = 0;                                    // the step to take next (= steps done)
  Pose5 pose;                                           // q_{next_step}
  Eigen::Vector3d start_eye = Eigen::Vector3d::Zero();  // the eye of q_0
  int stalls_in_a_row = 0;
  // The phase machine (Sec. 3.4) and its history windows, oldest first.
  Phase phase = Phase::kMax;
  int phase_switches = 0, in_phase = 0;
  double max_seen = -1e300, left_at = 0.0;
  int settling = -1;                 // steps the camera has been coming to rest (-1: not)
  std::vector<double> actual_flows;  // the flow of the last steps (settling test)
  std::vector<double> entropies, flows;
  std::vector<Eigen::Vector3d> eyes;
  std::vector<Eigen::Vector2d> angles;  // (pan, tilt)
  int recovering_steps = 0;             // steps in a row that saw an (almost) empty view
  std::vector<Pose5> switch_poses;      // poses at the last (up to 4) phase switches, oldest first
  // The entropy range (lo, hi) of the current phase so far and of the last (up to 4) phases.
  Eigen::Vector2d phase_entropy_range{std::numeric_limits<double>::infinity(),
                                      -std::numeric_limits<double>::infinity()};
  std::vector<Eigen::Vector2d> phase_ranges;
  std::vector<Eigen::Vector3d> landmarks;  // revisit landmarks, oldest first
  int landmarks_total = 0;                 // maxima that became landmarks so far
  // The camera's dynamics (controller.h): its velocity, the dq of the last step; the last raw
  // step-1 direction; and the pose before `pose` (the flow field of the last step is rendered
  // again from it on resume), when there was one.
  Vector5d velocity = Vector5d::Zero();
  Vector5d filtered_target = Vector5d::Zero();
  Vector5d last_direction = Vector5d::Zero();
  bool has_previous = false;
  Pose5 previous_pose;
  // Escape steps never come closer to a point than this: half the nearest distance the eye had
  // when it entered the safety margin (+inf outside the margin).
  double escape_floor = std::numeric_limits<double>::infinity();
  // The coverage map's bits (CoverageMap::ToHex; empty: nothing seen yet).
  std::string coverage_bits;
  // The frontier goal the leave phase is heading for, and the counts so far.
  bool has_goal = false;
  Pose5 goal;
  int goals = 0, goals_reached = 0;
  // The explored test's block: the step it started at and the voxels seen then.
  int explored_mark_step = 0;
  std::int64_t explored_mark_seen = 0;
};

// Called after every step, after the StepObserver, with the state the next step starts from.
using StateObserver = std::function<void(const ExplorerState&)>;

class Explorer {
 public:
  // Throws InputError when the options are invalid.
  Explorer(const Scene& scene, const ExplorerOptions& options);
  // Runs up to options.steps steps from `start`, calling `observer` after each; stops early when
  // *stop becomes true (Ctrl-C: termination "interrupted") or the tour converges/stalls.
  ExplorerSummary Run(const Pose5& start, const StepObserver& observer,
                      const std::atomic<bool>* stop = nullptr);
  // Continues a tour from a saved state (steps state.next_step .. options.steps - 1), calling
  // `checkpoint` (if set) after each step with the state the next one starts from.
  ExplorerSummary Run(const ExplorerState& state, const StepObserver& observer,
                      const std::atomic<bool>* stop, const StateObserver& checkpoint);
  // The state a tour from `start` begins with.
  ExplorerState InitialState(const Pose5& start) const;
  // Renders the view at cam_from_world as the loop does (to re-render frames lost by a kill).
  void RenderView(const Rigid3& cam_from_world, render::Frame* frame) const;
  void RenderView(const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                  render::Frame* frame) const;
  // The scan's surface voxels the coverage map counts (built with the explorer).
  const features::SurfaceVoxels& surface() const { return *surface_; }
  // The automatic start (auto_start.h): a free pose inside the scan whose view is the richest of
  // the candidates'. Throws InputError when the options are invalid.
  StartChoice ChooseStart(const AutoStartOptions& options) const;
  // The fraction of them a 360-degree pan at `at` sees (`views` views at the pose's tilt, pan
  // evenly around): the reference a tour's coverage is compared with.
  double PanCoverage(const Pose5& at, int views = 12) const;

 private:
  Scene scene_;
  ExplorerOptions options_;
  std::shared_ptr<const features::SurfaceVoxels> surface_;
  // Its columns along up (the floor beneath an eye: the walk style, the automatic start).
  std::shared_ptr<const features::FloorMap> floors_;
};

}  // namespace autotour::control
