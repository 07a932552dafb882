#pragma once

// The raster parts of the report (report.h): frame thumbnails, the top-down density map of the
// scan, and their embedding as base64 PNG data URIs (the report is one offline file).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/render/frame.h"

namespace autotour::tour {

// A small RGB copy of a frame.
struct Thumbnail {
  int step = 0;
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, top row first
};

// An RGB image (row-major, top row first) reduced by an integer box filter so that its width is
// at most max_width.
Thumbnail MakeThumbnail(int step, int width, int height, const std::uint8_t* rgb,
                        int max_width = 320);
// The same for a frame's RGB.
Thumbnail MakeThumbnail(int step, const render::Frame& frame, int max_width = 320);

// The scan seen from above: point density per cell of a grid on the plane orthogonal to up,
// with coordinates (a, b) = (x . f0, x . l0) of the camera frame (pose5.h), a to the right and
// b upwards in the image (the view from +up, looking down).
struct TopDownMap {
  int width = 0, height = 0;
  std::vector<std::uint8_t> grey;   // row-major, top row = largest b; white = no point
  double a_min = 0.0, b_min = 0.0;  // world coordinates of the grid's lower-left corner
  double cell = 1.0;                // cell side, scene units
  double a_max() const { return a_min + width * cell; }
  double b_max() const { return b_min + height * cell; }
};

// The density map of a cloud (log of the count per cell after a 3x3 box filter, darker =
// denser; white where the 3x3 neighbourhood is empty), at most max_side cells along the longer
// side. An empty cloud gives an empty map.
TopDownMap ComputeTopDownMap(const PointCloud& cloud, const CameraFrame& frame, int max_side = 400);

// The coverage map seen from above (features/coverage.h): on a grid of the same plane, each cell
// holding surface voxels tinted from red (none of its voxels seen) to green (all seen), RGBA with
// alpha 0 where no voxel projects.
struct CoverageOverlay {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // row-major, top row = largest b
  double a_min = 0.0, b_min = 0.0, cell = 1.0;
  double a_max() const { return a_min + width * cell; }
  double b_max() const { return b_min + height * cell; }
};

// The overlay of the voxel centres seen and not seen (world frame), cells of side `cell` (at
// least 1/max_side of the longer extent).
CoverageOverlay ComputeCoverageOverlay(const std::vector<Eigen::Vector3d>& seen,
                                       const std::vector<Eigen::Vector3d>& unseen,
                                       const CameraFrame& frame, double cell, int max_side = 400);

// An 8-bit PNG file's bytes (channels 1, 3 or 4; row-major, top row first).
std::string EncodePng(int width, int height, int channels, const std::uint8_t* pixels);

// Standard base64 (RFC 4648, with padding).
std::string Base64(std::string_view bytes);

// "data:image/png;base64,..." of an image.
std::string PngDataUri(int width, int height, int channels, const std::uint8_t* pixels);

}  // namespace autotour::tour
