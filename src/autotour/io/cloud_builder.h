#pragma once

// Shared by all readers: turns decoded double coordinates into float positions relative to the
// cloud's origin, drops or rejects non-finite points, and collects warnings. Inline and
// non-virtual so that readers can call it per point in their hot loop.
//
// Origin policy (documented in docs/formats.md): the first finite point, rounded to a multiple of
// 1024 scene units when any coordinate of it exceeds 1024 in magnitude, else (0, 0, 0). Local
// scans thus keep their coordinates; georeferenced ones (10^5..10^6) keep sub-millimetre floats
// across tens of kilometres.

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/point_cloud.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/core/memory.h"
#include "autotour/io/read_scan.h"

namespace autotour::io {

// Coordinates beyond +-kMaxCoordinate scene units are invalid like NaN/Inf: the float offsets from
// the origin of two valid points then differ by at most 2e30, far inside float range (3.4e38),
// whereas a point at 1e300 next to one at 0 would store an infinite offset.
inline constexpr double kMaxCoordinate = 1e30;
inline bool ValidCoordinate(double v) { return std::abs(v) <= kMaxCoordinate; }  // false for NaN

inline double OriginComponentFor(double v) {
  return std::abs(v) > 1024.0 ? std::round(v / 1024.0) * 1024.0 : 0.0;
}
inline Eigen::Vector3d OriginFor(double x, double y, double z) {
  return {OriginComponentFor(x), OriginComponentFor(y), OriginComponentFor(z)};
}

// The intensities of a scan without colour (for the grey fallback), in the same storage as the
// points (ReadOptions::point_storage).
using IntensityVector = std::vector<float, FileArenaAllocator<float>>;

class CloudBuilder {
 public:
  // `scan` receives points and info; `nan_is_missing_return` is the PCD convention; `intensity`
  // (may be null) is the readers' intensity array, moved to the heap with the points when the
  // storage's disk lacks the room (CheckMemoryFor).
  CloudBuilder(Scan* scan, const ReadOptions& options, bool nan_is_missing_return = false,
               IntensityVector* intensity = nullptr)
      : scan_(scan),
        options_(options),
        nan_is_missing_return_(nan_is_missing_return),
        intensity_(intensity) {
    if (options_.point_storage)
      scan_->cloud.points = PointVector(PointAllocator(options_.point_storage));
  }

  void Reserve(std::uint64_t n) {
    CheckMemoryFor(n);
    scan_->cloud.points.reserve(n);
  }

  // Refuses (InputError) a scan of n points whose point array (and intensities) would not fit in
  // the memory left (core/memory.h), before allocating it. With ReadOptions::point_storage the
  // point array (and the intensities, when as big as the arena's min_bytes) is file-backed: it
  // needs disk space in the arena's directory, and memory only for what stays on the heap; when
  // the disk lacks the room, the points and intensities go to the heap.
  void CheckMemoryFor(std::uint64_t n) {
    const std::string what = "reading the scan's " + std::to_string(n) + " points";
    const std::uint64_t points_bytes = n * sizeof(Point), intensity_bytes = n * sizeof(float);
    const std::shared_ptr<FileArena> arena = scan_->cloud.points.get_allocator().arena();
    if (arena && arena->Takes(points_bytes)) {
      const std::uint64_t on_disk =
          points_bytes + (arena->Takes(intensity_bytes) ? intensity_bytes : 0);
      const std::uint64_t free = arena->FreeBytes();
      if (on_disk <= free) {
        CheckMemory(points_bytes + intensity_bytes - on_disk, what, scan_->info.path, on_disk);
        return;
      }
      spdlog::warn(
          "{} MiB of disk space needed for the points in {}, {} MiB free: reading them into memory",
          on_disk >> 20, arena->directory(), free >> 20);
      PointVector heap(scan_->cloud.points.begin(), scan_->cloud.points.end());
      scan_->cloud.points = std::move(heap);  // the allocator goes with it (the heap)
      if (intensity_ != nullptr) {
        IntensityVector heap_intensity(intensity_->begin(), intensity_->end());
        *intensity_ = std::move(heap_intensity);
      }
    }
    CheckMemory(points_bytes + intensity_bytes, what, scan_->info.path);
  }

