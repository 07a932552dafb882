#include "autotour/control/explorer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "autotour/cloud/spacing.h"
#include "autotour/control/control_test_scenes.h"
#include "autotour/control/smoothness.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::control {
namespace {

// The paper's lab (Fig. 4): white walls and posters. Starting in front of a bare stretch of wall,
// entropy maximisation must bring posters into view.
TEST(Explorer, MaximisationBringsThePostersIntoView) {
  synth::RoomOptions ro;
  ro.furniture = false;
  ro.spacing = 0.03;
  const PointCloud room = synth::MakeRoom(ro);
  const double spacing = EstimateSpacing(room).median;
  features::ObstacleOptions oo;
  const features::ObstacleField obstacles(room, oo);
  Scene scene;
  scene.cloud = &room;
  scene.spacing = spacing;
  scene.obstacles = &obstacles;
  scene.frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  scene.intrinsics = Intrinsics::FromFov(160, 120, 60);
  ExplorerOptions o;
  o.mode = Mode::kMaximise;
  o.steps = 120;
  Explorer explorer(scene, o);
  Pose5 start;
  start.eye = {3.5, 1.2, 1.4};
  start.pan = -M_PI / 2 + 0.35;  // facing the y = 0 wall, between posters
  std::vector<StepRecord> records;
  const ExplorerSummary s =
      explorer.Run(start, [&](const StepRecord& r, const render::Frame&) { records.push_back(r); });
  ASSERT_GT(s.steps, 5);
  const double e0 = records.front().entropy, e1 = records.back().entropy;
  std::printf("lab: %d steps, entropy %.3f -> %.3f bits, termination %s\n", s.steps, e0, e1,
              ToString(s.termination));
  EXPECT_GT(e1, e0 + 0.3);
  for (const StepRecord& r : records) {
    // Never roll: the camera x axis (first row of R) stays horizontal.
    EXPECT_NEAR(r.cam_from_world.rotation.row(0).dot(Eigen::Vector3d::UnitZ()), 0.0, 1e-9);
    EXPECT_GT(r.nearest_obstacle, 0.0);
  }
}

// The same tour through the LOD octree (no PointCloud in the scene, obstacles from the octree):
// it behaves like the tour over every point (the renders and the obstacle cost are the same up to
// the LOD's subsampling far away).
TEST(Explorer, TheLodOctreeGivesTheSameTour) {
  synth::RoomOptions ro;
  ro.furniture = false;
  ro.spacing = 0.03;
  const PointCloud room = synth::MakeRoom(ro);
  const double spacing = EstimateSpacing(room).median;
  OctreeOptions too;
  too.leaf_points = 2000;
  const Octree tree = Octree::Build(room, spacing, too);
  features::ObstacleOptions oo;
  const features::ObstacleField cloud_obstacles(room, oo), tree_obstacles(tree, oo);
  ExplorerOptions o;
  o.mode = Mode::kMaximise;
  o.steps = 120;
  Pose5 start;
  start.eye = {3.5, 1.2, 1.4};
  start.pan = -M_PI / 2 + 0.35;
  std::vector<StepRecord> a, b;
  for (const bool lod : {false, true}) {
    Scene scene;
    scene.cloud = lod ? nullptr : &room;
    scene.lod = lod ? &tree : nullptr;
    scene.spacing = spacing;
    scene.obstacles = lod ? &tree_obstacles : &cloud_obstacles;
    scene.frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
    scene.intrinsics = Intrinsics::FromFov(160, 120, 60);
    std::vector<StepRecord>& records = lod ? b : a;
    Explorer(scene, o).Run(
        start, [&](const StepRecord& r, const render::Frame&) { records.push_back(r); });
  }
  ASSERT_GT(a.size(), 5u);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_NEAR(a.front().entropy, b.front().entropy, 0.05);
  EXPECT_NEAR(a.front().obstacle_cost, b.front().obstacle_cost,
              1e-6 * (1 + a.front().obstacle_cost));
  EXPECT_GT(b.back().entropy, b.front().entropy + 0.1);  // the LOD tour finds the posters too
}

}  // namespace
}  // namespace autotour::control

