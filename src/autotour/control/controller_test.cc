#include "autotour/control/controller.h"

#include <gtest/gtest.h>

#include "autotour/render/splat_renderer.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::control {
namespace {

// A textured wall 3 m in front of the camera (world +Z up, camera looking along +X).
struct WallScene {
  PointCloud cloud;
  CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  WallScene() {
    synth::AddRectangle({3, -4, -3}, Eigen::Vector3d::UnitY(), 8, Eigen::Vector3d::UnitZ(), 6, 0.02,
                        synth::PosterTexture(4, 8, 6, 3), 1, &cloud);
  }
  render::Frame Render(const Pose5& q) const {
    render::Frame f;
    render::SplatRenderer().Render(cloud, 0.02f, CamFromWorld(q, frame), K, &f);
    return f;
  }
};

TEST(MeanReprojectionFlow, PureRotationAndZeroMotion) {
  WallScene s;
  const Pose5 q;
  const render::Frame f = s.Render(q);
  const Rigid3 cam = CamFromWorld(q, s.frame);
  EXPECT_NEAR(MeanReprojectionFlow(f, s.K, cam, cam), 0.0, 1e-9);
  // A small pan moves every pixel by about fx * angle (more at the image edges).
  Pose5 turned = q;
  turned.pan = 0.002;
  const double flow = MeanReprojectionFlow(f, s.K, cam, CamFromWorld(turned, s.frame));
  EXPECT_NEAR(flow, s.K.fx * 0.002, 0.15 * s.K.fx * 0.002);
  // Moving towards the wall (3 m away) by 3 cm expands the image by 1 %: pixels move by 1 % of
  // their distance from the centre.
  Pose5 closer = q;
  closer.eye.x() += 0.03;
  const double expansion = MeanReprojectionFlow(f, s.K, cam, CamFromWorld(closer, s.frame));
  EXPECT_GT(expansion, 0.3);
  EXPECT_LT(expansion, 0.6);
}

TEST(DirectionStep, AlwaysDescendsTheMerit) {
  auto& rng = testing::TestRng();
  std::normal_distribution<double> n(0.0, 1.0);
  ControllerOptions o;
  for (int trial = 0; trial < 200; ++trial) {
    StepInput in;
    Matrix5d M;
    for (int i = 0; i < 25; ++i) M.data()[i] = n(rng);
    in.hess_neg_entropy = 0.5 * (M + M.transpose());  // indefinite in general
    for (int i = 0; i < 5; ++i) in.grad_neg_entropy[i] = n(rng);
    in.objective = trial % 2 ? Objective::kMaximiseEntropy : Objective::kMinimiseEntropy;
    if (trial % 3 == 0) {
      in.obstacle_cost = std::abs(n(rng));
      for (int i = 0; i < 3; ++i) in.grad_obstacle[i] = n(rng);
    }
    StepDiagnostics d;
    const Vector5d dq = DirectionStep(in, o, &d);
    const double s = in.objective == Objective::kMaximiseEntropy ? 1.0 : -1.0;
    const Vector5d merit = s * in.grad_neg_entropy + o.obstacle_weight * in.grad_obstacle;
    EXPECT_LT(merit.dot(dq), 0.0) << "trial " << trial;
  }
}

TEST(DirectionStep, NewtonStepOnAConvexModelIsTheMinimiser) {
  StepInput in;
  in.hess_neg_entropy = Vector5d(2, 3, 4, 5, 6).asDiagonal();
  in.grad_neg_entropy << 2, -3, 4, 0, 6;
  StepDiagnostics d;
  const Vector5d dq = DirectionStep(in, ControllerOptions{}, &d);
  EXPECT_THAT(dq, testing::EigenNear(Vector5d(-1, 1, -1, 0, -1), 1e-12));
  EXPECT_FALSE(d.damped);
  EXPECT_FALSE(d.gradient_fallback);
}

// The pose and the minimisation step input of the step-2 tests: the wall seen at pan 0.1, a
// convex model with a small gradient.
Pose5 RegulatedPose() {
  Pose5 q;
  q.pan = 0.1;
  return q;
}
StepInput RegulatedInput(const WallScene& s, const Pose5& q, const render::Frame& f) {
  StepInput in;
  in.pose = q;
  in.frame = s.frame;
  in.intrinsics = s.K;
  in.view = &f;
  in.hess_neg_entropy = Matrix5d::Identity();
  in.grad_neg_entropy << 0.0, 0.01, 0.0, 0.002, 0.0;
  in.objective = Objective::kMinimiseEntropy;
  return in;
}

TEST(ControlStep, RegulatesTheFlowToC) {
  const WallScene s;
  const Pose5 q = RegulatedPose();
  const render::Frame f = s.Render(q);
  StepInput in = RegulatedInput(s, q, f);
  ControllerOptions o;
  o.flow = 2.0;
  o.dynamics = false;  // step 2 alone: the dynamics would start from rest
  const StepOutput out = ControlStep(in, o, nullptr);
  EXPECT_NEAR(out.flow_mean, 2.0, 0.05);
  // Same direction as step 1.
  EXPECT_NEAR(out.delta.normalized().dot(out.direction.normalized()), 1.0, 1e-9);
  // Maximisation: confined, at most C (here the Newton step is tiny: it is kept).
  in.objective = Objective::kMaximiseEntropy;
  in.grad_neg_entropy *= 1e-4;
  const StepOutput confined = ControlStep(in, o, nullptr);
  EXPECT_LT(confined.flow_mean, 2.0);
}

// With the camera's dynamics the same regulated step is the target: from rest the image speed
// grows by at most max_accel a step, then settles at C.
TEST(ControlStep, TheDynamicsReachTheRegulatedFlowGradually) {
  const WallScene s;
  const Pose5 q = RegulatedPose();
  const render::Frame f = s.Render(q);
  StepInput in = RegulatedInput(s, q, f);
  in.flow_metric = FlowMetric(f, s.K, CameraTwistFromQDot(q, s.frame));
  ControllerOptions o;
  o.flow = 2.0;
  std::vector<double> flows;
  double target_flow = 0;
  for (int k = 0; k < 60; ++k) {
    const StepOutput out = ControlStep(in, o, nullptr);
    flows.push_back(out.flow_mean);
    target_flow = out.target_flow;
    in.velocity = out.delta;  // the same view each time: only the velocity changes
  }
  EXPECT_LT(flows[0], 1.2 * o.max_accel);
  for (std::size_t k = 1; k < flows.size(); ++k)
    EXPECT_LT(flows[k] - flows[k - 1], 1.2 * o.max_accel) << k;
  // The target: C, or less where the rotation bound max_turn clamps it.
  EXPECT_LE(target_flow, 2.0 + 0.05);
  EXPECT_GT(target_flow, 1.0);
  EXPECT_NEAR(flows.back(), target_flow, 0.02);
}

}  // namespace
}  // namespace autotour::control
