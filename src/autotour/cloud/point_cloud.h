#pragma once

// A coloured point cloud as the rest of autotour sees it, whatever file it came from.
//
// Positions are float, relative to a double `origin` (DESIGN.md: georeferenced scans sit at
// 10^5..10^6 scene units, where a float alone loses centimetres):
//
//   x_in_world = origin + Vector3d(p.x, p.y, p.z)
//
// Each point is 16 bytes (xyz float + RGB8 + one spare byte) so the renderer streams one aligned
// 16-byte record per point.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autotour/core/enum_names.h"
#include "autotour/core/file_arena.h"

namespace autotour {

struct Point {
  float x, y, z;
  std::uint8_t r, g, b;
  std::uint8_t spacing_code;  // local spacing (cloud/local_spacing.h); 0 = unknown
};
static_assert(sizeof(Point) == 16);

// The point array: on the heap by default; in file-backed memory when built with
// PointAllocator(arena) (core/file_arena.h: what a scan read for its LOD octree uses). Elements
// are left uninitialised on resize(), so the readers do not pay for zero-filling memory they are
// about to overwrite. Copies of a PointVector are on the heap.
using PointAllocator = FileArenaAllocator<Point>;
using PointVector = std::vector<Point, PointAllocator>;

// Where the colours came from, so users and `info` can tell a real RGB scan from a fallback.
enum class ColorSource {
  kRgb8,       // 8-bit RGB in the file
  kRgb16,      // 16-bit RGB in the file, scaled to 8 bits (value >> 8)
  kRgbFloat,   // float RGB in [0, 1], scaled to 8 bits
  kIntensity,  // no RGB: intensity as grey (a documented fallback)
  kHeightRamp  // no RGB and no intensity: a colour ramp over height (a documented fallback)
};

// Their names (summary.json's and `info`'s color_source; core/enum_names.h).
inline constexpr EnumName<ColorSource> kColorSourceNames[] = {
    {ColorSource::kRgb8, "rgb8"},
    {ColorSource::kRgb16, "rgb16"},
    {ColorSource::kRgbFloat, "rgb-float"},
    {ColorSource::kIntensity, "intensity"},
    {ColorSource::kHeightRamp, "height-ramp"}};
const char* ToString(ColorSource source);

struct PointCloud {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  PointVector points;

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }

  Eigen::Vector3d WorldPosition(std::size_t i) const {
    const Point& p = points[i];
    return origin + Eigen::Vector3d(p.x, p.y, p.z);
  }
};

// Axis-aligned box in world (file) coordinates.
struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  bool IsEmpty() const { return (min.array() > max.array()).any(); }
  Eigen::Vector3d Extent() const {
    return IsEmpty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(max - min);
  }
  Eigen::Vector3d Center() const { return 0.5 * (min + max); }
};

// Bounding box of the points in world coordinates (computed from the data, never from a header).
BoundingBox ComputeBoundingBox(const PointCloud& cloud);

}  // namespace autotour
