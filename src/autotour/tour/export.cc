#include "autotour/tour/export.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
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

void WriteBlenderScript(const std::string& path, const Intrinsics& k,
                        const std::vector<Rigid3>& cam_from_world, double fps,
                        const std::vector<ExportPoint>& points, const Eigen::Vector3d& origin) {
  constexpr double kSensorWidthMm = 36.0;
  const double larger = std::max(k.width, k.height);
  std::string s = fmt::format(
      "# Written by autotour export --format blender: the tour's camera, one keyframe per step,\n"
      "# and (when exported with points) the scan subsampled as a mesh of vertices.\n"
      "# Run: blender -b --python THIS.py [-- OUT.blend]   (or open it in Blender's text editor)\n"
      "import sys\n"
      "import bpy\n"
      "from mathutils import Matrix\n\n"
      "# Positions are relative to ORIGIN, the scan's coordinates minus it (Blender's are float).\n"
      "ORIGIN = ({:.17g}, {:.17g}, {:.17g})\n"
      "POSES = [  # camera-to-world 4x4, rows, OpenGL camera axes (x right, y up, z backward)\n",
      origin.x(), origin.y(), origin.z());
  for (const Rigid3& pose : cam_from_world) {
    Eigen::Matrix4d m = WorldFromCam(pose, Eigen::Vector3d(1, -1, -1));
    m.topRightCorner<3, 1>() -= origin;
    s += "    (";
    for (int r = 0; r < 4; ++r) {
      s += fmt::format("({:.17g}, {:.17g}, {:.17g}, {:.17g}){}", m(r, 0), m(r, 1), m(r, 2), m(r, 3),
                       r < 3 ? ", " : "");
    }
    s += "),\n";
  }
  s += "]\nPOINTS = [  # x, y, z, r, g, b (0-255)\n";
  for (const ExportPoint& p : points) {
    const Eigen::Vector3d x = p.position - origin;
    s += fmt::format("    ({:.9g}, {:.9g}, {:.9g}, {}, {}, {}),\n", x.x(), x.y(), x.z(), p.r, p.g,
                     p.b);
  }
  s += fmt::format(
      "]\n\n"
      "scene = bpy.context.scene\n"
      "scene['autotour_origin'] = ORIGIN\n"
      "scene.render.resolution_x = {w}\n"
      "scene.render.resolution_y = {h}\n"
      "scene.render.resolution_percentage = 100\n"
      "scene.render.pixel_aspect_x = 1.0\n"
      "scene.render.pixel_aspect_y = {aspect:.17g}\n"
      "scene.render.fps = {fps}\n"
      "scene.render.fps_base = {fps_base:.17g}\n"
      "scene.frame_start = 1\n"
      "scene.frame_end = len(POSES)\n"
      "data = bpy.data.cameras.new('autotour')\n"
      "data.sensor_fit = 'HORIZONTAL'\n"
      "data.sensor_width = {sensor:.17g}\n"
      "data.lens = {lens:.17g}\n"
      "data.shift_x = {shift_x:.17g}\n"
      "data.shift_y = {shift_y:.17g}\n"
      "data.clip_start = 0.01\n"
      "data.clip_end = 1e6\n"
      "camera = bpy.data.objects.new('autotour', data)\n"
      "scene.collection.objects.link(camera)\n"
      "scene.camera = camera\n"
      "camera.rotation_mode = 'QUATERNION'\n"
      "for i, m in enumerate(POSES):\n"
      "    camera.matrix_world = Matrix(m)\n"
      "    camera.keyframe_insert('location', frame=i + 1)\n"
      "    camera.keyframe_insert('rotation_quaternion', frame=i + 1)\n"
      "if camera.animation_data and camera.animation_data.action:\n"
      "    for curve in camera.animation_data.action.fcurves:\n"
      "        for key in curve.keyframe_points:\n"
      "            key.interpolation = 'LINEAR'\n"
      "if POINTS:\n"
      "    mesh = bpy.data.meshes.new('autotour scan')\n"
      "    mesh.from_pydata([p[:3] for p in POINTS], [], [])\n"
      "    colour = mesh.attributes.new('Col', 'FLOAT_COLOR', 'POINT')\n"
      "    for i, p in enumerate(POINTS):\n"
      "        colour.data[i].color = (p[3] / 255.0, p[4] / 255.0, p[5] / 255.0, 1.0)\n"
      "    scene.collection.objects.link(bpy.data.objects.new('autotour scan', mesh))\n"
      "scene.frame_set(1)\n"
      "# After '--', the first argument ending in .blend names the file to save (others are left\n"
      "# to the scripts that run after this one).\n"
      "args = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []\n"
      "blend = next((a for a in args if a.endswith('.blend')), None)\n"
      "if blend:\n"
      "    bpy.ops.wm.save_as_mainfile(filepath=blend)\n",
      fmt::arg("w", k.width), fmt::arg("h", k.height), fmt::arg("aspect", k.fx / k.fy),
      fmt::arg("fps", static_cast<int>(std::ceil(fps))), fmt::arg("fps_base", std::ceil(fps) / fps),
      fmt::arg("sensor", kSensorWidthMm), fmt::arg("lens", k.fx * kSensorWidthMm / k.width),
      fmt::arg("shift_x", -((k.cx + 0.5) - 0.5 * k.width) / larger),
      fmt::arg("shift_y", ((k.cy + 0.5) - 0.5 * k.height) / larger));
  WriteFileAtomic(path, s);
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