namespace autotour::control {
namespace {

using testing::Corridor;
using testing::TestScene;

// Paper Fig. 6-7: the camera passes the pillars without ever coming closer than the safety
// distance, and the obstacle count falls as it moves away from the pillar it starts next to.
TEST(Explorer, CorridorWithPillarsKeepsTheSafetyDistance) {
  TestScene s(Corridor());
  ExplorerOptions o;
  o.mode = Mode::kAlternate;
  o.steps = 250;
  o.controller.safety_distance = 0.3;
  Pose5 start;
  start.eye = {2.85, 0.3, 1.5};  // 0.45 m from the pillar surface (its axis at x = 3.5)
  start.pan = 0.0;
  std::vector<StepRecord> records;
  Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
    records.push_back(r);
  });
  ASSERT_GT(records.size(), 50u);
  double closest = 1e9;
  for (const StepRecord& r : records) {
    if (r.obstacles > 0) closest = std::min(closest, r.nearest_obstacle);
    EXPECT_NEAR(r.cam_from_world.rotation.row(0).dot(Eigen::Vector3d::UnitZ()), 0.0, 1e-9);
  }
  std::printf(
      "corridor: %zu steps, closest approach %.3f m, obstacles %lld -> %lld (after 20 steps)\n",
      records.size(), closest, static_cast<long long>(records.front().obstacles),
      static_cast<long long>(records[20].obstacles));
  EXPECT_GE(closest, 0.3 - 1e-6);
  EXPECT_LT(records[20].obstacles, records.front().obstacles);
}

using autotour::testing::CoefficientOfVariation;

// Paper Fig. 8: with flow regulation the mean optical flow per step is nearly constant in the
// minimisation phase and clearly steadier than without. With the camera's dynamics the flow
// builds up from rest at max_accel px/step^2 first (the first 10 steps are left out), and where
// step 2's target is not C (a bound of one step, max_turn or max_step, cuts it, or the flow is
// too nonlinear in the step for step 2's one correction) the flow follows the target smoothly:
// the regulation is judged on the steps whose target is C and whose last step's flow was within
// max_accel of it (elsewhere the flow is on its way there, by design). `--flow off` is the paper's
// uncontrolled step (no step 2, no dynamics).
TEST(Explorer, FlowRegulationKeepsTheVisualSpeedConstant) {
  TestScene s(Corridor());
  Pose5 start;
  start.eye = {1.0, 0.0, 1.5};
  auto run = [&](bool flow_off, std::vector<double>* reached) {
    ExplorerOptions o;
    o.mode = Mode::kMinimise;
    o.steps = 80;
    o.controller.flow_off = flow_off;
    std::vector<double> flows;
    int clamped = 0, safety = 0, recovering = 0;
    Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
      flows.push_back(r.flow_mean);
      // Steady steps: the target is C and the last step's flow was within max_accel of it.
      const double C = o.controller.flow;
      if (reached != nullptr && r.step >= 10 &&
          std::abs(r.diagnostics.target_flow - C) < 0.05 * C &&
          std::abs(flows[flows.size() - 2] - C) <= o.controller.max_accel) {
        reached->push_back(r.flow_mean);
      }
      clamped += r.diagnostics.flow_clamped;
      safety += r.diagnostics.safety_clamped;
      recovering += r.recovering;
    });
    std::printf("flow_off=%d: %zu steps, %d bound-clamped, %d safety-clamped, %d recovering\n",
                flow_off, flows.size(), clamped, safety, recovering);
    return flows;
  };
  std::vector<double> reached;
  const std::vector<double> regulated = run(false, &reached), raw = run(true, nullptr);
  const double cv_on = CoefficientOfVariation(reached), cv_all = CoefficientOfVariation(regulated),
               cv_off = CoefficientOfVariation(raw);
  const double mean_on = std::accumulate(reached.begin(), reached.end(), 0.0) / reached.size();
  std::printf(
      "flow CoV: regulated %.3f over the %zu steps that reached C (mean %.2f px), %.3f over all; "
      "--flow off %.3f\n",
      cv_on, reached.size(), mean_on, cv_all, cv_off);
  EXPECT_GE(reached.size(), 40u);
  EXPECT_NEAR(mean_on, 3.0, 0.15);
  EXPECT_LE(cv_on, 0.1);
  EXPECT_LT(cv_on, 0.5 * cv_off);
  EXPECT_LE(cv_all, 0.3);
  // No jump: the flow changes by about max_accel (0.5 px) a step at most (more only where the view
  // itself changes fast).
  std::vector<double> changes;
  for (std::size_t k = 1; k < regulated.size(); ++k)
    changes.push_back(std::abs(regulated[k] - regulated[k - 1]));
  std::sort(changes.begin(), changes.end());
  EXPECT_LE(changes[changes.size() / 2], 0.1);
  EXPECT_LE(changes.back(), 1.5);
}

