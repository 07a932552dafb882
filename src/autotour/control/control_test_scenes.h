#pragma once

// Scenes shared by the control module's tests (explorer_test.cc, flow_crosscheck_test.cc).

#include <cstdint>
#include <utility>

#include "autotour/cloud/point_cloud.h"
#include "autotour/cloud/spacing.h"
#include "autotour/control/explorer.h"
#include "autotour/features/obstacle.h"
#include "autotour/synth/synthetic_scenes.h"

namespace autotour::control::testing {

// A corridor 12 m long, 3 m wide, 2.8 m high, posters on both walls and two pillars in the way.
// The walls are near-uniform plaster and the ceiling plain white, or, `textured`, stucco of
// visible contrast (synth::NoiseTexture) so that an image-based optical flow can be measured at
// every pixel of the view.
inline PointCloud Corridor(bool textured = false) {
  PointCloud c;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  const double sp = 0.03;
  synth::AddRectangle({0, -1.5, 0}, X, 12, Y, 3, sp,
                      synth::CheckerTexture(0.3, {0.3f, 0.3f, 0.3f}, {0.7f, 0.7f, 0.7f}), 1, &c);
  auto wall = [&](std::uint64_t seed) {
    return textured ? synth::NoiseTexture({0.7f, 0.68f, 0.62f}, 0.11f, 4.0, seed)
                    : synth::PlasterTexture({0.9f, 0.9f, 0.88f}, seed);
  };
  const synth::Texture ceiling = textured
                                     ? synth::NoiseTexture({0.75f, 0.75f, 0.8f}, 0.085f, 4.0, 6)
                                     : synth::Solid({0.95f, 0.95f, 0.95f});
  synth::AddRectangle({0, -1.5, 2.8}, X, 12, Y, 3, sp, ceiling, 2, &c);
  synth::AddRectangle({0, -1.5, 0}, X, 12, Z, 2.8, sp, wall(3), 3, &c);
  synth::AddRectangle({0, 1.5, 0}, X, 12, Z, 2.8, sp, wall(4), 4, &c);
  synth::AddRectangle({12, -1.5, 0}, Y, 3, Z, 2.8, sp, synth::PosterTexture(4, 3, 2.8, 5), 5, &c);
  for (int k = 0; k < 5; ++k) {
    synth::AddRectangle({1.5 + 2.2 * k, k % 2 ? 1.49 : -1.49, 1.0}, X, 1.0, Z, 0.8, 0.015,
                        synth::PosterTexture(k, 1.0, 0.8, 10 + k), 20 + k, &c);
  }
  synth::AddCylinder({3.5, 0.3, 0}, 0.2, 2.8, sp,
                     synth::CheckerTexture(0.1, {0.8f, 0.2f, 0.2f}, {0.9f, 0.9f, 0.9f}), 30, &c);
  synth::AddCylinder({7.0, -0.4, 0}, 0.2, 2.8, sp,
                     synth::CheckerTexture(0.1, {0.2f, 0.2f, 0.8f}, {0.9f, 0.9f, 0.9f}), 31, &c);
  return c;
}

// A cloud with its obstacle field and the explorer's Scene over it: 160x120 views, 60 degrees
// of horizontal field of view, world up +Z.
struct TestScene {
  PointCloud cloud;
  features::ObstacleField obstacles;
  Scene scene;
  explicit TestScene(PointCloud c)
      : cloud(std::move(c)), obstacles(cloud, features::ObstacleOptions{}) {
    scene.cloud = &cloud;
    scene.spacing = EstimateSpacing(cloud).median;
    scene.obstacles = &obstacles;
    scene.frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
    scene.intrinsics = Intrinsics::FromFov(160, 120, 60);
  }
};

}  // namespace autotour::control::testing
