#include "autotour/camera/pose5.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace autotour {
namespace {

// Below this length the projection of world +X on the horizontal plane is considered zero (up
// parallel to X) and f0 comes from world +Y instead (DESIGN.md).
constexpr double kParallelToX = 1e-6;

// The horizontal heading h = cos(pan) f0 + sin(pan) l0 and the horizontal right axis
// r0 = sin(pan) f0 - cos(pan) l0 = h x up (r0 x h = up, up x r0 = h).
struct Heading {
  Eigen::Vector3d h, r0;
};

Heading HeadingOf(double pan, const CameraFrame& frame) {
  const double c = std::cos(pan), s = std::sin(pan);
  return {c * frame.f0 + s * frame.l0, s * frame.f0 - c * frame.l0};
}

}  // namespace

Vector5d Pose5::ToVector() const {
  Vector5d q;
  q << eye, pan, tilt;
  return q;
}

Pose5 Pose5::FromVector(const Vector5d& q) {
  Pose5 pose;
  pose.eye = q.head<3>();
  pose.pan = q[3];
  pose.tilt = q[4];
  return pose;
}

Pose5 operator+(const Pose5& q, const Vector5d& dq) { return Pose5::FromVector(q.ToVector() + dq); }

CameraFrame CameraFrame::FromUp(const Eigen::Vector3d& up, std::string_view where) {
  const double norm = up.norm();
  if (!up.allFinite() || !(norm > 0.0) || !std::isfinite(norm)) {
    throw InputError(fmt::format("the up vector must be finite and non-zero, got ({}, {}, {})",
                                 up.x(), up.y(), up.z()),
                     std::string(where));
  }
  CameraFrame frame;
  frame.up = up / norm;
  Eigen::Vector3d f0 = Eigen::Vector3d::UnitX() - frame.up.x() * frame.up;
  if (f0.norm() < kParallelToX) f0 = Eigen::Vector3d::UnitY() - frame.up.y() * frame.up;
  frame.f0 = f0.normalized();
  frame.l0 = frame.up.cross(frame.f0);
  return frame;
}

CameraFrame ParseUp(std::string_view text, std::string_view flag) {
  const auto [x, y, z] = ParseNumbers<3>(text, flag);
  return CameraFrame::FromUp(Eigen::Vector3d(x, y, z), flag);
}

Pose5 PoseFromDegrees(double x, double y, double z, double pan_deg, double tilt_deg,
                      std::string_view where) {
  for (const double v : {x, y, z, pan_deg, tilt_deg}) {
    if (!std::isfinite(v)) throw InputError("a pose's numbers must be finite", std::string(where));
  }
  if (!(std::abs(tilt_deg) < 90.0)) {
    throw InputError(
        fmt::format("tilt must be strictly between -90 and 90 degrees, got {} (at +-90 the view "
                    "direction is parallel to up)",
                    tilt_deg),
        std::string(where));
  }
  Pose5 q;
  q.eye = Eigen::Vector3d(x, y, z);
  q.pan = DegToRad(pan_deg);
  q.tilt = DegToRad(tilt_deg);
  return q;
}

Pose5 ParsePose(std::string_view text, std::string_view flag) {
  const auto [x, y, z, pan_deg, tilt_deg] = ParseNumbers<5>(text, flag);
  return PoseFromDegrees(x, y, z, pan_deg, tilt_deg, flag);
}

CameraAxes AxesInWorld(const Pose5& q, const CameraFrame& frame) {
  const Heading heading = HeadingOf(q.pan, frame);
  const double ct = std::cos(q.tilt), st = std::sin(q.tilt);
  CameraAxes axes;
  axes.forward = ct * heading.h + st * frame.up;
  // normalize(forward x up) = normalize(cos(tilt) (h x up)) = sign(cos(tilt)) r0.
  axes.right = ct >= 0.0 ? heading.r0 : Eigen::Vector3d(-heading.r0);
  axes.down = axes.forward.cross(axes.right);
  return axes;
}

Rigid3 CamFromWorld(const Pose5& q, const CameraFrame& frame) {
  const CameraAxes axes = AxesInWorld(q, frame);
  Rigid3 cam_from_world;
  cam_from_world.rotation.row(0) = axes.right.transpose();
  cam_from_world.rotation.row(1) = axes.down.transpose();
  cam_from_world.rotation.row(2) = axes.forward.transpose();
  cam_from_world.translation = -(cam_from_world.rotation * q.eye);
  return cam_from_world;
}

Pose5 FromCamFromWorld(const Rigid3& cam_from_world, const CameraFrame& frame) {
  const Eigen::Matrix3d& R = cam_from_world.rotation;
  const Eigen::Vector3d forward = R.row(2).transpose();
  const double along_up = forward.dot(frame.up);
  const double along_f0 = forward.dot(frame.f0), along_l0 = forward.dot(frame.l0);
  const double horizontal = std::hypot(along_f0, along_l0);
  Pose5 q;
  q.eye = -(R.transpose() * cam_from_world.translation);
  q.tilt = std::atan2(along_up, horizontal);  // asin(forward.up), accurate near +-90 deg
  if (horizontal > 1e-12) {
    q.pan = std::atan2(along_l0, along_f0);
  } else {
    // Looking straight up or down: right = r0 = sin(pan) f0 - cos(pan) l0.
    const Eigen::Vector3d right = R.row(0).transpose();
    q.pan = std::atan2(right.dot(frame.f0), -right.dot(frame.l0));
  }
  return q;
}

Pose5 ClampTilt(const Pose5& q, double margin) {
  if (!(margin > 0.0 && margin < 0.5 * std::numbers::pi)) {
    throw InputError(
        fmt::format("the tilt margin must be in (0, 90) degrees, got {}", RadToDeg(margin)),
        "tilt_margin");
  }
  const double limit = 0.5 * std::numbers::pi - margin;
  Pose5 clamped = q;
  clamped.tilt = std::clamp(q.tilt, -limit, limit);
  return clamped;
}

Eigen::Matrix<double, 6, 5> WorldTwistFromQDot(const Pose5& q, const CameraFrame& frame) {
  const Heading heading = HeadingOf(q.pan, frame);
  Eigen::Matrix<double, 6, 5> J = Eigen::Matrix<double, 6, 5>::Zero();
  J.topLeftCorner<3, 3>().setIdentity();
  // A rotation w about an axis through the eye moves the body point at the world origin with
  // v_O = w x (0 - eye) = eye x w.
  J.block<3, 1>(0, 3) = q.eye.cross(frame.up);
  J.block<3, 1>(3, 3) = frame.up;
  J.block<3, 1>(0, 4) = q.eye.cross(heading.r0);
  J.block<3, 1>(3, 4) = heading.r0;
  return J;
}

Eigen::Matrix<double, 6, 5> CameraTwistFromQDot(const Pose5& q, const CameraFrame& frame) {
  // Closed form of cVw wJw (Eq. 21; the identity is tested): v = R d(eye), w = R w_in_world.
  const Rigid3 cam_from_world = CamFromWorld(q, frame);
  const Eigen::Matrix3d& R = cam_from_world.rotation;
  const Heading heading = HeadingOf(q.pan, frame);
  Eigen::Matrix<double, 6, 5> J = Eigen::Matrix<double, 6, 5>::Zero();
  J.topLeftCorner<3, 3>() = R;
  J.block<3, 1>(3, 3) = R * frame.up;
  J.block<3, 1>(3, 4) = R * heading.r0;
  return J;
}

}  // namespace autotour
