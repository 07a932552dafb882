#include "autotour/render/lod_traversal.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::render {
namespace {

double Psnr(const Frame& a, const Frame& b) {
  double se = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = static_cast<double>(a.rgb[i]) - b.rgb[i];
    se += d * d;
  }
  const double mse = se / static_cast<double>(a.rgb.size());
  return mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
}

// Shannon entropy (bits) of the 256-bin luminance histogram (features/ has the paper's smoothed
// one; this plain one is enough to compare two renders).
double LuminanceEntropy(const Frame& f) {
  std::vector<double> h(256, 0.0);
  for (const float y : f.luminance) h[std::clamp(static_cast<int>(y), 0, 255)] += 1.0;
  double e = 0;
  for (const double c : h) {
    if (c > 0) e -= c / f.pixels() * std::log2(c / f.pixels());
  }
  return e;
}

// A dense jittered wall in the plane z = 0.
PointCloud Wall(double step, double half) {
  PointCloud c;
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<float> jitter(-0.5f, 0.5f);
  const int n = static_cast<int>(2 * half / step);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const float x = static_cast<float>(-half + (i + 0.5 + jitter(rng)) * step);
      const float y = static_cast<float>(-half + (j + 0.5 + jitter(rng)) * step);
      // A smooth colour pattern, so that subsampling changes the image little.
      const auto r = static_cast<std::uint8_t>(128 + 100 * std::sin(3 * x));
      const auto g = static_cast<std::uint8_t>(128 + 100 * std::cos(2 * y));
      c.points.push_back(Point{x, y, 0.0f, r, g, 90, 0});
    }
  }
  return c;
}

TEST(LodTraversal, FarViewDrawsFewPointsAndStaysClosed) {
  const PointCloud wall = Wall(0.004, 2.0);  // 1 M points, 4 mm apart
  OctreeOptions options;
  options.leaf_points = 5000;
  const Octree tree = Octree::Build(wall, 0.004, options);
  const Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  // Looking at the wall from 3 m: the 4 m wide wall spans ~ 160 px, 4 mm = 0.18 px.
  Rigid3 cam;
  cam.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // x right, y down, forward = -z world
  cam.translation = -cam.rotation * Eigen::Vector3d(0, 0, 3);
  LodRenderer lod;
  Frame a, b;
  lod.Render(tree, cam, K, &a);
  SplatRenderer full;
  full.Render(wall, 0.004f, cam, K, &b);
  const LodSelection& s = lod.selection();
  EXPECT_LT(s.points, wall.size() / 4) << "the far wall needs few points";
  EXPECT_GT(s.points, static_cast<std::size_t>(K.width * K.height) / 4);
  EXPECT_FALSE(s.budget_reached);
  EXPECT_NEAR(a.Coverage(), b.Coverage(), 0.01);
  EXPECT_GT(Psnr(a, b), 30.0);
  // Nearer: more points, still closed.
  cam.translation = -cam.rotation * Eigen::Vector3d(0.3, 0.2, 0.5);
  lod.Render(tree, cam, K, &a);
  full.Render(wall, 0.004f, cam, K, &b);
  EXPECT_GT(Psnr(a, b), 30.0);
  EXPECT_NEAR(a.Coverage(), 1.0, 1e-9);
}

// The octree of a 4 m wall of 4 mm spacing, in leaves of at most 5,000 points.
Octree WallTree() {
  OctreeOptions options;
  options.leaf_points = 5000;
  return Octree::Build(Wall(0.004, 2.0), 0.004, options);
}

TEST(LodTraversal, BudgetAndFrustumLimitTheSelection) {
  const Octree tree = WallTree();
  const Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  Rigid3 cam;
  cam.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  cam.translation = -cam.rotation * Eigen::Vector3d(0, 0, 0.3);
  LodTraversal traversal;
  LodSelection s;
  LodOptions lod;
  lod.point_budget = 100'000'000;
  traversal.Select(tree, cam, K, RenderOptions{}, lod, &s);
  EXPECT_FALSE(s.budget_reached);
  const std::size_t unconstrained = s.points;
  ASSERT_GT(unconstrained, 2000u);
  EXPECT_EQ(LodOptions{}.BudgetFor(K),
            16u * 160u * 120u);  // the automatic budget follows the image
  lod.point_budget = unconstrained / 2;
  traversal.Select(tree, cam, K, RenderOptions{}, lod, &s);
  EXPECT_LE(s.points, lod.point_budget);
  EXPECT_TRUE(s.budget_reached);
  // The drawn spans (runs of the nodes' cells in view) are in position order, not overlapping.
  for (std::size_t i = 1; i < s.spans.size(); ++i) {
    EXPECT_LE(s.spans[i - 1].begin + s.spans[i - 1].count, s.spans[i].begin);
  }
  // Looking away from the wall: nothing is drawn.
  Rigid3 away;
  away.rotation << 1, 0, 0, 0, 1, 0, 0, 0, 1;  // forward = +z world, the wall is behind
  away.translation = -away.rotation * Eigen::Vector3d(0, 0, 0.3);
  traversal.Select(tree, away, K, RenderOptions{}, LodOptions{}, &s);
  EXPECT_EQ(s.points, 0u);
  // The equirectangular camera sees all around: no frustum culling.
  RenderOptions equirect;
  equirect.projection = Projection::kEquirectangular;
  traversal.Select(tree, away, K, equirect, LodOptions{}, &s);
  EXPECT_GT(s.points, 0u);
}

