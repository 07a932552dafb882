#pragma once

// The scan's columns along the up axis (issue 19): for each cell of a grid on the plane orthogonal
// to up (cells of `cell_voxels` coverage-map voxels), the lowest and the highest surface voxel.
// The lowest is the floor (or the ground) beneath an eye, the highest its ceiling (or roof, or
// the top of what stands there): the automatic start keeps its eyes between them, the walk style
// keeps the eye in a band of heights above the floor. One storey: a building scanned on several
// levels has its lowest floor as the floor everywhere.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <utility>

#include "autotour/camera/pose5.h"
#include "autotour/features/coverage.h"

namespace autotour::features {

class FloorMap {
 public:
  FloorMap(const SurfaceVoxels& voxels, const CameraFrame& frame, int cell_voxels = 4);
  // The lowest and highest surface heights (along up: x . up, voxel centres -+ half a voxel) of
  // the column holding `x`, or of the nearest occupied column within `search` cells around it;
  // nullopt when there is none.
  std::optional<std::pair<double, double>> Column(const Eigen::Vector3d& x, int search = 2) const;
  double Height(const Eigen::Vector3d& x) const { return x.dot(frame_.up); }
  // The floor beneath `x`: the lowest surface of its column when that is at most `max_step` above
  // the scan's main floor (a step, a platform), else the main floor (the column's lowest surface
  // is furniture or a counter whose floor the scan missed); NaN where no column is near.
  double Floor(const Eigen::Vector3d& x, double max_step, int search = 2) const;
  // The main floor: the most common lowest height of the columns (bins of one voxel).
  double main_floor() const { return main_floor_; }
  double cell() const { return cell_; }

 private:
  std::pair<std::int64_t, std::int64_t> Cell(const Eigen::Vector3d& x) const;
  // Cell coordinates packed into one key (their low 32 bits each: unsigned, no overflow).
  static std::uint64_t Key(std::int64_t a, std::int64_t b) {
    return (static_cast<std::uint64_t>(a) << 32) ^ (static_cast<std::uint64_t>(b) & 0xffffffffULL);
  }
  CameraFrame frame_;
  double cell_ = 1.0;
  double main_floor_ = 0.0;
  std::unordered_map<std::uint64_t, std::pair<double, double>> range_;
};

}  // namespace autotour::features
