#include "autotour/features/coverage.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/render/splat_renderer.h"
#include "autotour/synth/synthetic_scenes.h"

namespace autotour::features {
namespace {

struct Room {
  PointCloud cloud;
  CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  float spacing = 0.03f;
  Room() {
    synth::RoomOptions ro;
    ro.spacing = 0.03;
    cloud = synth::MakeRoom(ro);
    spacing = static_cast<float>(EstimateSpacing(cloud).median);
  }
  render::Frame Render(const Pose5& q) const {
    render::Frame f;
    render::SplatRenderer().Render(cloud, spacing, CamFromWorld(q, frame), K, &f);
    return f;
  }
};

TEST(Coverage, AViewMarksWhatItShowsAndA360PanMore) {
  const Room room;
  CoverageOptions o;
  o.voxel = 0.1;
  o.reach = 4.0;
  const SurfaceVoxels voxels(room.cloud, o);
  EXPECT_GT(voxels.size(), 1000u);
  CoverageMap one(&voxels), pan(&voxels);
  Pose5 q;
  q.eye = {3.5, 2.5, 1.5};
  const std::int64_t added = one.Update(room.Render(q), room.K, CamFromWorld(q, room.frame));
  EXPECT_GT(added, 50);
  EXPECT_EQ(one.seen(), added);
  // Seeing the same view again adds nothing.
  EXPECT_EQ(one.Update(room.Render(q), room.K, CamFromWorld(q, room.frame)), 0);
  for (int k = 0; k < 12; ++k) {
    q.pan = k * M_PI / 6;
    pan.Update(room.Render(q), room.K, CamFromWorld(q, room.frame));
  }
  std::printf("room: %zu surface voxels; one view %.3f, a 360-degree pan %.3f\n", voxels.size(),
              one.fraction(), pan.fraction());
  EXPECT_GT(pan.fraction(), 2.5 * one.fraction());
  EXPECT_LT(pan.fraction(), 1.0);
  // Every voxel marked holds scan points and lies within the reach of the eye.
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    if (pan.IsSeen(i)) {
      EXPECT_LT((voxels.Center(i) - q.eye).norm(), o.reach + o.voxel);
    }
  }
}

// Unseen lists exactly the voxels Update would add (with a repeat per pixel), and nothing once
// they are marked.
TEST(Coverage, UnseenIsWhatAViewWouldAdd) {
  const Room room;
  CoverageOptions o;
  o.voxel = 0.1;
  o.reach = 4.0;
  o.stride = 1;
  const SurfaceVoxels voxels(room.cloud, o);
  CoverageMap map(&voxels);
  Pose5 q;
  q.eye = {3.5, 2.5, 1.5};
  const render::Frame view = room.Render(q);
  std::vector<std::int64_t> unseen;
  map.Unseen(view, room.K, CamFromWorld(q, room.frame), 1, &unseen);
  std::sort(unseen.begin(), unseen.end());
  unseen.erase(std::unique(unseen.begin(), unseen.end()), unseen.end());
  EXPECT_GT(unseen.size(), 50u);
  EXPECT_EQ(map.Update(view, room.K, CamFromWorld(q, room.frame)),
            static_cast<std::int64_t>(unseen.size()));
  for (std::int64_t i : unseen) EXPECT_TRUE(map.IsSeen(static_cast<std::size_t>(i)));
  std::vector<std::int64_t> again;
  map.Unseen(view, room.K, CamFromWorld(q, room.frame), 1, &again);
  EXPECT_TRUE(again.empty());
  // Within: the voxels near a point, and of which seen (all of them: none beyond the reach).
  const auto [near, near_seen] = map.Within(q.eye, 1.5);
  std::int64_t expected = 0, expected_seen = 0;
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    if ((voxels.Center(i) - q.eye).norm() <= 1.5) {
      ++expected;
      expected_seen += map.IsSeen(i);
    }
  }
  EXPECT_EQ(near, expected);
  EXPECT_EQ(near_seen, expected_seen);
  const auto [all, all_seen] = map.Within(q.eye, 100.0);
  EXPECT_EQ(all, static_cast<std::int64_t>(voxels.size()));
  EXPECT_EQ(all_seen, map.seen());
}

TEST(Coverage, NothingBeyondTheReach) {
  const Room room;
  CoverageOptions o;
  o.voxel = 0.1;
  o.reach = 0.5;  // the walls are farther
  const SurfaceVoxels voxels(room.cloud, o);
  CoverageMap map(&voxels);
  Pose5 q;
  q.eye = {3.5, 2.5, 1.5};
  map.Update(room.Render(q), room.K, CamFromWorld(q, room.frame));
  EXPECT_EQ(map.seen(), 0);
}

TEST(Coverage, TheOctreeGivesTheCloudsSurfaceAndTheBitsRoundTrip) {
  const Room room;
  CoverageOptions o;
  o.voxel = 0.1;
  const SurfaceVoxels from_cloud(room.cloud, o);
  OctreeOptions too;
  too.leaf_points = 2000;
  const Octree tree = Octree::Build(room.cloud, room.spacing, too);
  const SurfaceVoxels from_lod(tree, o);
  // Every LOD voxel is a cloud voxel; the LOD (points down to half a voxel's spacing) misses few.
  std::size_t common = 0;
  for (std::size_t i = 0; i < from_lod.size(); ++i)
    common += from_cloud.Find(from_lod.Center(i)) >= 0;
  std::printf("surface voxels: %zu from the cloud, %zu from the octree, %zu in common\n",
              from_cloud.size(), from_lod.size(), common);
  EXPECT_EQ(common, from_lod.size());
  EXPECT_GE(static_cast<double>(from_lod.size()), 0.97 * static_cast<double>(from_cloud.size()));
  CoverageMap a(&from_cloud), b(&from_cloud);
  Pose5 q;
  q.eye = {3.5, 2.5, 1.5};
  a.Update(room.Render(q), room.K, CamFromWorld(q, room.frame));
  ASSERT_TRUE(b.FromHex(a.ToHex()));
  EXPECT_EQ(b.seen(), a.seen());
  for (std::size_t i = 0; i < from_cloud.size(); ++i) ASSERT_EQ(a.IsSeen(i), b.IsSeen(i));
  EXPECT_FALSE(b.FromHex("12"));
  EXPECT_FALSE(b.FromHex(std::string(a.ToHex().size(), 'z')));
}

}  // namespace
}  // namespace autotour::features
