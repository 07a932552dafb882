#pragma once

// Local point spacing, stored per point in Point::spacing_code, so that the renderer's splats
// follow the density of each region of the scan (a Kinect view is 3x denser at 1.8 m than at
// 5.4 m; an aerial LAS is denser where flight lines overlap). The LOD octree sets the same code
// per level, so one mechanism serves both.
//
// Estimate: points are binned in cubic cells of side h = kCellsPerSpacing * global spacing; a
// surface crossing a cell with n points has a spacing proportional to h / sqrt(n). The raw values
// are then scaled so that their median over all points equals the global median nearest-neighbour
// spacing (the scale the renderer's splat_scale is tuned for), and clamped to
// [global / kMaxRatio, global * kMaxRatio] so isolated outliers do not become huge splats.

#include <cstdint>

#include "autotour/cloud/point_cloud.h"

namespace autotour {

// Spacing codes: 0 = unknown; otherwise spacing = kSpacingCodeBase * 2^(code / 8) scene units,
// i.e. 9 % steps from 1e-6 to about 4e3 scene units.
inline constexpr double kSpacingCodeBase = 1e-6;
std::uint8_t EncodeSpacing(double spacing);
double DecodeSpacing(std::uint8_t code);

struct LocalSpacingOptions {
  double cells_per_spacing = 8.0;  // cell side in units of the global spacing (~64 points a cell)
  double max_ratio = 4.0;          // clamp of local / global spacing (both ways)
};

// Sets spacing_code of every point. `global_spacing` is the median nearest-neighbour distance
// (EstimateSpacing); if it is 0 (degenerate cloud), all codes are set to 0.
void AssignLocalSpacing(double global_spacing, PointCloud* cloud,
                        const LocalSpacingOptions& options = {});

}  // namespace autotour
