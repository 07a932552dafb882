#pragma once

// Rigid transforms (SE(3)), their exponential and logarithm, and the twist transformation matrix.
//
// Naming (COLMAP `rigid3.h`): a transform is named `b_from_a` and maps coordinates of a point in
// frame a to its coordinates in frame b,
//
//     x_in_b = b_from_a * x_in_a,      b_from_a * x = rotation * x + translation.
//
// Transforms compose right to left, the inner names cancelling:
//
//     x_in_c = c_from_b * (b_from_a * x_in_a) = (c_from_b * b_from_a) * x_in_a,
//     c_from_a = c_from_b * b_from_a,          a_from_b = Inverse(b_from_a).
//
// The camera pose is `cam_from_world` (camera frame: x right, y down, z forward, DESIGN.md).
//
// Twists. A twist is a 6-vector xi = [v, w] (ViSP, Sophus, manif order): v the translational part,
// w the rotational part (axis * angle, radians). Its hat is the 4x4 matrix [[w]x, v; 0, 0] and
//
//     Exp(xi) = expm(hat(xi)) = ( SO3Exp(w), V(w) v ),
//     V(w)    = I + (1 - cos t)/t^2 [w]x + (t - sin t)/t^3 [w]x^2,     t = |w|,
//
// is the rigid motion obtained by following the screw xi for unit time. For a camera moving with
// velocity twist xi (v and w expressed in its own frame, DESIGN.md) during dt, ViSP's
// `vpExponentialMap::direct(xi, dt)` is the *new* camera pose in the *old* camera frame:
//
//     old_cam_from_new_cam = Exp(xi dt),   new_cam_from_world = Exp(xi dt)^-1 * old_cam_from_world.
//
// Under that convention a static point's camera coordinates change as dx_in_cam/dt = -v - w x
// x_in_cam (the convention of the point interaction matrix, see pose5.h).

#include <Eigen/Core>

namespace autotour {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Below this rotation angle (radians) exp/log use Taylor series of their coefficients (Sophus
// `SO3::expAndTheta` style). The series are kept to O(t^4), so their truncation error is below
// t^6 < 1e-24; above the threshold the closed forms lose at most ~eps/t^2 relatively in the
// coefficients of [w]x^2, which multiply t^2, so the result stays accurate to ~eps everywhere.
inline constexpr double kSmallAngle = 1e-4;

// The skew-symmetric matrix [w]x with [w]x y = w x y (cross product).
Eigen::Matrix3d Hat(const Eigen::Vector3d& w);

// Rotation matrix exp([w]x) of the rotation vector w (axis * angle, radians), Rodrigues' formula.
Eigen::Matrix3d SO3Exp(const Eigen::Vector3d& w);

// Rotation vector of a rotation matrix, angle in [0, pi]: SO3Exp(SO3Log(R)) = R. Computed through
// the unit quaternion (Shepperd's method in Eigen, then 2 atan2(|q_vec|, q_w)), which stays
// accurate near pi where the skew part of R vanishes. At exactly pi the sign of the axis is
// arbitrary (both represent R). `rotation` must be orthonormal with determinant 1.
Eigen::Vector3d SO3Log(const Eigen::Matrix3d& rotation);

// The left Jacobian V(w) of SO(3) (see the top of this file): Exp([v, w]).translation = V(w) v.
Eigen::Matrix3d SO3LeftJacobian(const Eigen::Vector3d& w);

// Inverse of SO3LeftJacobian: V(w)^-1 = I - [w]x / 2 + (1 - (t/2) cot(t/2)) / t^2 [w]x^2, defined
// for t = |w| < 2 pi (well defined at t = pi, which Log needs).
Eigen::Matrix3d SO3LeftJacobianInverse(const Eigen::Vector3d& w);

// A rigid transform b_from_a: x_in_b = rotation * x_in_a + translation (see the top of the file).
// Default: the identity.
struct Rigid3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // b_R_a, orthonormal, det 1
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // origin of a in frame b, a's units

  // The identity transform.
  static Rigid3 Identity() { return {}; }

  // Exp of the twist [v, w] (top of this file): the rigid motion of the screw xi.
  static Rigid3 Exp(const Vector6d& twist);

  // Twist [v, w] with |w| in [0, pi] such that Exp(Log()) = *this.
  Vector6d Log() const;

  // a_from_b = (R^T, -R^T t).
  Rigid3 Inverse() const;

  // Homogeneous 4x4 matrix [R, t; 0 0 0 1].
  Eigen::Matrix4d ToMatrix() const;

  // The 6x6 velocity twist transformation matrix bVa = [R, [t]x R; 0, R] (ViSP
  // `vpVelocityTwistMatrix(bMa)`; the adjoint Ad of SE(3) in [v, w] order). It maps a velocity
  // twist expressed in frame a (reference point at a's origin) to the same rigid-body velocity
  // expressed in frame b (reference point at b's origin): xi_in_b = bVa xi_in_a. Paper Eq. 21
  // uses cVw = VelocityTwistMatrix(cam_from_world). It satisfies
  //     Exp(bVa xi) = b_from_a * Exp(xi) * b_from_a^-1.
  Matrix6d VelocityTwistMatrix() const;

  // c_from_a = c_from_b * b_from_a (this is c_from_b).
  Rigid3 operator*(const Rigid3& b_from_a) const {
    return {rotation * b_from_a.rotation, rotation * b_from_a.translation + translation};
  }

  // x_in_b = b_from_a * x_in_a.
  Eigen::Vector3d operator*(const Eigen::Vector3d& x_in_a) const {
    return rotation * x_in_a + translation;
  }
};

}  // namespace autotour
