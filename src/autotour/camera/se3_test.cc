#include "autotour/camera/se3.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "tests/test_utils.h"

namespace autotour {
namespace {

using testing::EigenNear;
using testing::kTolerance;
using testing::NumericJacobian;
using testing::TestRng;

constexpr double kPi = std::numbers::pi;
constexpr double kTol = kTolerance<double>;
// Round trips near pi go through the quaternion; rounding of R (~eps) moves the recovered angle
// by ~eps / cos(theta/2) relatively in the worst direction, a few hundred eps here.
constexpr double kNearPiTol = 1e-12;
// Central differences with step cbrt(eps) ~ 6e-6: truncation h^2 |f'''| / 6 plus rounding
// eps / h, both ~ 1e-11 for the unit-scale functions below.
constexpr double kFiniteDiffTol = 1e-8;

// Rotation angles the small-angle branches must handle (STYLE.md item 6): 0, 1e-8, just below
// and just above the Taylor threshold, generic, and just below pi.
const std::vector<double>& TestAngles() {
  static const std::vector<double> angles = {
      0.0, 1e-8, kSmallAngle * (1 - 1e-9), kSmallAngle * (1 + 1e-9), 0.3, 1.0, 2.5, kPi - 1e-6};
  return angles;
}

using testing::RandomUnitVector;
using testing::RandomVector;

// A random rigid transform with rotation angle below max_angle and translation in [-5, 5]^3.
Rigid3 RandomRigid(double max_angle = kPi - 1e-3) {
  std::uniform_real_distribution<double> angle(0.0, max_angle);
  return {SO3Exp(angle(TestRng()) * RandomUnitVector()), RandomVector(5.0)};
}

Vector6d Twist(const Eigen::Vector3d& v, const Eigen::Vector3d& w) {
  Vector6d xi;
  xi << v, w;
  return xi;
}

// expm of the 4x4 hat of [v, w], an independent reference for Exp.
Eigen::Matrix4d ExpmOfHat(const Vector6d& xi) {
  Eigen::Matrix4d hat = Eigen::Matrix4d::Zero();
  hat.topLeftCorner<3, 3>() = Hat(xi.tail<3>());
  hat.topRightCorner<3, 1>() = xi.head<3>();
  return hat.exp();
}

void ExpectRotation(const Eigen::Matrix3d& R) {
  EXPECT_THAT(R * R.transpose(), EigenNear(Eigen::Matrix3d::Identity(), kTol));
  EXPECT_NEAR(R.determinant(), 1.0, kTol);
}

TEST(Hat, IsTheCrossProduct) {
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d a = RandomVector(3.0), b = RandomVector(3.0);
    EXPECT_THAT(Hat(a) * b, EigenNear(a.cross(b), kTol));
    EXPECT_THAT(Hat(a).transpose(), EigenNear(-Hat(a), 0.0));
  }
}

TEST(SO3Exp, IsIdentityAtZero) {
  EXPECT_THAT(SO3Exp(Eigen::Vector3d::Zero()), EigenNear(Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_THAT(SO3LeftJacobian(Eigen::Vector3d::Zero()),
              EigenNear(Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_THAT(SO3LeftJacobianInverse(Eigen::Vector3d::Zero()),
              EigenNear(Eigen::Matrix3d::Identity(), 0.0));
}

TEST(SO3Exp, MatchesAngleAxisAtAllAngles) {
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Eigen::Vector3d axis = RandomUnitVector();
    const Eigen::Matrix3d R = SO3Exp(angle * axis);
    EXPECT_THAT(R, EigenNear(Eigen::AngleAxisd(angle, axis).toRotationMatrix(), kTol));
    ExpectRotation(R);
    // The axis is fixed by the rotation.
    EXPECT_THAT(R * axis, EigenNear(axis, kTol));
  }
}

TEST(SO3Exp, TinyAngleIsFirstOrder) {
  const Eigen::Vector3d w = 1e-8 * RandomUnitVector();
  // The second-order term is 5e-17: below rounding, so I + [w]x must match to eps.
  EXPECT_THAT(SO3Exp(w), EigenNear(Eigen::Matrix3d::Identity() + Hat(w), kTol));
}

TEST(SO3Log, InvertsExpAtAllAngles) {
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Eigen::Vector3d w = angle * RandomUnitVector();
    EXPECT_THAT(SO3Log(SO3Exp(w)), EigenNear(w, angle > 3.0 ? kNearPiTol : kTol));
  }
}

TEST(SO3Log, AngleIsInZeroPi) {
  // A rotation by 1.5 pi is returned as a rotation by 0.5 pi about the opposite axis.
  const Eigen::Vector3d axis = RandomUnitVector();
  const Eigen::Vector3d w = SO3Log(SO3Exp(1.5 * kPi * axis));
  EXPECT_THAT(w, EigenNear(Eigen::Vector3d(-0.5 * kPi * axis), kNearPiTol));
}

TEST(SO3Log, ExactlyPi) {
  const Eigen::Vector3d axis = RandomUnitVector();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(kPi, axis).toRotationMatrix();
  const Eigen::Vector3d w = SO3Log(R);
  EXPECT_NEAR(w.norm(), kPi, kNearPiTol);
  // Either sign of the axis represents R.
  EXPECT_NEAR(std::abs(w.normalized().dot(axis)), 1.0, kNearPiTol);
  EXPECT_THAT(SO3Exp(w), EigenNear(R, kNearPiTol));
}

TEST(SO3LeftJacobian, MatchesFiniteDiff) {
  // The left Jacobian: SO3Exp(w + d) = SO3Exp(V(w) d) SO3Exp(w) + O(|d|^2), so
  // V(w) = d/dd SO3Log(SO3Exp(w + d) SO3Exp(w)^T) at d = 0.
  for (double angle : TestAngles()) {
    if (angle > 3.0) continue;  // the log is not smooth at pi: tested below pi only
    SCOPED_TRACE(angle);
    const Eigen::Vector3d w = angle * RandomUnitVector();
    const Eigen::Matrix3d R = SO3Exp(w);
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return SO3Log(SO3Exp(w + d) * R.transpose());
    };
    EXPECT_THAT(SO3LeftJacobian(w),
                EigenNear(NumericJacobian(f, Eigen::VectorXd::Zero(3)), kFiniteDiffTol));
  }
}

TEST(SO3LeftJacobian, InverseIsInverse) {
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Eigen::Vector3d w = angle * RandomUnitVector();
    EXPECT_THAT(SO3LeftJacobian(w) * SO3LeftJacobianInverse(w),
                EigenNear(Eigen::Matrix3d::Identity(), kTol));
  }
  // Well defined at pi (Log needs it there).
  const Eigen::Vector3d w = kPi * RandomUnitVector();
  EXPECT_TRUE(SO3LeftJacobianInverse(w).allFinite());
  EXPECT_THAT(SO3LeftJacobian(w) * SO3LeftJacobianInverse(w),
              EigenNear(Eigen::Matrix3d::Identity(), kTol));
}

TEST(SO3LeftJacobian, IsContinuousAcrossTheTaylorThreshold) {
  const Eigen::Vector3d axis = RandomUnitVector();
  const Eigen::Vector3d below = kSmallAngle * (1 - 1e-12) * axis;
  const Eigen::Vector3d above = kSmallAngle * (1 + 1e-12) * axis;
  EXPECT_THAT(SO3LeftJacobian(below), EigenNear(SO3LeftJacobian(above), kTol));
  EXPECT_THAT(SO3LeftJacobianInverse(below), EigenNear(SO3LeftJacobianInverse(above), kTol));
  EXPECT_THAT(SO3Exp(below), EigenNear(SO3Exp(above), kTol));
}

TEST(Rigid3, ComposesAndMapsLikeHomogeneousMatrices) {
  const Rigid3 b_from_a = RandomRigid(), c_from_b = RandomRigid();
  const Eigen::Vector3d x_in_a = RandomVector(4.0);
  const Rigid3 c_from_a = c_from_b * b_from_a;
  EXPECT_THAT(c_from_a.ToMatrix(), EigenNear(c_from_b.ToMatrix() * b_from_a.ToMatrix(), kTol));
  EXPECT_THAT(c_from_a * x_in_a, EigenNear(c_from_b * (b_from_a * x_in_a), kTol));
  EXPECT_THAT(b_from_a.ToMatrix().row(3), EigenNear(Eigen::RowVector4d(0, 0, 0, 1), 0.0));
}

TEST(Rigid3, Inverse) {
  const Rigid3 b_from_a = RandomRigid();
  const Eigen::Vector3d x_in_a = RandomVector(4.0);
  EXPECT_THAT(b_from_a.Inverse() * (b_from_a * x_in_a), EigenNear(x_in_a, kTol));
  // Composed and inverted translations carry an error proportional to their size (up to
  // 5 * sqrt(3) units here): an absolute kTol was missed by 20% under -O1 -fsanitize=address,
  // where the rounding differs from -O3.
  const double translation_tol = kTol * (1.0 + b_from_a.translation.norm());
  EXPECT_THAT((b_from_a * b_from_a.Inverse()).ToMatrix(),
              EigenNear(Eigen::Matrix4d::Identity(), translation_tol));
  EXPECT_THAT(b_from_a.Inverse().ToMatrix(),
              EigenNear(b_from_a.ToMatrix().inverse(), translation_tol));
  EXPECT_THAT(Rigid3::Identity().ToMatrix(), EigenNear(Eigen::Matrix4d::Identity(), 0.0));
}

TEST(Rigid3Exp, MatchesMatrixExponentialAtAllAngles) {
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Vector6d xi = Twist(RandomVector(3.0), angle * RandomUnitVector());
    const Rigid3 T = Rigid3::Exp(xi);
    // expm's scaling and squaring is accurate to ~1e-14 on these magnitudes.
    EXPECT_THAT(T.ToMatrix(), EigenNear(ExpmOfHat(xi), 1e-13));
    ExpectRotation(T.rotation);
    EXPECT_THAT(T.translation, EigenNear(SO3LeftJacobian(xi.tail<3>()) * xi.head<3>(), kTol));
  }
}