// A drawn node is drawn as the runs of its 4^3 grid's cells that may be in view: every point of a
// drawn node that is left out projects outside the view widened by half the largest splat (or
// lies behind the near plane), and the cells do leave points out when the view cuts the nodes.
TEST(LodTraversal, CellsLeftOutOfADrawnNodeAreOutOfView) {
  const Octree tree = WallTree();
  const Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  const RenderOptions render;
  LodTraversal traversal;
  LodSelection s;
  LodOptions lod;
  lod.point_budget = 100'000'000;
  const auto points = tree.points();
  std::size_t left_out = 0;
  for (const double tilt : {0.0, 0.6, 1.1}) {  // facing the wall, then more and more oblique
    Rigid3 cam;
    cam.rotation = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                   (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
    cam.translation = -cam.rotation * Eigen::Vector3d(0.2, -0.1, 0.5);
    traversal.Select(tree, cam, K, render, lod, &s);
    ASSERT_GT(s.points, 1000u);
    std::vector<char> drawn(tree.size(), 0);
    for (const PointSpan& span : s.spans)
      std::fill(drawn.begin() + span.begin, drawn.begin() + span.begin + span.count, 1);
    const Eigen::Matrix3d R = cam.rotation;
    const Eigen::Vector3d t = cam.rotation * tree.origin() + cam.translation;
    const double margin = 0.5 * render.max_splat_px;
    for (const OctreeNode& n : tree.nodes()) {
      if (std::find(drawn.begin() + n.first, drawn.begin() + n.first + n.count, 1) ==
          drawn.begin() + n.first + n.count)
        continue;
      for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
        if (drawn[k]) continue;
        ++left_out;
        const Eigen::Vector3d p = R * Eigen::Vector3d(points[k].x, points[k].y, points[k].z) + t;
        if (p.z() < render.near) continue;
        const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
        ASSERT_FALSE(u > -0.5 - margin && u < K.width - 0.5 + margin && v > -0.5 - margin &&
                     v < K.height - 0.5 + margin)
            << "tilt " << tilt << ": point " << k << " of a drawn node is in view at (" << u << ", "
            << v << ") but not drawn";
      }
    }
  }
  EXPECT_GT(left_out, 10000u);
}

// The LOD render against the full render over 50 poses on a real scan.
TEST(LodTraversal, RealScanLodMatchesTheFullRender) {
  AT_SHARED_DATA_OR_SKIP(path, "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply");
  const io::Scan scan = io::ReadScan(path);
  const double spacing = EstimateSpacing(scan.cloud).median;
  const Octree tree = Octree::Build(scan.cloud, spacing);
  const BoundingBox box = ComputeBoundingBox(scan.cloud);
  const CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d(0.025, -0.881, -0.473));
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LodRenderer lod;
  SplatRenderer full;
  Frame a, b;
  double worst = 99, sum = 0, worst_entropy = 0;
  int n = 0;
  std::size_t drawn = 0;
  while (n < 50) {
    Pose5 q;
    q.eye = box.min + (box.max - box.min)
                          .cwiseProduct(Eigen::Vector3d(0.2 + 0.6 * u(rng), 0.2 + 0.6 * u(rng),
                                                        0.2 + 0.6 * u(rng)));
    q.pan = 2 * std::numbers::pi * u(rng);
    q.tilt = 0.6 * (u(rng) - 0.5);
    const Rigid3 cam = CamFromWorld(q, frame);
    full.Render(scan.cloud, static_cast<float>(spacing), cam, K, &b);
    if (b.Coverage() < 0.5) continue;
    lod.Render(tree, cam, K, &a);
    const double p = Psnr(a, b);
    worst_entropy = std::max(worst_entropy, std::abs(LuminanceEntropy(a) - LuminanceEntropy(b)));
    worst = std::min(worst, p);
    sum += p;
    drawn += lod.selection().points;
    ++n;
  }
  std::printf(
      "kitchen LOD vs full: PSNR mean %.2f dB, worst %.2f dB, entropy within %.4f bits; %.0f "
      "points drawn of %zu\n",
      sum / n, worst, worst_entropy, static_cast<double>(drawn) / n, tree.size());
  EXPECT_LT(worst_entropy, 0.05);
  EXPECT_GT(sum / n, 30.0);
  EXPECT_GT(worst, 25.0);
}

}  // namespace
}  // namespace autotour::render
