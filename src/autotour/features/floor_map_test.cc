#include "autotour/features/floor_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "autotour/synth/synthetic_scenes.h"

namespace autotour::features {
namespace {

// A floor at z = 0 (4 x 4 m, missing under a counter), a counter top at 0.9 m over the gap, and a
// platform at 0.3 m: the main floor is 0; beneath the platform the floor is the platform (a step
// below walk.step = 0.5), beneath the counter the main floor (furniture on a floor the scan
// missed).
TEST(FloorMap, MainFloorStepsAndFurniture) {
  PointCloud c;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY();
  const auto grey = synth::Solid({0.5f, 0.5f, 0.5f});
  // The floor, x in [0, 3], around the platform's square [0.5, 1.5]^2 (a solid platform: no floor
  // seen below it).
  synth::AddRectangle({0, 0, 0}, X, 3, Y, 0.5, 0.02, grey, 1, &c);
  synth::AddRectangle({0, 1.5, 0}, X, 3, Y, 2.5, 0.02, grey, 1, &c);
  synth::AddRectangle({0, 0.5, 0}, X, 0.5, Y, 1, 0.02, grey, 1, &c);
  synth::AddRectangle({1.5, 0.5, 0}, X, 1.5, Y, 1, 0.02, grey, 1, &c);
  synth::AddRectangle({3, 0, 0.9}, X, 1, Y, 4, 0.02, grey, 2,
                      &c);  // counter, x in [3, 4], no floor below
  synth::AddRectangle({0.5, 0.5, 0.3}, X, 1, Y, 1, 0.02, grey, 3, &c);  // platform on the floor
  CoverageOptions o;
  o.voxel = 0.05;
  const SurfaceVoxels voxels(c, o);
  const CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  const FloorMap map(voxels, frame);
  EXPECT_NEAR(map.main_floor(), 0.0, 0.06);                    // (surfaces known to a voxel, 0.05)
  EXPECT_NEAR(map.Floor({2.0, 3.0, 1.5}, 0.5), 0.0, 0.06);     // the floor
  EXPECT_NEAR(map.Floor({1.0, 1.0, 1.5}, 0.5), 0.3, 0.06);     // the platform
  EXPECT_NEAR(map.Floor({3.5, 2.0, 1.5}, 0.5), 0.0, 0.06);     // the counter: the main floor
  EXPECT_NEAR(map.Floor({3.5, 2.0, 1.5}, 1.0), 0.9, 0.06);     // unless a step may be that high
  EXPECT_TRUE(std::isnan(map.Floor({20.0, 20.0, 1.5}, 0.5)));  // nowhere near the scan
  const auto column = map.Column({1.0, 1.0, 1.5});
  ASSERT_TRUE(column.has_value());
  EXPECT_NEAR(column->first, 0.3, 0.06);  // the platform is that column's lowest surface
}

}  // namespace
}  // namespace autotour::features