TEST(Rigid3Exp, PureTranslationAndPureRotation) {
  const Eigen::Vector3d v = RandomVector(3.0), w = RandomVector(1.0);
  const Rigid3 T = Rigid3::Exp(Twist(v, Eigen::Vector3d::Zero()));
  EXPECT_THAT(T.rotation, EigenNear(Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_THAT(T.translation, EigenNear(v, 0.0));
  const Rigid3 R = Rigid3::Exp(Twist(Eigen::Vector3d::Zero(), w));
  EXPECT_THAT(R.rotation, EigenNear(SO3Exp(w), kTol));
  EXPECT_THAT(R.translation, EigenNear(Eigen::Vector3d::Zero(), 0.0));
}

TEST(Rigid3Log, ExpOfLogIsIdentityOnRandomTransforms) {
  for (int i = 0; i < 50; ++i) {
    const Rigid3 T = RandomRigid();
    EXPECT_THAT(Rigid3::Exp(T.Log()).ToMatrix(), EigenNear(T.ToMatrix(), kNearPiTol));
  }
}

TEST(Rigid3Log, LogOfExpIsIdentityAtAllAngles) {
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Vector6d xi = Twist(RandomVector(3.0), angle * RandomUnitVector());
    // Near pi, V^-1 amplifies the rounding of the translation by ~|V^-1| ~ pi / 2.
    EXPECT_THAT(Rigid3::Exp(xi).Log(), EigenNear(xi, angle > 3.0 ? 1e-9 : kTol));
  }
}

TEST(Rigid3Log, IsZeroAtIdentity) {
  EXPECT_THAT(Rigid3::Identity().Log(), EigenNear(Vector6d::Zero(), 0.0));
}

TEST(Rigid3Exp, OneParameterSubgroup) {
  // Jacobian-free identities of the exponential: Exp(-xi) = Exp(xi)^-1 and
  // Exp(s xi) Exp(t xi) = Exp((s + t) xi).
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Vector6d xi = Twist(RandomVector(2.0), angle * RandomUnitVector());
    EXPECT_THAT(Rigid3::Exp(-xi).ToMatrix(), EigenNear(Rigid3::Exp(xi).Inverse().ToMatrix(), kTol));
    EXPECT_THAT((Rigid3::Exp(0.3 * xi) * Rigid3::Exp(0.2 * xi)).ToMatrix(),
                EigenNear(Rigid3::Exp(0.5 * xi).ToMatrix(), kTol));
    // The screw axis is invariant: Exp(xi) commutes with Exp(xi)'s own generator.
    EXPECT_THAT(Rigid3::Exp(xi).VelocityTwistMatrix() * xi, EigenNear(xi, 1e-13));
  }
}

