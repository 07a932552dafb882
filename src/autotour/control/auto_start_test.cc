#include "autotour/control/auto_start.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "autotour/control/control_test_scenes.h"
#include "autotour/control/explorer.h"
#include "autotour/features/entropy.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::control {
namespace {

using testing::TestScene;

// In the furnished room: a start in free space (two safety distances from every point) inside the
// room, between floor and ceiling, whose view is at least as rich as the 75th percentile of the
// views from 50 random free poses; the same seed gives the same start, another seed another one.
TEST(AutoStart, AFreeStartInsideTheRoomWithARichView) {
  synth::RoomOptions ro;
  ro.spacing = 0.04;
  const TestScene s{synth::MakeRoom(ro)};
  ExplorerOptions eo;
  const Explorer explorer(s.scene, eo);
  AutoStartOptions o;
  const StartChoice c = explorer.ChooseStart(o);
  ASSERT_TRUE(c.found);
  std::printf(
      "start (%.2f, %.2f, %.2f), pan %.0f deg: %.3f bits (median of %d views %.3f), %d eyes of %d "
      "drawn\n",
      c.pose.eye.x(), c.pose.eye.y(), c.pose.eye.z(), c.pose.pan * 180 / M_PI, c.entropy, c.views,
      c.entropy_median, c.eyes, c.drawn);
  const BoundingBox box = ComputeBoundingBox(s.cloud);
  EXPECT_TRUE((c.pose.eye.array() > box.min.array()).all() &&
              (c.pose.eye.array() < box.max.array()).all());
  EXPECT_GE(s.obstacles.Nearest(CamFromWorld(c.pose, s.scene.frame)),
            2 * eo.controller.safety_distance);
  EXPECT_GE(c.coverage, o.min_coverage);
  EXPECT_EQ(c.eyes, o.eyes);

  // 50 random free poses in the room.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  features::EntropyEvaluator entropy(eo.entropy);
  render::SplatRenderer renderer;
  render::Frame view;
  std::vector<double> random_views;
  while (random_views.size() < 50) {
    Pose5 q;
    q.eye = box.min + Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).cwiseProduct(box.Extent());
    q.pan = 2 * M_PI * unit(rng);
    if (s.obstacles.Nearest(CamFromWorld(q, s.scene.frame)) < eo.controller.safety_distance)
      continue;
    renderer.Render(s.cloud, static_cast<float>(s.scene.spacing), CamFromWorld(q, s.scene.frame),
                    s.scene.intrinsics, &view);
    random_views.push_back(entropy.Entropy(view));
  }
  std::sort(random_views.begin(), random_views.end());
  const double p75 = random_views[37];
  std::printf("random free views: median %.3f, 75th percentile %.3f bits\n", random_views[25], p75);
  EXPECT_GE(c.entropy, p75);

  const StartChoice again = explorer.ChooseStart(o);
  EXPECT_EQ(again.pose.ToVector(), c.pose.ToVector());
  o.seed = 2;
  EXPECT_NE(explorer.ChooseStart(o).pose.ToVector(), c.pose.ToVector());
}

TEST(AutoStart, RefusesBadOptions) {
  AutoStartOptions o;
  std::string why;
  EXPECT_TRUE(o.Check(&why));
  o.eyes = 0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("eyes"), std::string::npos);
}

}  // namespace
}  // namespace autotour::control