  // Adds one point from world (file) coordinates; returns false when it was dropped.
  // `index` is the point's index in the file, for the error message.
  bool Add(double x, double y, double z, std::uint8_t r, std::uint8_t g, std::uint8_t b,
           std::uint64_t index) {
    if (!(ValidCoordinate(x) && ValidCoordinate(y) && ValidCoordinate(z))) {
      HandleInvalid(x, y, z, index);
      return false;
    }
    if (!has_origin_) {
      scan_->cloud.origin = OriginFor(x, y, z);
      has_origin_ = true;
    }
    const Eigen::Vector3d& o = scan_->cloud.origin;
    scan_->cloud.points.push_back(Point{static_cast<float>(x - o.x()),
                                        static_cast<float>(y - o.y()),
                                        static_cast<float>(z - o.z()), r, g, b, 0});
    return true;
  }

  // Applies the rules for a point with a NaN, Inf or out-of-range coordinate (drop and count, or
  // throw); called by Add and by the readers that write points directly (fast paths).
  void HandleInvalid(double x, double y, double z, std::uint64_t index) {
    const bool is_nan = std::isnan(x) || std::isnan(y) || std::isnan(z);
    if ((is_nan && nan_is_missing_return_) || options_.drop_invalid) {
      ++scan_->info.dropped;
      return;
    }
    const bool finite = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
    throw InputError("point " + std::to_string(index) +
                         (finite ? " has a coordinate beyond +-1e30"
                                 : std::string(" has a non-finite coordinate (") +
                                       (is_nan ? "nan" : "inf") + ")") +
                         "; pass --drop-invalid to drop such points",
                     scan_->info.path);
  }

  bool has_origin() const { return has_origin_; }
  void set_origin(const Eigen::Vector3d& origin) {
    scan_->cloud.origin = origin;
    has_origin_ = true;
  }

  void Warn(const std::string& message) {
    scan_->info.warnings.push_back(message);
    spdlog::warn("{} ({})", message, scan_->info.path);
  }

  Scan& scan() { return *scan_; }
  const ReadOptions& options() const { return options_; }

 private:
  Scan* scan_;
  ReadOptions options_;
  bool nan_is_missing_return_;
  IntensityVector* intensity_;
  bool has_origin_ = false;
};

// Colour fallbacks for scans without RGB (entropy needs luminance). Both are documented in
// docs/formats.md and announced by a warning.
//  * intensity as grey: values mapped linearly from [p1, p99] percentile to [0, 255];
//  * otherwise a height ramp: a perceptual colour map (viridis-like) over world z, min..max.
// The percentiles are those nth_element gives on a copy of the finite values; up to 2^16 values
// it does just that, beyond it two passes of 2^16-bin histograms over the values' bits select
// them without a copy (the scan may be larger than the RAM).
void ColorizeFromIntensity(std::span<const float> intensity, PointCloud* cloud);
void ColorizeByHeight(PointCloud* cloud);
// Their parts, for points coloured a few at a time (pipeline/copc_octree.h, nodes on demand):
// the [p1, p99] range of the finite values ({0, 0} without any), one value's grey in that range,
// and one point's height-ramp colour for z in [lo, hi].
std::array<double, 2> IntensityRange(std::span<const float> intensity);
std::uint8_t IntensityGrey(float x, double lo, double hi);
void HeightRampColor(float z, float lo, float hi, Point* p);

// Finishes a read: fills points count, checks that something was read, applies the colour
// fallback when the file had none (intensity may be empty).
void FinishScan(CloudBuilder* builder, const IntensityVector& intensity);

}  // namespace autotour::io
