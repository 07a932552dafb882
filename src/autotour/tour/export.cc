#include "autotour/tour/export.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "autotour/core/error.h"
#include "autotour/tour/output_dir.h"

namespace autotour::tour {
namespace {

void CheckSizes(const std::vector<Rigid3>& poses, const std::vector<std::string>& names) {
  AT_CHECK(names.size() == poses.size());
}

// Camera-to-world 4x4 of a cam_from_world pose, with the camera axes multiplied by `axes`
// (diag(1, -1, -1): OpenCV to OpenGL).
Eigen::Matrix4d WorldFromCam(const Rigid3& cam_from_world, const Eigen::Vector3d& axes) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.transpose();
  m.topLeftCorner<3, 3>() = world_from_cam * axes.asDiagonal();
  m.topRightCorner<3, 1>() = -world_from_cam * cam_from_world.translation;
  return m;
}

}  // namespace

void WriteColmapModel(const std::string& dir, const Intrinsics& k,
                      const std::vector<Rigid3>& cam_from_world,
                      const std::vector<std::string>& image_names,
                      const std::vector<ExportPoint>& points) {
  CheckSizes(cam_from_world, image_names);
  std::filesystem::create_directories(dir);
  // COLMAP's image coordinates put the centre of the top-left pixel at (0.5, 0.5).
  WriteFileAtomic(dir + "/cameras.txt",
                  fmt::format("# Camera list with one line of data per camera:\n"
                              "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                              "# Number of cameras: 1\n"
                              "1 PINHOLE {} {} {:.17g} {:.17g} {:.17g} {:.17g}\n",
                              k.width, k.height, k.fx, k.fy, k.cx + 0.5, k.cy + 0.5));
  std::string images = fmt::format(
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      "# Number of images: {}, mean observations per image: 0\n",
      cam_from_world.size());
  for (std::size_t i = 0; i < cam_from_world.size(); ++i) {
    Eigen::Quaterniond q(cam_from_world[i].rotation);
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d& t = cam_from_world[i].translation;
    images += fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} 1 {}\n\n",
                          i + 1, q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z(), image_names[i]);
  }
  WriteFileAtomic(dir + "/images.txt", images);
  std::string pts = fmt::format(
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      "# Number of points: {}, mean track length: 0\n",
      points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ExportPoint& p = points[i];
    pts += fmt::format("{} {:.9g} {:.9g} {:.9g} {} {} {} 0\n", i + 1, p.position.x(),
                       p.position.y(), p.position.z(), p.r, p.g, p.b);
  }
  WriteFileAtomic(dir + "/points3D.txt", pts);
}

void WriteNerfstudio(const std::string& path, const Intrinsics& k,
                     const std::vector<Rigid3>& cam_from_world,
                     const std::vector<std::string>& image_names) {
  CheckSizes(cam_from_world, image_names);
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < cam_from_world.size(); ++i) {
    const Eigen::Matrix4d m = WorldFromCam(cam_from_world[i], Eigen::Vector3d(1, -1, -1));
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    frames.push_back({{"file_path", image_names[i]}, {"transform_matrix", rows}});
  }
  // nerfstudio casts the ray of pixel (i, j) through (i + 0.5, j + 0.5): centres at +0.5.
  const nlohmann::json j = {{"camera_model", "OPENCV"},
                            {"fl_x", k.fx},
                            {"fl_y", k.fy},
                            {"cx", k.cx + 0.5},
                            {"cy", k.cy + 0.5},
                            {"w", k.width},
                            {"h", k.height},
                            {"k1", 0.0},
                            {"k2", 0.0},
                            {"p1", 0.0},
                            {"p2", 0.0},
                            {"frames", frames}};
  WriteFileAtomic(path, j.dump(2) + "\n");
}

void WriteOpen3dTrajectory(const std::string& path, const Intrinsics& k,
                           const std::vector<Rigid3>& cam_from_world) {
  nlohmann::json parameters = nlohmann::json::array();
  // Column-major, as Open3D's JSON stores its Eigen matrices.
  const nlohmann::json intrinsic_matrix = {k.fx, 0.0, 0.0, 0.0, k.fy, 0.0, k.cx, k.cy, 1.0};
  for (const Rigid3& pose : cam_from_world) {
    Eigen::Matrix4d e = Eigen::Matrix4d::Identity();
    e.topLeftCorner<3, 3>() = pose.rotation;
    e.topRightCorner<3, 1>() = pose.translation;
    nlohmann::json extrinsic = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) extrinsic.push_back(e(r, c));
    }
    parameters.push_back(
        {{"class_name", "PinholeCameraParameters"},
         {"extrinsic", extrinsic},
         {"intrinsic",
          {{"width", k.width}, {"height", k.height}, {"intrinsic_matrix", intrinsic_matrix}}},
         {"version_major", 1},
         {"version_minor", 0}});
  }
  const nlohmann::json j = {{"class_name", "PinholeCameraTrajectory"},
                            {"parameters", parameters},
                            {"version_major", 1},
                            {"version_minor", 0}};
  WriteFileAtomic(path, j.dump(2) + "\n");
}

void WriteCsvTrajectory(const std::string& path, const Intrinsics& k, const std::vector<double>& t,
                        const std::vector<Pose5>& poses) {
  AT_CHECK(t.size() == poses.size());
  std::string s = "step,time,x,y,z,pan_deg,tilt_deg,fx,fy,cx,cy\n";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Pose5& q = poses[i];
    s += fmt::format("{},{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n",
                     i, t[i], q.eye.x(), q.eye.y(), q.eye.z(), RadToDeg(q.pan), RadToDeg(q.tilt),
                     k.fx, k.fy, k.cx, k.cy);
  }
  WriteFileAtomic(path, s);
}

}  // namespace autotour::tour