TEST(Rigid3Log, OfInverseIsNegated) {
  for (int i = 0; i < 20; ++i) {
    const Rigid3 T = RandomRigid(3.0);
    EXPECT_THAT(T.Inverse().Log(), EigenNear(Vector6d(-T.Log()), 1e-12));
  }
}

TEST(VelocityTwistMatrix, IsTheAdjoint) {
  // Exp(Ad_T xi) = T Exp(xi) T^-1 (the twist xi seen from another frame).
  for (double angle : TestAngles()) {
    SCOPED_TRACE(angle);
    const Rigid3 T = RandomRigid();
    const Vector6d xi = Twist(RandomVector(2.0), angle * RandomUnitVector());
    EXPECT_THAT(Rigid3::Exp(T.VelocityTwistMatrix() * xi).ToMatrix(),
                EigenNear((T * Rigid3::Exp(xi) * T.Inverse()).ToMatrix(), 1e-12));
  }
}

TEST(VelocityTwistMatrix, IsAHomomorphism) {
  const Rigid3 c_from_b = RandomRigid(), b_from_a = RandomRigid();
  EXPECT_THAT((c_from_b * b_from_a).VelocityTwistMatrix(),
              EigenNear(c_from_b.VelocityTwistMatrix() * b_from_a.VelocityTwistMatrix(), kTol));
  EXPECT_THAT(b_from_a.Inverse().VelocityTwistMatrix(),
              EigenNear(b_from_a.VelocityTwistMatrix().inverse(), 1e-12));
  EXPECT_THAT(Rigid3::Identity().VelocityTwistMatrix(), EigenNear(Matrix6d::Identity(), 0.0));
}