TEST(Revisit, GradientMatchesFiniteDifferences) {
  const std::vector<Eigen::Vector3d> landmarks = {{0, 0, 0}, {0.5, 0.2, -0.1}, {3, 3, 3}};
  const double radius = 0.8;
  for (const Eigen::Vector3d& eye :
       {Eigen::Vector3d(0.3, 0.1, 0.05), Eigen::Vector3d(-0.4, 0.2, 0.3),
        Eigen::Vector3d(0.7, 0.5, 0.0)}) {
    const RevisitCost c = EvaluateRevisit(eye, landmarks, radius);
    EXPECT_GT(c.near, 0);
    const Eigen::VectorXd fd =
        ::autotour::testing::NumericJacobian(
            [&](const Eigen::VectorXd& e) {
              return Eigen::VectorXd::Constant(1, EvaluateRevisit(e, landmarks, radius).cost);
            },
            Eigen::VectorXd(eye), 1e-6)
            .row(0)
            .transpose();
    EXPECT_THAT(Eigen::VectorXd(c.grad), ::autotour::testing::EigenNear(fd, 1e-7));
  }
  // Height 1 at a landmark, 0 (with a zero gradient) from the radius on.
  EXPECT_DOUBLE_EQ(EvaluateRevisit({0, 0, 0}, {{0, 0, 0}}, radius).cost, 1.0);
  const RevisitCost far = EvaluateRevisit({0.8, 0, 0}, {{0, 0, 0}}, radius);
  EXPECT_EQ(far.near, 0);
  EXPECT_EQ(far.cost, 0.0);
}

// A closed box of one uniform colour: the entropy has no gradient anywhere, the camera cannot
// move in either phase, and the alternate tour must say it stalled rather than run in place.
TEST(Explorer, AUniformClosedBoxStallsAndSaysSo) {
  PointCloud c;
  synth::AddBox({-2, -2, -1}, {2, 2, 2}, 0.03, synth::Solid({0.5f, 0.5f, 0.5f}), 1, &c);
  TestScene s(std::move(c));
  ExplorerOptions o;
  o.mode = Mode::kAlternate;
  o.steps = 1000;
  Pose5 start;
  start.eye = {0.0, 0.0, 0.5};
  int steps = 0;
  const ExplorerSummary summary =
      Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
        ++steps;
        ASSERT_TRUE(r.pose.eye.allFinite());
      });
  std::printf("uniform box: %d steps, termination '%s', %d phase switches\n", steps,
              ToString(summary.termination), summary.phase_switches);
  // (The frontier leave phases turn the camera to the box's unseen faces, two cycles of about
  // 250 steps; with the paper's entropy leave it stalls within 400.)
  EXPECT_LT(summary.steps, 700);
  EXPECT_THAT(summary.termination,
              ::testing::AnyOf(Termination::kStalledCamera, Termination::kStalledView))
      << ToString(summary.termination);
}

}  // namespace
}  // namespace autotour::control

