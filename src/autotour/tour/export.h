#pragma once

// A finished tour's camera path written for other tools (`autotour export`, issue 17). Each
// writer takes the poses (cam_from_world, our camera frame: x right, y down, z forward), the
// pinhole intrinsics (pixel centres at integer coordinates, DESIGN.md) and, where the format
// names images, one file name per pose; the conventions of each format are converted here and
// stated in docs/formats.md ("Exports"):
//   * COLMAP text model (cameras.txt, images.txt, points3D.txt): world-to-camera quaternion
//     (w, x, y, z) and translation, the same camera frame; COLMAP's pixel centres are at +0.5,
//     so its cx, cy are ours + 0.5.
//   * nerfstudio transforms.json: camera-to-world in the OpenGL camera convention (x right, y up,
//     z backward: ours times diag(1, -1, -1)), fl_x, fl_y, cx, cy (pixel centres at +0.5), w, h.
//   * Open3D PinholeCameraTrajectory JSON: world-to-camera extrinsic (our camera frame), the
//     intrinsic matrix, both 4x4 / 3x3 in column-major order; pixel centres at integers.
//   * Blender: a script; the camera's world matrix is camera-to-world in the OpenGL axes (Blender's
//     camera looks along its -Z with +Y up), lens = fx * sensor_width / W, shift from cx, cy
//     (centres at +0.5) in units of the image's larger side.
//   * CSV: step, time, eye, pan, tilt, fx, fy, cx, cy; TUM: trajectory.tum's lines.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/camera/se3.h"

namespace autotour::tour {

// A coloured point of the scan for COLMAP's points3D.txt (world coordinates).
struct ExportPoint {
  Eigen::Vector3d position;
  std::uint8_t r = 0, g = 0, b = 0;
};

// COLMAP 3.x text model in `dir` (created): one PINHOLE camera, one image per pose named
// image_names[i], the points with empty tracks.
void WriteColmapModel(const std::string& dir, const Intrinsics& intrinsics,
                      const std::vector<Rigid3>& cam_from_world,
                      const std::vector<std::string>& image_names,
                      const std::vector<ExportPoint>& points);

// nerfstudio's transforms.json at `path`, frames with file_path image_names[i] (relative to it).
void WriteNerfstudio(const std::string& path, const Intrinsics& intrinsics,
                     const std::vector<Rigid3>& cam_from_world,
                     const std::vector<std::string>& image_names);

// Open3D's PinholeCameraTrajectory JSON at `path` (o3d.io.read_pinhole_camera_trajectory).
void WriteOpen3dTrajectory(const std::string& path, const Intrinsics& intrinsics,
                           const std::vector<Rigid3>& cam_from_world);

// A Python script for Blender (3.x, `blender -b --python SCRIPT [-- OUT.blend]`, or its text
// editor) that builds a camera named "autotour" with one keyframe per pose (frame i + 1, `fps`
// frames per second; sensor width 36 mm, the focal length in millimetres from fx, the shift from
// the principal point) and, with points, the scan subsampled as a mesh of vertices named
// "autotour scan" with a "Col" colour attribute; given an argument OUT.blend after "--" it saves
// the scene there (no other argument is ever written to).
// Positions are relative to `origin` (Blender keeps them in float: a georeferenced scan at 10^6
// would lose centimetres), which the script records as the scene's "autotour_origin".
void WriteBlenderScript(const std::string& path, const Intrinsics& intrinsics,
                        const std::vector<Rigid3>& cam_from_world, double fps,
                        const std::vector<ExportPoint>& points, const Eigen::Vector3d& origin);

// One row per pose: step,time,x,y,z,pan_deg,tilt_deg,fx,fy,cx,cy (times t[i], poses in the
// frame `frame`).
void WriteCsvTrajectory(const std::string& path, const Intrinsics& intrinsics,
                        const std::vector<double>& t, const std::vector<Pose5>& poses);

}  // namespace autotour::tour
