#include "autotour/control/frontier.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "autotour/control/control_test_scenes.h"
#include "autotour/control/explorer.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::control {
namespace {

using testing::TestScene;

TEST(Frontier, LookingAlongGivesTheDirectionBack) {
  const CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d(0.1, -1.0, 0.2));
  for (const Eigen::Vector3d& d :
       {Eigen::Vector3d(1, 2, 0.5), Eigen::Vector3d(-3, 0.1, -1), Eigen::Vector3d(0, 0, 1)}) {
    const Pose5 q = LookingAlong(Eigen::Vector3d(1, 2, 3), d, frame, 1.5);
    EXPECT_NEAR(AxesInWorld(q, frame).forward.dot(d.normalized()), 1.0, 1e-9) << d.transpose();
  }
  // Tilt clamped: straight down becomes max_tilt below level.
  const Pose5 down = LookingAlong(Eigen::Vector3d::Zero(), -frame.up, frame, 1.0);
  EXPECT_NEAR(down.tilt, -1.0, 1e-12);
}

struct Search {
  TestScene s;
  features::SurfaceVoxels voxels;
  explicit Search(PointCloud cloud) : s(std::move(cloud)), voxels(s.cloud, Options()) {}
  static features::CoverageOptions Options() {
    features::CoverageOptions o;
    o.voxel = 0.1;
    o.reach = 4.0;
    return o;
  }
  FrontierGoal Find(const Pose5& from, const features::CoverageMap& map, std::uint64_t seed,
                    const FrontierOptions& o = {}) const {
    render::SplatRenderer renderer;
    const ViewRenderer render = [&](const Rigid3& cam_from_world, const Intrinsics& K,
                                    render::Frame* f) {
      renderer.Render(s.cloud, static_cast<float>(s.scene.spacing), cam_from_world, K, f);
    };
    const BoundingBox box = ComputeBoundingBox(s.cloud);
    return FindFrontierGoal(from, s.scene.frame, map, render, s.scene.obstacles, 0.3, box.min,
                            box.max, s.scene.intrinsics, 3.0, o, seed);
  }
};

// In a furnished room seen from one place, the search picks a goal in free space (clear of every
// point by clearance x the safety distance, on a straight way that keeps the safety distance) whose
// view shows unseen surface; the same seed gives the same goal; a map with everything seen gives
// none (the scan is explored).
TEST(Frontier, FindsAFreeGoalThatShowsUnseenSurface) {
  synth::RoomOptions ro;
  ro.spacing = 0.03;
  const Search search{synth::MakeRoom(ro)};
  features::CoverageMap map(&search.voxels);
  Pose5 from;
  from.eye = {1.0, 2.5, 1.6};
  // What the camera saw so far: a level 360-degree pan from here.
  for (int k = 0; k < 12; ++k) {
    Pose5 q = from;
    q.pan = k * M_PI / 6;
    render::Frame view;
    render::SplatRenderer().Render(search.s.cloud, static_cast<float>(search.s.scene.spacing),
                                   CamFromWorld(q, search.s.scene.frame), search.s.scene.intrinsics,
                                   &view);
    map.Update(view, search.s.scene.intrinsics, CamFromWorld(q, search.s.scene.frame));
  }
  const FrontierGoal goal = search.Find(from, map, 7);
  ASSERT_TRUE(goal.found);
  std::printf(
      "goal %.2f away at (%.2f, %.2f, %.2f), pan %.0f, tilt %.0f deg: %lld unseen voxels, ~%.0f "
      "steps, %d free "
      "candidates\n",
      goal.distance, goal.pose.eye.x(), goal.pose.eye.y(), goal.pose.eye.z(),
      goal.pose.pan * 180 / M_PI, goal.pose.tilt * 180 / M_PI, static_cast<long long>(goal.gain),
      goal.steps, goal.free_candidates);
  EXPECT_GT(goal.free_candidates, 1);
  EXPECT_GE(goal.gain, static_cast<std::int64_t>(0.002 * search.voxels.size()));
  EXPECT_LE(goal.distance, search.voxels.reach() + 1e-9);
  if (goal.distance > 0) {
    EXPECT_GE(search.s.obstacles.Nearest(CamFromWorld(goal.pose, search.s.scene.frame)), 2.0 * 0.3);
  }
  EXPECT_LE(std::abs(goal.pose.tilt), FrontierOptions{}.max_tilt_deg * M_PI / 180 + 1e-9);
  // The goal does look at unseen surface: its view (the tour's camera) shows some.
  render::Frame view;
  render::SplatRenderer().Render(search.s.cloud, static_cast<float>(search.s.scene.spacing),
                                 CamFromWorld(goal.pose, search.s.scene.frame),
                                 search.s.scene.intrinsics, &view);
  std::vector<std::int64_t> unseen;
  map.Unseen(view, search.s.scene.intrinsics, CamFromWorld(goal.pose, search.s.scene.frame), 1,
             &unseen);
  EXPECT_GT(unseen.size(), 100u);

  const FrontierGoal same = search.Find(from, map, 7);
  EXPECT_EQ(same.pose.ToVector(), goal.pose.ToVector());

  features::CoverageMap all(&search.voxels);
  std::string hex(all.ToHex().size(), 'f');
  const std::size_t tail = search.voxels.size() % 64;
  if (tail != 0) {  // the last word holds only `tail` bits
    const std::uint64_t last = (1ull << tail) - 1;
    hex.replace(hex.size() - 16, 16, fmt::format("{:016x}", last));
  }
  ASSERT_TRUE(all.FromHex(hex));
  ASSERT_EQ(all.seen(), static_cast<std::int64_t>(search.voxels.size()));
  EXPECT_FALSE(search.Find(from, all, 7).found);
}

}  // namespace
}  // namespace autotour::control
