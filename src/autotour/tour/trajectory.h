#pragma once

// trajectory.tum: the camera path in the TUM RGB-D benchmark format (Sturm et al. 2012), read by
// evo, the TUM tools, COLMAP scripts and most SLAM evaluations. One line per step:
//
//     t tx ty tz qx qy qz qw
//
// t in seconds (step / fps), (tx, ty, tz) the camera centre in world (file) coordinates and
// (qx, qy, qz, qw) the unit quaternion of the rotation world_from_cam, i.e. the pose is
// camera-to-world: x_in_world = R(q) x_in_cam + t. The camera frame is OpenCV's (x right, y down,
// z forward). The quaternion has qw >= 0 (q and -q are the same rotation; one is chosen so that
// files compare textually).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/camera/se3.h"

namespace autotour::tour {

// One pose of a TUM trajectory (camera-to-world).
struct TumPose {
  double t = 0.0;                                      // seconds
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // camera centre, world coords
  Eigen::Quaterniond world_from_cam = Eigen::Quaterniond::Identity();  // unit, w >= 0
};

// The TUM pose of a camera at time t: position = -R^T translation, rotation R^T, R =
// cam_from_world.rotation.
TumPose TumPoseFromCamFromWorld(double t, const Rigid3& cam_from_world);

// Inverse of TumPoseFromCamFromWorld.
Rigid3 CamFromWorldFromTumPose(const TumPose& pose);

// "t tx ty tz qx qy qz qw\n": t with 6 decimals, position with 6 (micrometres in metres, also at
// georeferenced magnitudes of 10^6), quaternion with 9.
std::string FormatTumLine(const TumPose& pose);

// Parses one line (8 numbers separated by blanks). Throws InputError(what, where).
TumPose ParseTumLine(std::string_view line, const std::string& where);

// Reads a whole TUM file; blank lines and lines starting with '#' are skipped. Throws
// InputError(what, path).
std::vector<TumPose> ReadTum(const std::string& path);

}  // namespace autotour::tour