namespace autotour::control {
namespace {

// The state after step k (the checkpoint of --resume) continues the tour exactly: the same poses,
// bit for bit, as the uninterrupted run, through phase switches (alternate mode).
TEST(Explorer, RunFromASavedStateContinuesTheSameTour) {
  synth::RoomOptions ro;
  ro.spacing = 0.04;
  const PointCloud room = synth::MakeRoom(ro);
  const features::ObstacleField obstacles(room, features::ObstacleOptions{});
  Scene scene;
  scene.cloud = &room;
  scene.spacing = EstimateSpacing(room).median;
  scene.obstacles = &obstacles;
  scene.frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  scene.intrinsics = Intrinsics::FromFov(80, 60, 60);
  ExplorerOptions o;
  o.steps = 150;
  o.window = 8;
  o.max_min_steps = 20;
  const Explorer explorer(scene, o);
  Pose5 start;
  start.eye = {1.0, 2.5, 1.6};
  std::vector<StepRecord> full;
  std::vector<ExplorerState> states;
  Explorer(scene, o).Run(
      explorer.InitialState(start),
      [&](const StepRecord& r, const render::Frame&) { full.push_back(r); }, nullptr,
      [&](const ExplorerState& s) { states.push_back(s); });
  ASSERT_EQ(full.size(), 150u);
  ASSERT_EQ(states.size(), 150u);
  EXPECT_GE(states.back().phase_switches, 2);  // the windows were cleared and refilled
  for (const int k : {0, 31, 62, 120}) {
    const ExplorerState& s = states[static_cast<std::size_t>(k)];
    ASSERT_EQ(s.next_step, k + 1);
    std::vector<StepRecord> rest;
    const ExplorerSummary summary = Explorer(scene, o).Run(
        s, [&](const StepRecord& r, const render::Frame&) { rest.push_back(r); }, nullptr, nullptr);
    EXPECT_EQ(summary.steps, 150);
    ASSERT_EQ(rest.size(), full.size() - (k + 1));
    for (std::size_t i = 0; i < rest.size(); ++i) {
      const StepRecord& a = full[k + 1 + i];
      const StepRecord& b = rest[i];
      ASSERT_EQ(a.step, b.step);
      ASSERT_EQ(a.pose.ToVector(), b.pose.ToVector()) << "step " << a.step;
      ASSERT_EQ(a.phase, b.phase);
      ASSERT_EQ(a.entropy, b.entropy);
    }
  }
}

}  // namespace
}  // namespace autotour::control

namespace autotour::control {
namespace {

// Smoothness (docs/control.md, "Smooth motion"): the tour of a furnished room never turns back
// from one step to the next and its image keeps moving the same way. Without the camera's
// dynamics (the paper's Eq. 24: every step as it comes) the same tour shakes.
TEST(Explorer, AlternateTourIsSmoothAndShakesWithoutTheDynamics) {
  synth::RoomOptions ro;
  ro.spacing = 0.03;
  const TestScene s{synth::MakeRoom(ro)};
  const Scene& scene = s.scene;
  Pose5 start;
  start.eye = {1.0, 2.5, 1.6};
  auto run = [&](bool dynamics) {
    ExplorerOptions o;
    o.mode = Mode::kAlternate;
    o.steps = 400;
    o.controller.dynamics = dynamics;
    SmoothnessTracker t;
    Explorer(scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
      t.Add(r.pose.eye, AxesInWorld(r.pose, scene.frame).forward, r.flow_cosine);
    });
    const SmoothnessFigures f = t.Figures();
    std::printf(
        "dynamics %d: eye turn-backs %.3f (%d pairs), view %.3f, flow cosine median %.3f, %.3f "
        "below 0\n",
        dynamics, f.eye_turn_back, f.eye_pairs, f.view_turn_back, f.flow_cosine_median,
        f.flow_cosine_negative);
    return f;
  };
  const SmoothnessFigures smooth = run(true), shaky = run(false);
  EXPECT_GT(smooth.eye_pairs, 200);
  EXPECT_LE(smooth.eye_turn_back, 0.02);
  EXPECT_LE(smooth.view_turn_back, 0.02);
  EXPECT_GE(smooth.flow_cosine_median, 0.8);
  EXPECT_LE(smooth.flow_cosine_negative, 0.03);
  EXPECT_GT(shaky.eye_turn_back, 0.2);
}

// Confinement (Sec. 3.4): a maximisation phase ends with the camera at rest, not crossing the
// maximum at full speed: the mean flow of the last window before convergence is at most C/3.
TEST(Explorer, MaximisationComesToRestAtTheMaximum) {
  synth::RoomOptions ro;
  ro.furniture = false;
  ro.spacing = 0.03;
  const PointCloud room = synth::MakeRoom(ro);
  TestScene s{PointCloud(room)};
  ExplorerOptions o;
  o.mode = Mode::kMaximise;
  o.steps = 400;
  Pose5 start;
  start.eye = {3.5, 1.2, 1.4};
  start.pan = -M_PI / 2 + 0.35;
  std::vector<double> flows;
  const ExplorerSummary summary =
      Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
        flows.push_back(r.flow_mean);
      });
  ASSERT_THAT(summary.termination,
              ::testing::AnyOf(Termination::kConverged, Termination::kConvergedStalled))
      << ToString(summary.termination);
  ASSERT_GE(flows.size(), static_cast<std::size_t>(o.window));
  double last = 0, peak = 0;
  for (std::size_t i = flows.size() - o.window; i < flows.size(); ++i) last += flows[i] / o.window;
  for (double f : flows) peak = std::max(peak, f);
  std::printf("max phase: %zu steps, peak flow %.2f px, mean flow of the last window %.3f px\n",
              flows.size(), peak, last);
  EXPECT_LE(last, o.controller.flow / 3.0);
  EXPECT_GT(peak, o.controller.flow / 2.0);  // it did move at speed before
}

