#include "autotour/control/smoothness.h"

#include <gtest/gtest.h>

#include <cmath>

#include "autotour/control/controller.h"

namespace autotour::control {
namespace {

TEST(MoveAngle, AtEveryAngleAndForZeroMoves) {
  EXPECT_NEAR(MoveAngle({1, 0, 0}, {2, 0, 0}), 0.0, 1e-12);
  EXPECT_NEAR(MoveAngle({1, 0, 0}, {0, 3, 0}), M_PI / 2, 1e-12);
  EXPECT_NEAR(MoveAngle({1, 0, 0}, {-1, 1e-9, 0}), M_PI, 1e-8);
  EXPECT_TRUE(std::isnan(MoveAngle({0, 0, 0}, {1, 0, 0})));
}

TEST(SmoothnessTracker, AZigZagTurnsBackAtEveryMoveAStraightLineNever) {
  SmoothnessTracker zigzag, line, arc;
  for (int k = 0; k < 100; ++k) {
    // Forth 5 cm and back 4 cm: the shake of issue 14's quick-start tour.
    zigzag.Add({0.01 * k, 0, k % 2 ? 0.05 : 0.0}, {1, 0, 0}, k % 2 ? -0.9 : -0.8);
    line.Add({0.02 * k, 0, 0}, {1, 0, 0}, 1.0);
    const double a = 0.05 * k;  // a circle: 2.9 degrees between successive moves
    arc.Add({std::cos(a), std::sin(a), 0}, {-std::sin(a), std::cos(a), 0}, 0.99);
  }
  const SmoothnessFigures z = zigzag.Figures(), l = line.Figures(), c = arc.Figures();
  EXPECT_GT(z.eye_turn_back, 0.95);
  EXPECT_GT(z.eye_angle_median_deg, 150.0);
  EXPECT_NEAR(z.flow_cosine_median, -0.8, 0.11);
  EXPECT_DOUBLE_EQ(z.flow_cosine_negative, 1.0);
  EXPECT_EQ(l.eye_turn_back, 0.0);
  EXPECT_EQ(l.eye_pairs, 98);
  EXPECT_EQ(l.view_pairs, 0);  // the view never moves: no view move counts
  EXPECT_EQ(c.eye_turn_back, 0.0);
  EXPECT_NEAR(c.eye_angle_median_deg, RadToDeg(0.05), 1e-6);
  EXPECT_EQ(c.view_turn_back, 0.0);
  EXPECT_EQ(c.view_pairs, 98);
}

TEST(SmoothnessTracker, ShortMovesDoNotCount) {
  // A camera at rest that jitters by 1e-4 between long moves: the jitter is below 20 % of the
  // median move and is not counted as turning back.
  SmoothnessTracker t;
  Eigen::Vector3d eye(0, 0, 0);
  for (int k = 0; k < 200; ++k) {
    eye.x() += k < 150 ? 0.01 : 0.0;
    const double jitter = k >= 150 && k % 2 ? 1e-4 : 0.0;
    t.Add(eye + Eigen::Vector3d(0, jitter, 0), {1, 0, 0}, std::nan(""));
  }
  const SmoothnessFigures f = t.Figures();
  EXPECT_EQ(f.eye_turn_back, 0.0);
  EXPECT_EQ(f.flow_pairs, 0);
}

TEST(FlowFieldCosine, SameOppositeAndUndefined) {
  std::vector<Eigen::Vector2f> a = {{1, 0}, {0, 2}, {NAN, NAN}}, b = {{2, 0}, {0, 4}, {1, 1}};
  std::vector<Eigen::Vector2f> c = {{-1, 0}, {0, -2}, {0, 0}}, zero = {{0, 0}, {0, 0}, {0, 0}};
  EXPECT_NEAR(FlowFieldCosine(a, b), 1.0, 1e-12);
  EXPECT_NEAR(FlowFieldCosine(a, c), -1.0, 1e-12);
  EXPECT_TRUE(std::isnan(FlowFieldCosine(a, zero)));
}

// The camera dynamics (controller.h, AdvanceVelocity) in the identity metric: |v|_M = |v|.
TEST(AdvanceVelocity, BoundedAccelerationAndTurning) {
  ControllerOptions o;
  o.max_accel = 0.25;
  o.smoothing = 0.25;
  const Matrix5d M = Matrix5d::Identity();
  // From rest towards 3 px/step (regulated: the target's speed): the speed grows by max_accel a
  // step, along the target.
  const Vector5d target = (Vector5d() << 3, 0, 0, 0, 0).finished();
  Vector5d v = Vector5d::Zero(), w = Vector5d::Zero();
  for (int k = 1; k <= 5; ++k) {
    v = AdvanceVelocity(v, &w, target, M, o, /*regulated=*/true);
    EXPECT_NEAR(v.norm(), 0.25 * k, 1e-12);
    EXPECT_NEAR(v.normalized().dot(target.normalized()), 1.0, 1e-12);
  }
  for (int k = 0; k < 200; ++k) v = AdvanceVelocity(v, &w, target, M, o, true);
  EXPECT_NEAR(v.norm(), 3.0, 1e-6);
  // A target behind, regulated: the velocity changes by at most max_accel a step; it goes
  // through rest rather than reversing at speed, and successive velocities at speed make small
  // angles (asin(0.25 / speed)).
  const Vector5d back = -target + (Vector5d() << 0, 1e-3, 0, 0, 0).finished();
  int reversals = 0;
  for (int k = 0; k < 400; ++k) {
    const Vector5d next = AdvanceVelocity(v, &w, back, M, o, true);
    // Regulated: the speed changes by at most max_accel and the direction by asin(max_accel /
    // speed), so the velocity by at most sqrt(2) max_accel.
    EXPECT_LE((next - v).norm(), std::sqrt(2.0) * 0.25 + 1e-12);
    if (v.norm() > 0.5 && next.norm() > 0.5) {
      EXPECT_GT(v.normalized().dot(next.normalized()), std::cos(std::asin(0.25 / 0.5)) - 1e-9) << k;
    }
    reversals += v.dot(next) < 0;
    v = next;
  }
  EXPECT_EQ(reversals, 0);  // it stops at rest for a step instead
  EXPECT_NEAR(v.normalized().dot(back.normalized()), 1.0, 1e-6);
  EXPECT_NEAR(v.norm(), back.norm(), 1e-3);
  // Confined (maximisation): a target flipping back and forth each step averages to rest.
  v = w = target;
  for (int k = 0; k < 200; ++k)
    v = AdvanceVelocity(v, &w, k % 2 ? target : Vector5d(-target), M, o, false);
  EXPECT_LT(v.norm(), 0.5);
}

TEST(AdvanceVelocity, MeasuresInTheMetric) {
  // With M = diag(100, 1, ...), a unit velocity along x is 10 px/step: max_accel 0.25 px/step^2
  // allows 0.025 units of x a step.
  ControllerOptions o;
  o.max_accel = 0.25;
  Matrix5d M = Matrix5d::Identity();
  M(0, 0) = 100;
  Vector5d w = Vector5d::Zero();
  const Vector5d v =
      AdvanceVelocity(Vector5d::Zero(), &w, (Vector5d() << 1, 0, 0, 0, 0).finished(), M, o, true);
  EXPECT_NEAR(v[0], 0.025, 1e-12);
}

TEST(DynamicsMetric, TranslationsNeverPassForFree) {
  // An empty view: the flow metric sees only rotations. A translation of max_step still weighs
  // 0.1 C pixels in the dynamics' metric.
  Matrix5d M = Matrix5d::Zero();
  M(3, 3) = M(4, 4) = 1e4;
  const Matrix5d D = DynamicsMetric(M, 0.5, 3.0);
  const Vector5d t = (Vector5d() << 0.5, 0, 0, 0, 0).finished();
  EXPECT_GE(std::sqrt(t.dot(D * t)), 0.3 - 1e-9);
}

}  // namespace
}  // namespace autotour::control
