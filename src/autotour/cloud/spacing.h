#pragma once

// Point spacing: the median distance from a point to its nearest neighbour, estimated on a
// deterministic sample of query points against the *whole* cloud (exact nearest neighbours, not
// an approximation from the bounding box). Used by `info`, by the renderer's splat size and by
// the LOD's level spacing.

#include <cstdint>
#include <span>

#include "autotour/cloud/point_cloud.h"

namespace autotour {

struct SpacingOptions {
  int queries = 2000;      // sampled query points (fewer if the cloud is smaller)
  std::uint64_t seed = 1;  // sampling seed: the same cloud gives the same estimate
  int threads = 0;         // for the passes over the whole cloud; 0: all cores. The estimate
                           // does not depend on it.
};

struct SpacingEstimate {
  double median = 0.0;  // median nearest-neighbour distance, scene units
  double p90 = 0.0;     // 90th percentile
  int queries = 0;      // queries used
};

// Duplicated positions count as distance 0. A cloud of fewer than 2 points has spacing 0.
// Memory: O(queries + 20,000), nothing per point of the cloud (it works on the points in place,
// which may be a file-backed array larger than the RAM).
SpacingEstimate EstimateSpacing(std::span<const Point> points, const SpacingOptions& options = {});
inline SpacingEstimate EstimateSpacing(const PointCloud& cloud,
                                       const SpacingOptions& options = {}) {
  return EstimateSpacing(std::span<const Point>(cloud.points), options);
}

}  // namespace autotour
