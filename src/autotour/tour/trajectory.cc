#include "autotour/tour/trajectory.h"

#include <fmt/format.h>

#include <charconv>
#include <fstream>

#include "autotour/core/error.h"

namespace autotour::tour {

TumPose TumPoseFromCamFromWorld(double t, const Rigid3& cam_from_world) {
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.transpose();
  TumPose pose;
  pose.t = t;
  pose.position = -world_from_cam * cam_from_world.translation;
  pose.world_from_cam = Eigen::Quaterniond(world_from_cam).normalized();
  if (pose.world_from_cam.w() < 0.0) pose.world_from_cam.coeffs() *= -1.0;
  return pose;
}

Rigid3 CamFromWorldFromTumPose(const TumPose& pose) {
  Rigid3 cam_from_world;
  cam_from_world.rotation = pose.world_from_cam.normalized().toRotationMatrix().transpose();
  cam_from_world.translation = -cam_from_world.rotation * pose.position;
  return cam_from_world;
}

std::string FormatTumLine(const TumPose& pose) {
  const Eigen::Quaterniond& q = pose.world_from_cam;
  return fmt::format("{:.6f} {:.6f} {:.6f} {:.6f} {:.9f} {:.9f} {:.9f} {:.9f}\n", pose.t,
                     pose.position.x(), pose.position.y(), pose.position.z(), q.x(), q.y(), q.z(),
                     q.w());
}

TumPose ParseTumLine(std::string_view line, const std::string& where) {
  double v[8];
  const char* p = line.data();
  const char* end = line.data() + line.size();
  for (int i = 0; i < 8; ++i) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    const auto [next, ec] = std::from_chars(p, end, v[i]);
    if (ec != std::errc()) {
      throw InputError(fmt::format("TUM line needs 8 numbers, field {} is not one", i + 1), where);
    }
    p = next;
  }
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
  if (p != end) throw InputError("TUM line has more than 8 fields", where);
  TumPose pose;
  pose.t = v[0];
  pose.position = {v[1], v[2], v[3]};
  pose.world_from_cam = Eigen::Quaterniond(v[7], v[4], v[5], v[6]);  // (w, x, y, z)
  if (std::abs(pose.world_from_cam.norm() - 1.0) > 1e-6) {
    throw InputError("TUM quaternion is not unit", where);
  }
  return pose;
}

std::vector<TumPose> ReadTum(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open", path);
  std::vector<TumPose> poses;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    poses.push_back(ParseTumLine(line, fmt::format("{}:{}", path, number)));
  }
  return poses;
}

}  // namespace autotour::tour