// A start inside the safety margin, in dense geometry (a thicket of points around the eye: every
// direction comes closer to some point), works its way out instead of staying trapped, and leaves
// smoothly.
TEST(Explorer, AStartInDenseGeometryEscapes) {
  PointCloud c = Corridor();
  auto& rng = ::autotour::testing::TestRng();
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  const std::size_t before = c.size();
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d p = Eigen::Vector3d(6.0 + u(rng), -0.6 + u(rng), 1.4 + u(rng)) - c.origin;
    c.points.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()),
                        static_cast<float>(p.z()), 60, 120, 40, 0});
  }
  ASSERT_EQ(c.size(), before + 3000);
  TestScene s(std::move(c));
  ExplorerOptions o;
  o.mode = Mode::kAlternate;
  o.steps = 200;
  Pose5 start;
  start.eye = {6.0, -0.6, 1.4};  // in the middle of the thicket
  std::vector<StepRecord> records;
  SmoothnessTracker t;
  Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
    records.push_back(r);
    t.Add(r.pose.eye, AxesInWorld(r.pose, s.scene.frame).forward, r.flow_cosine);
  });
  ASSERT_FALSE(records.empty());
  const double start_nearest = records.front().nearest_obstacle;
  int out_at = -1;
  for (const StepRecord& r : records) {
    if (r.nearest_obstacle >= o.controller.safety_distance) {
      out_at = r.step;
      break;
    }
  }
  const SmoothnessFigures f = t.Figures();
  std::printf(
      "dense start: nearest %.3f m, out of the 0.3 m margin at step %d, eye turn-backs %.3f\n",
      start_nearest, out_at, f.eye_turn_back);
  EXPECT_LT(start_nearest, 0.1);
  ASSERT_GE(out_at, 0) << "still trapped after " << records.size() << " steps";
  // Once out, it never comes back inside the margin.
  for (const StepRecord& r : records) {
    if (r.step > out_at) {
      EXPECT_GE(r.nearest_obstacle, o.controller.safety_distance - 1e-6) << "step " << r.step;
    }
  }
  EXPECT_LE(f.eye_turn_back, 0.05);
}

}  // namespace
}  // namespace autotour::control

