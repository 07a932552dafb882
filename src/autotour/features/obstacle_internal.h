#pragma once

// The state shared by the two back ends of ObstacleField (obstacle.h): the scan and its voxel
// centroids through SpatialGrid (obstacle.cc), and the LOD octree (obstacle_octree.cc). Only
// those two files include it.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "autotour/cloud/octree.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/cloud/spatial_grid.h"
#include "autotour/features/obstacle.h"

namespace autotour::features {
namespace obstacle_internal {

// Distances below kMinDistance * radius count as that distance (see the top of obstacle.cc).
constexpr double kMinDistance = 1e-6;

// The sums of one voxel's points: its key, the packed lattice coordinates x-major plus one
// (PackCellKey(z, y, x) + 1, cloud/cell_hash.h: the + 1 once marked empty slots and stays, as the
// slot order of obstacle_octree.cc's VoxelTable, hence the order of the cost's sum, hashes it),
// the sums of their coordinates and their count.
struct VoxelSum {
  std::uint64_t key = 0;
  double x = 0, y = 0, z = 0;
  std::uint32_t count = 0;
};

// The voxel sums of one octree node's points, by cell of its 4^3 grid (one list when the node
// is not sorted or its cells are less than four voxels across): bounds[k] .. bounds[k + 1] is
// cell k's run of points.
struct NodeVoxels {
  std::vector<std::uint64_t> bounds;
  std::vector<std::unique_ptr<const std::vector<VoxelSum>>> sums;  // null until computed
};

}  // namespace obstacle_internal

// The scan's grid (raw counts, nearest point, and the cost when voxel = 0) and, when voxel > 0,
// the voxel centroids with their own grid (the cost). Heap-held so that the grids' pointers to
// `voxels` survive moves of the ObstacleField. In LOD mode (`octree` set), the caches of
// obstacle_octree.cc instead.
struct ObstacleField::Impl {
  const PointCloud* cloud = nullptr;  // the scan (not owned, must outlive the field)
  SpatialGrid raw;                    // over the scan
  PointCloud voxels;                  // voxel centroids (empty when voxel = 0)
  SpatialGrid voxel_grid;             // over `voxels`
  double voxel = 0.0;                 // voxel side used (options.voxel unless enlarged)
  const Octree* octree = nullptr;     // LOD mode: queries gather from the octree instead
  // LOD mode, voxelised: per node, the voxel sums of its own points by cell, computed when a
  // query first reaches the cell and kept (dropped all at once past kMaxCachedVoxels).
  std::mutex mutex;
  std::vector<std::unique_ptr<obstacle_internal::NodeVoxels>> node_voxels;
  std::size_t cached_voxels = 0;
  static constexpr std::size_t kMaxCachedVoxels = 20'000'000;
  // LOD mode: per sorted node, its MortonLeafRuns (16 KiB), computed when the nearest-point search
  // first reaches it and kept (dropped all at once past kMaxCachedRuns nodes).
  std::vector<std::unique_ptr<const std::vector<std::uint32_t>>> node_runs;
  std::size_t cached_runs = 0;
  static constexpr std::size_t kMaxCachedRuns = 4096;
};

}  // namespace autotour::features
