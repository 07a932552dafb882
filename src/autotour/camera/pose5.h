#pragma once

// The 5-DOF camera pose q = (tx, ty, tz, pan, tilt) of paper Sec. 2.2 ("Managing rotations"),
// its robot Jacobian cJc (paper Eq. 21) and the point interaction matrices L_x, L_u (Eq. 9-10).
//
// Pose (DESIGN.md, "Conventions", a contract). With the world up vector `up` (unit):
//   f0 = world +X projected on the plane orthogonal to up, normalised (world +Y when up is
//        parallel to X),                   l0 = up x f0 (so pan turns counter-clockwise about up),
//   forward = cos(tilt) (cos(pan) f0 + sin(pan) l0) + sin(tilt) up,
//   right   = normalize(forward x up),     down = forward x right,
//   cam_from_world.rotation has rows (right, down, forward), cam_from_world.translation = -R eye.
// The camera's x axis (right) is always horizontal: there is no roll. tilt > 0 looks up.
// Example: with up = (0, -1, 0) (a Kinect/OpenCV-style Y-down scan), q = (0, 0, 0, 90 deg, 0) is
// the identity camera.
//
// Camera velocity twist (DESIGN.md: [v, w], expressed in the camera frame; ViSP's camera
// velocity): v is the velocity of the camera's optical centre and w its angular velocity, both
// expressed in the (current) camera frame. A static world point then moves in the camera frame as
//
//     d(x_in_cam)/dt = -v - w x x_in_cam,                                             (*)
//
// which is the convention of the classical interaction matrix L_x below (Chaumette & Hutchinson
// 2006, ViSP `vpFeaturePoint`). For a finite step, following the twist xi for unit time moves the
// camera to (se3.h; ViSP `vpExponentialMap::direct`)
//
//     old_cam_from_new_cam = Rigid3::Exp(xi),
//     new_cam_from_world   = Rigid3::Exp(xi)^-1 * old_cam_from_world.
//
// The robot Jacobian J = CameraTwistFromQDot(q) (= cJc, paper Eq. 21) maps dq to that twist:
//
//     CamFromWorld(q + dq) = Rigid3::Exp(J dq)^-1 * CamFromWorld(q) + O(|dq|^2),
//     equivalently J = d/d(dq) Log( CamFromWorld(q) * CamFromWorld(q + dq)^-1 ) at dq = 0,
//
// and, for any static world point, d(x_in_cam)/dq = [-I, [x_in_cam]x] J (from (*)). Both
// identities are tested against central differences in pose5_test.cc. Hence the chain rule used
// by the controller (paper Eq. 22-23): d(feature)/dq = L * J, e.g. du/dq = L_u J.

#include <Eigen/Core>
#include <numbers>
#include <string_view>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/se3.h"
#include "autotour/core/error.h"

namespace autotour {

using Vector5d = Eigen::Matrix<double, 5, 1>;

// Angle conversions (degrees only on the command line and in reports; radians inside).
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr double DegToRad(double deg) { return deg * kRadPerDeg; }
constexpr double RadToDeg(double rad) { return rad / kRadPerDeg; }

// The 5 operational degrees of freedom q = (tx, ty, tz, pan, tilt) (paper Sec. 2.2).
struct Pose5 {
  Eigen::Vector3d eye = Eigen::Vector3d::Zero();  // (tx, ty, tz): optical centre, world coords
  double pan = 0.0;   // radians, counter-clockwise about up from f0 (not wrapped)
  double tilt = 0.0;  // radians, > 0 looks up; kept inside +-(pi/2 - margin) by ClampTilt