namespace autotour::control {
namespace {

// Exploration (issue 14, docs/control.md "Coverage"): with the frontier leave phase an alternate
// tour of a furnished room sees at least twice what a 360-degree pan at its start sees, and more
// than the same tour whose leave phase minimises the entropy (the paper's alternation); it stays
// smooth.
TEST(Explorer, FrontierLeaveSeesMoreOfTheRoom) {
  synth::RoomOptions ro;
  ro.spacing = 0.04;
  const TestScene s{synth::MakeRoom(ro)};
  Pose5 start;
  start.eye = {1.0, 2.5, 1.6};
  auto run = [&](Leave leave, int* goals) {
    ExplorerOptions o;
    o.mode = Mode::kAlternate;
    o.steps = 1000;
    o.leave = leave;
    o.coverage.reach = 4.0;
    SmoothnessTracker t;
    double seen = 0;
    Explorer explorer(s.scene, o);
    const ExplorerSummary summary =
        explorer.Run(start, [&](const StepRecord& r, const render::Frame&) {
          t.Add(r.pose.eye, AxesInWorld(r.pose, s.scene.frame).forward, r.flow_cosine);
          seen = r.surface_seen;
        });
    *goals = summary.goals;
    const SmoothnessFigures f = t.Figures();
    const double pan = explorer.PanCoverage(start);
    std::printf(
        "leave %s: %d steps (%s), %d goals (%d reached), seen %.3f, pan %.3f, eye turn-backs %.3f, "
        "view %.3f\n",
        ToString(leave), summary.steps, ToString(summary.termination), summary.goals,
        summary.goals_reached, seen, pan, f.eye_turn_back, f.view_turn_back);
    EXPECT_LE(f.eye_turn_back, 0.02);
    EXPECT_LE(f.view_turn_back, 0.02);
    EXPECT_EQ(static_cast<std::size_t>(summary.surface_seen.size() + summary.surface_unseen.size()),
              explorer.surface().size());
    return std::make_pair(seen, pan);
  };
  int frontier_goals = 0, entropy_goals = 0;
  const auto [frontier, pan] = run(Leave::kFrontier, &frontier_goals);
  const auto [entropy, pan_again] = run(Leave::kEntropy, &entropy_goals);
  EXPECT_EQ(pan, pan_again);
  EXPECT_GE(frontier_goals, 2);
  EXPECT_EQ(entropy_goals, 0);
  EXPECT_GE(frontier, 2.0 * pan);
  EXPECT_GT(frontier, 1.3 * entropy);
}

// An automatic end: a tour with more steps than the scene needs stops by itself once nothing
// unseen is left within reach of a free viewpoint, or the coverage stopped growing.
TEST(Explorer, AnExploredSceneEndsTheTour) {
  synth::RoomOptions ro;
  ro.furniture = false;
  ro.spacing = 0.05;
  TestScene s{synth::MakeRoom(ro)};
  s.scene.intrinsics = Intrinsics::FromFov(80, 60, 60);
  ExplorerOptions o;
  o.mode = Mode::kAlternate;
  o.steps = 20000;
  o.coverage.reach = 4.0;
  Pose5 start;
  start.eye = {2.0, 2.5, 1.4};
  double seen = 0;
  const ExplorerSummary summary =
      Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame&) {
        seen = r.surface_seen;
      });
  std::printf("%d steps: %s, seen %.3f, %d goals\n", summary.steps, ToString(summary.termination),
              seen, summary.goals);
  EXPECT_LT(summary.steps, o.steps);
  EXPECT_THAT(summary.termination,
              ::testing::AnyOf(Termination::kExploredNoGoal, Termination::kExploredNoGain))
      << ToString(summary.termination);
  EXPECT_GT(seen, 0.8);
}

}  // namespace
}  // namespace autotour::control

namespace autotour::control {
namespace {

// The walk style (issue 19): in the furnished room, an alternate tour from an automatic start
// keeps the eye between walk.low and walk.high above the floor at every step, smoothly.
TEST(Explorer, AWalkKeepsTheEyeInTheBandAboveTheFloor) {
  synth::RoomOptions ro;
  ro.spacing = 0.04;
  const TestScene s{synth::MakeRoom(ro)};
  ExplorerOptions o;
  o.mode = Mode::kAlternate;
  o.style = Style::kWalk;
  o.steps = 600;
  const Explorer explorer(s.scene, o);
  const StartChoice start = explorer.ChooseStart(AutoStartOptions{});
  ASSERT_TRUE(start.found);
  EXPECT_GE(start.pose.eye.z(), o.walk.low - 0.05);  // the floor is at z = 0 (to a voxel)
  EXPECT_LE(start.pose.eye.z(), o.walk.high + 0.05);
  SmoothnessTracker t;
  double lo = 1e9, hi = -1e9, floor_lo = 1e9, floor_hi = -1e9;
  Explorer(s.scene, o).Run(start.pose, [&](const StepRecord& r, const render::Frame&) {
    t.Add(r.pose.eye, AxesInWorld(r.pose, s.scene.frame).forward, r.flow_cosine);
    ASSERT_TRUE(std::isfinite(r.above_floor));
    lo = std::min(lo, r.above_floor);
    hi = std::max(hi, r.above_floor);
    floor_lo = std::min(floor_lo, r.pose.eye.z() - r.above_floor);
    floor_hi = std::max(floor_hi, r.pose.eye.z() - r.above_floor);
  });
  const SmoothnessFigures f = t.Figures();
  std::printf(
      "walk: above the floor %.3f..%.3f, floor %.3f..%.3f, eye turn-backs %.3f, view %.3f\n", lo,
      hi, floor_lo, floor_hi, f.eye_turn_back, f.view_turn_back);
  EXPECT_GE(lo, o.walk.low - 1e-9);
  EXPECT_LE(hi, o.walk.high + 1e-9);
  EXPECT_NEAR(floor_lo, 0.0, 0.1);  // the room's floor, not the carpet or the table
  EXPECT_NEAR(floor_hi, 0.0, 0.1);
  EXPECT_LE(f.eye_turn_back, 0.02);
  EXPECT_LE(f.view_turn_back, 0.02);
}

}  // namespace
}  // namespace autotour::control