TEST(VelocityTwistMatrix, HasTheViSPLayout) {
  const Rigid3 T = RandomRigid();
  const Matrix6d V = T.VelocityTwistMatrix();
  EXPECT_THAT(Eigen::Matrix3d(V.topLeftCorner<3, 3>()), EigenNear(T.rotation, 0.0));
  EXPECT_THAT(Eigen::Matrix3d(V.topRightCorner<3, 3>()),
              EigenNear(Eigen::Matrix3d(Hat(T.translation) * T.rotation), 0.0));
  EXPECT_THAT(Eigen::Matrix3d(V.bottomLeftCorner<3, 3>()), EigenNear(Eigen::Matrix3d::Zero(), 0.0));
  EXPECT_THAT(Eigen::Matrix3d(V.bottomRightCorner<3, 3>()), EigenNear(T.rotation, 0.0));
}

TEST(VelocityTwistMatrix, TransformsPointVelocities) {
  // A rigid body with twist [v, w] in frame a (reference point at a's origin) moves its point at
  // x_in_a with velocity v + w x x_in_a; in frame b that velocity must be R (v + w x x_in_a) and
  // equal v_b + w_b x x_in_b with [v_b, w_b] = bVa [v, w].
  const Rigid3 b_from_a = RandomRigid();
  const Vector6d xi_a = Twist(RandomVector(2.0), RandomVector(1.0));
  const Vector6d xi_b = b_from_a.VelocityTwistMatrix() * xi_a;
  const Eigen::Vector3d x_in_a = RandomVector(3.0), x_in_b = b_from_a * x_in_a;
  const Eigen::Vector3d vel_in_a = xi_a.head<3>() + xi_a.tail<3>().cross(x_in_a);
  const Eigen::Vector3d vel_in_b = xi_b.head<3>() + xi_b.tail<3>().cross(x_in_b);
  EXPECT_THAT(vel_in_b, EigenNear(Eigen::Vector3d(b_from_a.rotation * vel_in_a), kTol));
}

}  // namespace
}  // namespace autotour
