#include "autotour/camera/se3.h"

#include <Eigen/Geometry>
#include <cmath>

namespace autotour {
namespace {

// Coefficients of Rodrigues' formula R = I + a [w]x + b [w]x^2 and of the left Jacobian
// V = I + b [w]x + c [w]x^2, for t = |w|:
//   a = sin t / t,  b = (1 - cos t) / t^2 = 2 sin^2(t/2) / t^2 (no cancellation),
//   c = (t - sin t) / t^3 = (1 - a) / t^2.
struct ExpCoefficients {
  double a, b, c;
};

ExpCoefficients Coefficients(double theta) {
  const double t2 = theta * theta;
  if (theta < kSmallAngle) {
    // Taylor series to O(t^4) (the next terms are below t^6 / 5040).
    return {1.0 - t2 / 6.0 * (1.0 - t2 / 20.0), 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0),
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0)};
  }
  const double a = std::sin(theta) / theta;
  const double s = std::sin(0.5 * theta);
  return {a, 2.0 * s * s / t2, (1.0 - a) / t2};
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return m;
}

Eigen::Matrix3d SO3Exp(const Eigen::Vector3d& w) {
  const ExpCoefficients k = Coefficients(w.norm());
  const Eigen::Matrix3d W = Hat(w);
  return Eigen::Matrix3d::Identity() + k.a * W + k.b * W * W;
}

Eigen::Vector3d SO3Log(const Eigen::Matrix3d& rotation) {
  Eigen::Quaterniond q(rotation);
  // q and -q are the same rotation: pick w >= 0 so that the angle 2 atan2(|vec|, w) is in [0, pi].
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d vec = q.vec();
  const double n = vec.norm();
  const double w = q.w();
  // The rotation vector is (angle / n) vec with angle = 2 atan2(n, w).
  double angle_over_n;
  if (n < kSmallAngle * 0.5) {
    // Small angle: w ~ 1, 2 atan(n / w) / n = (2 / w) (1 - n^2 / (3 w^2) + O(n^4)).
    angle_over_n = 2.0 / w * (1.0 - n * n / (3.0 * w * w));
  } else {
    angle_over_n = 2.0 * std::atan2(n, w) / n;
  }
  return angle_over_n * vec;
}

Eigen::Matrix3d SO3LeftJacobian(const Eigen::Vector3d& w) {
  const ExpCoefficients k = Coefficients(w.norm());
  const Eigen::Matrix3d W = Hat(w);
  return Eigen::Matrix3d::Identity() + k.b * W + k.c * W * W;
}

Eigen::Matrix3d SO3LeftJacobianInverse(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const double t2 = theta * theta;
  // d = (1 - (t/2) cot(t/2)) / t^2; Taylor: 1/12 + t^2/720 + t^4/30240 + O(t^6).
  double d;
  if (theta < kSmallAngle) {
    d = 1.0 / 12.0 + t2 / 720.0 * (1.0 + t2 / 42.0);
  } else {
    const double half = 0.5 * theta;
    d = (1.0 - half * std::cos(half) / std::sin(half)) / t2;
  }
  const Eigen::Matrix3d W = Hat(w);
  return Eigen::Matrix3d::Identity() - 0.5 * W + d * W * W;
}

Rigid3 Rigid3::Exp(const Vector6d& twist) {
  const Eigen::Vector3d v = twist.head<3>();
  const Eigen::Vector3d w = twist.tail<3>();
  const ExpCoefficients k = Coefficients(w.norm());
  const Eigen::Matrix3d W = Hat(w);
  const Eigen::Matrix3d W2 = W * W;
  Rigid3 result;
  result.rotation = Eigen::Matrix3d::Identity() + k.a * W + k.b * W2;
  result.translation = (Eigen::Matrix3d::Identity() + k.b * W + k.c * W2) * v;
  return result;
}

Vector6d Rigid3::Log() const {
  const Eigen::Vector3d w = SO3Log(rotation);
  Vector6d twist;
  twist.head<3>() = SO3LeftJacobianInverse(w) * translation;
  twist.tail<3>() = w;
  return twist;
}

Rigid3 Rigid3::Inverse() const {
  const Eigen::Matrix3d rt = rotation.transpose();
  return {rt, -(rt * translation)};
}

Eigen::Matrix4d Rigid3::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Matrix6d Rigid3::VelocityTwistMatrix() const {
  Matrix6d m = Matrix6d::Zero();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 3>() = Hat(translation) * rotation;
  m.bottomRightCorner<3, 3>() = rotation;
  return m;
}

}  // namespace autotour