  // q as a 5-vector (tx, ty, tz, pan, tilt), the order of CameraTwistFromQDot's columns.
  Vector5d ToVector() const;
  // Inverse of ToVector.
  static Pose5 FromVector(const Vector5d& q);
};

// q + dq (paper Eq. 24: q_{k+1} = q_k + dq_kf), dq in the order of Pose5::ToVector.
Pose5 operator+(const Pose5& q, const Vector5d& dq);

// The world up vector and the reference directions derived from it (see the top of this file),
// all unit vectors in world coordinates; (f0, l0, up) is a right-handed orthonormal basis.
// Default: up = +Z, f0 = +X, l0 = +Y.
struct CameraFrame {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d f0 = Eigen::Vector3d::UnitX();
  Eigen::Vector3d l0 = Eigen::Vector3d::UnitY();

  // The frame of an up vector of any positive length (it is normalised). f0 falls back to the
  // projection of world +Y when the projection of +X is shorter than 1e-6 (up parallel to X).
  // Throws InputError(what, where) when up is zero or not finite.
  static CameraFrame FromUp(const Eigen::Vector3d& up, std::string_view where = "--up");
};

// Parses `--up ux,uy,uz` into a CameraFrame. Throws InputError(what, flag).
CameraFrame ParseUp(std::string_view text, std::string_view flag = "--up");

// The pose X,Y,Z (scene units), PAN, TILT (degrees) as the CLI's --pose gives it (the Python
// module's tuples too): InputError naming `where` for a non-finite number or |tilt| >= 90.
Pose5 PoseFromDegrees(double x, double y, double z, double pan_deg, double tilt_deg,
                      std::string_view where);

// Parses `--pose X,Y,Z,PAN,TILT` (world units, then degrees) into a Pose5 in radians. Throws
// InputError(what, flag) unless there are five finite numbers with |TILT| < 90 (at +-90 the view
// direction is parallel to up and the camera's horizontal axis is undefined, see ClampTilt).
Pose5 ParsePose(std::string_view text, std::string_view flag = "--pose");

// The camera axes in world coordinates: rows of cam_from_world's rotation.
struct CameraAxes {
  Eigen::Vector3d right;    // camera +x, always orthogonal to up
  Eigen::Vector3d down;     // camera +y
  Eigen::Vector3d forward;  // camera +z, the optical axis
};

// The camera axes of pose q (formulas at the top of this file). right is computed in closed form
// as sign(cos tilt) (sin(pan) f0 - cos(pan) l0), which equals normalize(forward x up) whenever
// cos(tilt) != 0 and stays defined (no 0/0) as tilt approaches +-90 degrees.
CameraAxes AxesInWorld(const Pose5& q, const CameraFrame& frame);

// cam_from_world of pose q: rotation rows (right, down, forward), translation -R eye.
Rigid3 CamFromWorld(const Pose5& q, const CameraFrame& frame);

// The pose with the same optical centre and optical axis as cam_from_world: eye = -R^T t,
// pan = atan2(forward.l0, forward.f0) in (-pi, pi], tilt = asin(forward.up) in [-pi/2, pi/2].
// The inverse of CamFromWorld for a roll-free, upright rotation (right orthogonal to up, down.up
// <= 0): CamFromWorld(FromCamFromWorld(T)) = T. A rolled camera loses its roll. When forward is
// parallel to up (|tilt| = 90 deg) the pan is taken from the right axis instead.
Pose5 FromCamFromWorld(const Rigid3& cam_from_world, const CameraFrame& frame);

// Default margin of ClampTilt: 1 degree (in radians).
inline constexpr double kDefaultTiltMargin = DegToRad(1.0);

// Returns q with tilt clamped to [-(pi/2 - margin), pi/2 - margin] (margin in radians, in
// (0, pi/2); InputError(what, "tilt_margin") otherwise). The controller applies it after every
// update (Eq. 24). Why: at tilt = +-90 deg forward is parallel to up, forward x up = 0 and the
// camera's horizontal axis (hence the whole rotation) is undefined (pan and roll become the same
// axis); near it, the pan axis (up) approaches the optical axis, so a pan step mostly spins the
// image about its centre (the roll the 5-DOF model exists to exclude), to which entropy is nearly
// blind: the pan column of H cJc (Eq. 22) nearly vanishes and its pseudo-inverse can order huge
// pan steps; and crossing +-90 deg folds
// the parametrisation: (pan, 90 + e) is the same camera as (pan + 180, 90 - e), because the
// camera is never upside down, so the image would turn by 180 degrees in one step. With the
// margin the camera at most looks 89 degrees up or down and stays upright.
Pose5 ClampTilt(const Pose5& q, double margin = kDefaultTiltMargin);

// The robot Jacobian in the world frame, wJw of paper Eq. 21: the camera's velocity twist
// [v_O, w] expressed in the world frame with reference point at the world origin (ViSP's
// convention for a twist in frame w), per unit of dq. Columns (tx, ty, tz, pan, tilt):
//   translations: v_O = e_i, w = 0;   pan: w = up, v_O = eye x up;
//   tilt: w = r0 = sin(pan) f0 - cos(pan) l0 (the horizontal right axis), v_O = eye x r0.
Eigen::Matrix<double, 6, 5> WorldTwistFromQDot(const Pose5& q, const CameraFrame& frame);

// The robot Jacobian in the camera frame, cJc = cVw wJw (paper Eq. 21, cVw =
// CamFromWorld(q).VelocityTwistMatrix()): the camera velocity twist [v, w] (camera frame, see the
// top of this file) per unit of dq = (dtx, dty, dtz, dpan, dtilt) (world units, radians). In
// closed form, with R = cam_from_world.rotation,
//   v = R (dtx, dty, dtz),   w = (R up) dpan + (R r0) dtilt = (0, -cos t, sin t) dpan
//   + (1, 0, 0) dtilt   (for |tilt| < 90 deg).
// Exact relation (tested): CamFromWorld(q + dq) = Exp(J dq)^-1 * CamFromWorld(q) + O(|dq|^2).
Eigen::Matrix<double, 6, 5> CameraTwistFromQDot(const Pose5& q, const CameraFrame& frame);

// The interaction matrix L_x of the normalised image point (x, y) = (X/Z, Y/Z) of a static point
// at depth Z > 0 (camera units; +inf allowed: a point at infinity, e.g. background): d(x, y)/dt =
// L_x xi for the camera velocity twist xi = [v, w] (convention (*) above; Chaumette & Hutchinson
// 2006, Eq. 11; the L_x of paper Eq. 9):
//   [ -1/Z    0   x/Z    x y   -(1 + x^2)   y ]
//   [   0   -1/Z  y/Z  1 + y^2    -x y     -x ]
// At Z = +inf the translational columns are 0. Inline: evaluated once per pixel.
inline Eigen::Matrix<double, 2, 6> InteractionMatrixXY(double x, double y, double Z) {
  AT_CHECK_MSG(Z > 0.0, "depth must be positive (or +inf)");
  const double inv_z = 1.0 / Z;  // 0 for Z = +inf
  Eigen::Matrix<double, 2, 6> L;
  L << -inv_z, 0.0, x * inv_z, x * y, -(1.0 + x * x), y,  //
      0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x;
  return L;
}

// The interaction matrix of the pixel point (u, v) at depth Z (paper Eq. 9-10): L_u = du/dx L_x
// = diag(fx, fy) L_x(x, y, Z) with (x, y) = ((u - cx)/fx, (v - cy)/fy). Pixels per unit twist.
inline Eigen::Matrix<double, 2, 6> InteractionMatrixUV(const Intrinsics& intrinsics, double u,
                                                       double v, double Z) {
  const Eigen::Vector2d xy = intrinsics.Normalize(u, v);
  Eigen::Matrix<double, 2, 6> L = InteractionMatrixXY(xy.x(), xy.y(), Z);
  L.row(0) *= intrinsics.fx;
  L.row(1) *= intrinsics.fy;
  return L;
}

}  // namespace autotour
