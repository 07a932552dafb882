#include "autotour/render/splat_renderer.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/local_spacing.h"
#include "autotour/io/lzf.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/splat_kernels.h"
#include "tests/test_utils.h"

namespace autotour::render {
namespace {

Rigid3 Identity() {
  Rigid3 t;
  t.rotation.setIdentity();
  t.translation.setZero();
  return t;
}

// A square grid of points in the plane z = depth (camera frame = world frame), `step` apart,
// colour from the grid index.
PointCloud Plane(double depth, double half, double step, std::uint8_t r = 200) {
  PointCloud c;
  const int n = static_cast<int>(std::round(2 * half / step));
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      c.points.push_back(Point{static_cast<float>(-half + i * step),
                               static_cast<float>(-half + j * step), static_cast<float>(depth), r,
                               static_cast<std::uint8_t>(i % 256),
                               static_cast<std::uint8_t>(j % 256), 0});
    }
  }
  return c;
}

TEST(SplatRenderer, ClosedPlaneHasExactDepthEverywhere) {
  const Intrinsics K = Intrinsics::FromFov(160, 120, 60);
  const PointCloud plane = Plane(2.0, 3.0, 0.01);
  SplatRenderer renderer;
  Frame f;
  renderer.Render(plane, 0.01f, Identity(), K, &f);
  ASSERT_EQ(f.width, 160);
  for (std::size_t i = 0; i < f.pixels(); ++i) {
    ASSERT_NE(f.source[i], PixelSource::kBackground) << "pixel " << i;
    ASSERT_NEAR(f.depth[i], 2.0f, 1e-5f);
  }
  EXPECT_EQ(f.Coverage(), 1.0);
  // The pixel at the principal point sees the point on the optical axis, colour (200, i, j).
  const std::size_t centre = static_cast<std::size_t>(60) * 160 + 80;
  const Point& p = plane.points[f.point_id[centre]];
  EXPECT_NEAR(p.x / p.z * K.fx + K.cx, 80.0, 1.0);
  EXPECT_EQ(f.rgb[3 * centre], 200);
  EXPECT_NEAR(f.luminance[centre],
              0.299f * 200 + 0.587f * f.rgb[3 * centre + 1] + 0.114f * f.rgb[3 * centre + 2],
              1e-3f);
}

TEST(SplatRenderer, EmptySceneIsWhiteAndInfinitelyFar) {
  const Intrinsics K = Intrinsics::FromFov(64, 48, 60);
  PointCloud behind = Plane(-2.0, 1.0, 0.05);  // all behind the camera
  SplatRenderer renderer;
  Frame f;
  renderer.Render(behind, 0.05f, Identity(), K, &f);
  for (std::size_t i = 0; i < f.pixels(); ++i) {
    EXPECT_EQ(f.source[i], PixelSource::kBackground);
    EXPECT_TRUE(std::isinf(f.depth[i]));
    EXPECT_EQ(f.point_id[i], kNoPoint);
    EXPECT_EQ(f.luminance[i], 255.0f);
  }
}

TEST(SplatRenderer, NearestSurfaceWins) {
  const Intrinsics K = Intrinsics::FromFov(100, 100, 60);
  PointCloud scene = Plane(4.0, 5.0, 0.02, 10);          // far wall, dark red
  const PointCloud front = Plane(2.0, 0.3, 0.005, 250);  // small near square, bright red
  scene.points.insert(scene.points.end(), front.points.begin(), front.points.end());
  SplatRenderer renderer;
  Frame f;
  renderer.Render(scene, 0.01f, Identity(), K, &f);
  const std::size_t centre = 50 * 100 + 50, corner = 5 * 100 + 5;
  EXPECT_EQ(f.rgb[3 * centre], 250);
  EXPECT_NEAR(f.depth[centre], 2.0f, 1e-5f);
  EXPECT_EQ(f.rgb[3 * corner], 10);
  EXPECT_NEAR(f.depth[corner], 4.0f, 1e-5f);
}

TEST(SplatRenderer, SameBytesForAnyThreadCount) {
  PointCloud scene = Plane(3.0, 4.0, 0.004);  // 4 M points
  // Shuffle-free but overlapping: a second, slightly tilted plane crossing the first.
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  Rigid3 pose = Identity();
  pose.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Frame one, two;
  RenderOptions o1;
  o1.threads = 1;
  RenderOptions o2;
  o2.threads = 2;
  SplatRenderer(o1).Render(scene, 0.004f, pose, K, &one);
  SplatRenderer(o2).Render(scene, 0.004f, pose, K, &two);
  EXPECT_EQ(one.rgb, two.rgb);
  EXPECT_EQ(one.point_id, two.point_id);
  EXPECT_EQ(std::memcmp(one.depth.data(), two.depth.data(), one.pixels() * sizeof(float)), 0);
}

// The z-buffer of small splats (sides 2 and 3, most of a dense scan's LOD render: the kernel's
// fast paths) against a plain per-point reference of the documented arithmetic: the projection of
// the AVX2 kernel (identity pose, so its FMAs are exact products), side = max(1, int(min(k / z +
// 1/2, max side))), the paraboloid depth z + k2 (dx^2 + dy^2) evaluated as fma(fma(dx, dx, dy^2),
// k2, z) (as DrawSplat's scalar loop), and the smallest key (depth bits, index) per pixel.
// Splats cut by the border (DrawSplat) are included.
TEST(SplatRenderer, SmallSplatsMatchAReferenceZBuffer) {
  Intrinsics K;
  K.width = 96;
  K.height = 64;
  K.fx = K.fy = 128.0;
  K.cx = 47.5;
  K.cy = 31.5;
  PointCloud cloud;
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), vv(-4.0f, 68.0f), dz(0.0f, 0.02f);
  // A multiple of 8, so that every point goes through a vector kernel, and an odd one: with
  // AVX-512 the 16-lane kernel leaves the last 8 to the 8-lane one.
  const std::size_t n = 8 * 1501;
  for (std::size_t i = 0; i < n; ++i) {
    // Three layers, each within the depth band: within a layer the paraboloids decide the
    // winners. One point in 6 in the farthest (one-pixel splats), alone left of u = 24.
    const bool far = i % 6 == 1;
    const float z = (i % 3 == 0 ? 1.5f : far ? 5.5f : 2.5f) + dz(rng);
    const float u = far ? -4.0f + 28.0f * unit(rng) : 24.0f + 76.0f * unit(rng), v = vv(rng);
    cloud.points.push_back(Point{static_cast<float>((u - K.cx) * z / K.fx),
                                 static_cast<float>((v - K.cy) * z / K.fy), z,
                                 static_cast<std::uint8_t>(i), 0, 0, 0});
  }
  RenderOptions o;
  o.fill_levels = 0;
  o.see_through_band = 0;
  const float spacing = 0.025f;  // k = 1.5 * 0.025 * 128 = 4.8: side 3 at 1.5, 2 at 2.5, 1 at 5.5
  // The vector kernels (the scalar one rounds pixel centres as floor(u + 1/2): splat_kernels.h).
  std::vector<SplatKernel> kernels;
  for (const SplatKernel k : {SplatKernel::kAvx2, SplatKernel::kAvx512}) {
    if (KernelRuns(k)) kernels.push_back(k);
  }
  if (kernels.empty()) GTEST_SKIP() << "this CPU runs no vector splat kernel";
  for (const int run : {0, 1, 2, 3}) {
    const SplatKernel kernel = kernels[run % 2 == 0 ? 0 : kernels.size() - 1];
    const int threads = 1 + run / 2;
    o.threads = threads;
    o.kernel = kernel;
    Frame f;
    SplatRenderer(o).Render(cloud, spacing, Identity(), K, &f);
    // The reference.
    const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy),
                cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
    const float size_k = static_cast<float>(o.splat_scale * spacing * K.fx),
                inv_fx = static_cast<float>(1.0 / K.fx);
    const float margin = 0.5f * static_cast<float>(o.max_splat_px),
                band = static_cast<float>(o.depth_band);
    std::vector<std::uint64_t> ref(f.pixels(), ~std::uint64_t{0});
    int sides[4] = {0, 0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
      const Point& p = cloud.points[i];
      const float inv = 1.0f / p.z;
      const float u = std::fma(fx * p.x, inv, cx), v = std::fma(fy * p.y, inv, cy);
      if (!(u >= -0.5f - margin && u < K.width - 0.5f + margin && v >= -0.5f - margin &&
            v < K.height - 0.5f + margin))
        continue;
      const int side = std::max(1, static_cast<int>(std::min(std::fma(size_k, inv, 0.5f),
                                                             static_cast<float>(o.max_splat_px))));
      ASSERT_LE(side, 3);
      ++sides[side];
      // The kernel rounds as trunc(u + 1/2 + 4096) - 4096 in float (kBias in the kernel).
      const int ui = static_cast<int>(u + 4096.5f) - 4096,
                vi = static_cast<int>(v + 4096.5f) - 4096;
      const float radius = 0.5f * static_cast<float>(side);
      const float k2 = p.z * std::max(inv_fx * radius, band) / (radius * radius);
      for (int y = vi - side / 2; y < vi - side / 2 + side; ++y) {
        for (int x = ui - side / 2; x < ui - side / 2 + side; ++x) {
          if (x < 0 || y < 0 || x >= K.width || y >= K.height) continue;
          const float dx = static_cast<float>(x) - u, dy = static_cast<float>(y) - v;
          const float depth = side == 1 ? p.z : std::fma(std::fma(dx, dx, dy * dy), k2, p.z);
          const std::uint64_t key =
              (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(depth)) << 32) | i;
          std::uint64_t& r = ref[static_cast<std::size_t>(y) * K.width + x];
          r = std::min(r, key);
        }
      }
    }
    EXPECT_GT(sides[1], 1000);
    EXPECT_GT(sides[2], 1000);
    EXPECT_GT(sides[3], 1000);
    std::size_t covered = 0;
    for (std::size_t i = 0; i < f.pixels(); ++i) {
      const std::uint32_t expected =
          ref[i] == ~std::uint64_t{0} ? kNoPoint : static_cast<std::uint32_t>(ref[i] & 0xffffffffu);
      ASSERT_EQ(f.point_id[i], expected)
          << "pixel " << i << ", " << threads << " threads, kernel " << ToString(kernel);
      covered += expected != kNoPoint;
    }
    EXPECT_GT(covered, f.pixels() * 9 / 10);
  }
}

// The same scene through every kernel this CPU runs (splat_kernels.h): a slanted wall (splat
// sides 1 to 7 across it, one point in 5 with its own spacing code) behind a near square, seen
// from a rotated pose; 320,011 points, so that every kernel leaves a tail to its narrower
// fallback (AVX-512 to AVX2, AVX2 to scalar). The
// vector kernels draw the same keys, so their frames are the same bytes after every pass. The
// scalar kernel rounds the projection otherwise (the compiler's FMA contraction, floor(u + 1/2)):
// in its z-buffer a splat may move by a pixel, so a few pixels show a neighbouring point; at
// nearly all of those the depth is that of the same surface (within the depth band), and the
// rest lie on the square's outline.
TEST(SplatRenderer, AllKernelsDrawTheSameImage) {
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  PointCloud scene;
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const std::uint8_t own_code = EncodeSpacing(0.02);
  for (int i = 0; i < 300'001; ++i) {  // wall: x in [-3, 3], z from 1.2 (left) to 4.8 (right)
    const float x = -3.0f + 6.0f * unit(rng), y = -2.0f + 4.0f * unit(rng);
    scene.points.push_back(Point{x, y, 3.0f + 0.6f * x, static_cast<std::uint8_t>(i),
                                 static_cast<std::uint8_t>(i >> 8), 90,
                                 static_cast<std::uint8_t>(i % 5 == 0 ? own_code : 0)});
  }
  for (int i = 0; i < 20'010; ++i) {  // the near square
    scene.points.push_back(Point{-0.4f + 0.5f * unit(rng), -0.3f + 0.5f * unit(rng),
                                 1.0f + 0.01f * unit(rng), 250, static_cast<std::uint8_t>(i), 0,
                                 0});
  }
  Rigid3 pose = Identity();
  pose.rotation = (Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation = Eigen::Vector3d(0.05, -0.02, 0.1);
  const float spacing = 0.012f;
  auto render = [&](SplatKernel kernel, bool post_passes, int threads) {
    RenderOptions o;
    o.kernel = kernel;
    o.threads = threads;
    if (!post_passes) {
      o.fill_levels = 0;
      o.see_through_band = 0;
    }
    Frame f;
    SplatRenderer renderer(o);
    EXPECT_EQ(renderer.kernel(), kernel);
    renderer.Render(scene, spacing, pose, K, &f);
    return f;
  };
  std::vector<SplatKernel> vector_kernels;
  for (const SplatKernel k : {SplatKernel::kAvx2, SplatKernel::kAvx512}) {
    if (KernelRuns(k)) vector_kernels.push_back(k);
  }
  for (const int threads : {1, 2}) {
    for (const bool post_passes : {false, true}) {
      const Frame scalar = render(SplatKernel::kScalar, post_passes, threads);
      for (const SplatKernel k : vector_kernels) {
        const Frame f = render(k, post_passes, threads);
        SCOPED_TRACE(::testing::Message()
                     << ToString(k) << ", " << threads << " threads, post passes " << post_passes);
        if (k != vector_kernels.front()) {
          const Frame first = render(vector_kernels.front(), post_passes, threads);
          EXPECT_EQ(f.point_id, first.point_id);
          EXPECT_EQ(f.rgb, first.rgb);
          EXPECT_EQ(f.source, first.source);
          EXPECT_EQ(std::memcmp(f.depth.data(), first.depth.data(), f.pixels() * sizeof(float)), 0);
        }
        if (post_passes) continue;
        std::size_t covered = 0, other_point = 0, other_surface = 0;
        for (std::size_t i = 0; i < f.pixels(); ++i) {
          covered += f.point_id[i] != kNoPoint;
          if (f.point_id[i] == scalar.point_id[i]) continue;
          ++other_point;
          const float a = f.depth[i], b = scalar.depth[i];
          if (!(std::abs(a - b) <= static_cast<float>(RenderOptions{}.depth_band) * std::min(a, b)))
            ++other_surface;
        }
        EXPECT_GT(covered, f.pixels() * 9 / 10);
        EXPECT_LT(other_point, f.pixels() / 500);  // 25 of 76,800 when written
        EXPECT_LE(other_surface, 10u);  // of the square's ~600-pixel outline; 1 when written
      }
    }
  }
}

TEST(FillHoles, ClosesSamplingGapsButNotUnscannedRegions) {
  const Intrinsics K = Intrinsics::FromFov(200, 200, 60);
  PointCloud plane = Plane(2.0, 2.0, 0.03);  // 2.6 px apart
  // Punch a 0.6 m square hole (about 50 px) in the middle: unscanned, must stay white.
  PointCloud holed;
  for (const Point& p : plane.points) {
    if (std::abs(p.x) < 0.3f && std::abs(p.y) < 0.3f) continue;
    holed.points.push_back(p);
  }
  RenderOptions o;
  o.splat_scale = 0.5;  // deliberately too small splats: leaves a sampling gap around every point
  SplatRenderer renderer(o);
  Frame f;
  renderer.Render(holed, 0.03f, Identity(), K, &f);
  std::size_t filled = 0;
  for (std::size_t i = 0; i < f.pixels(); ++i) filled += f.source[i] == PixelSource::kFilled;
  EXPECT_GT(filled, 0u);
  // Centre of the unscanned square: background.
  EXPECT_EQ(f.source[100 * 200 + 100], PixelSource::kBackground);
  EXPECT_EQ(f.rgb[3 * (100 * 200 + 100)], 255);
  // Away from the hole the surface is closed (points or fills), with the plane's depth.
  for (int y = 10; y < 30; ++y) {
    for (int x = 10; x < 190; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * 200 + x;
      ASSERT_NE(f.source[i], PixelSource::kBackground) << x << "," << y;
      ASSERT_NEAR(f.depth[i], 2.0f, 1e-4f);
    }
  }
}

TEST(RemoveSeeThrough, HidesAFarSurfaceSeenThroughGapsOfANearOne) {
  const Intrinsics K = Intrinsics::FromFov(120, 120, 60);
  PointCloud scene = Plane(4.0, 6.0, 0.01, 250);       // far, dense, bright
  const PointCloud front = Plane(2.0, 3.0, 0.03, 10);  // near, sparse (2.6 px apart), dark
  scene.points.insert(scene.points.end(), front.points.begin(), front.points.end());
  RenderOptions leaky;
  leaky.see_through_band = 0.0;
  leaky.splat_scale = 0.5;  // one-pixel splats: the front plane has gaps between its points
  RenderOptions clean = leaky;
  clean.see_through_band = 0.1;
  Frame a, b;
  SplatRenderer(leaky).Render(scene, 0.01f, Identity(), K, &a);
  SplatRenderer(clean).Render(scene, 0.01f, Identity(), K, &b);
  std::size_t leaks_a = 0, leaks_b = 0;
  for (int y = 20; y < 100; ++y) {
    for (int x = 20; x < 100; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * 120 + x;
      leaks_a += a.rgb[3 * i] > 128;
      leaks_b += b.rgb[3 * i] > 128;
      ASSERT_NEAR(b.depth[i], 2.0f, 1e-3f) << x << "," << y;
    }
  }
  EXPECT_GT(leaks_a, 1000u);  // without the filter the far plane shows through
  EXPECT_EQ(leaks_b, 0u);
}

TEST(SplatRenderer, EquirectangularPutsForwardInTheCentreAndBackAtTheEdges) {
  PointCloud c;
  c.points.push_back(Point{0, 0, 0.5f, 255, 0, 0, 0});   // forward
  c.points.push_back(Point{0, 0, -0.5f, 0, 255, 0, 0});  // behind
  c.points.push_back(Point{0.5f, 0, 0, 0, 0, 255, 0});   // right
  c.points.push_back(Point{0, 0.5f, 0, 9, 9, 9, 0});     // below (+y is down)
  c.points.push_back(Point{0, 0, 2.0f, 1, 1, 1, 0});     // beyond far
  RenderOptions o;
  o.projection = Projection::kEquirectangular;
  o.far = 1.0;
  o.fill_levels = 0;
  Intrinsics K;
  K.width = 360;
  K.height = 180;
  Frame f;
  SplatRenderer(o).Render(c, 0.0f, Identity(), K, &f);
  auto at = [&](int u, int v) { return f.rgb[3 * (static_cast<std::size_t>(v) * 360 + u)]; };
  auto green = [&](int u, int v) { return f.rgb[3 * (static_cast<std::size_t>(v) * 360 + u) + 1]; };
  EXPECT_EQ(at(180, 90), 255);  // forward: longitude 0 at the centre column (u = 179.5 + 0.5)
  EXPECT_NEAR(f.depth[90 * 360 + 180], 0.5f, 1e-6f);
  EXPECT_TRUE(green(0, 90) == 255 || green(359, 90) == 255);  // behind: longitude +-180
  EXPECT_EQ(f.rgb[3 * (90 * 360 + 270) + 2], 255);            // right: longitude +90
  EXPECT_EQ(at(180, 179), 9);                                 // straight down: bottom row
  std::size_t covered = 0;
  for (auto s : f.source) covered += s != PixelSource::kBackground;
  EXPECT_EQ(covered, 4u);  // the far point is not drawn
}

// The organised grid of a binary_compressed PCD with fields x y z rgb (F4 each): 640x480 values
// per field, laid out field by field after LZF decompression (NaN where the sensor had no return).
struct OrganisedGrid {
  int width = 0, height = 0;
  std::vector<float> x, y, z;
  std::vector<std::uint32_t> rgb;
};

OrganisedGrid ReadOrganisedXyzRgb(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string marker = "DATA binary_compressed\n";
  const std::size_t at = bytes.find(marker);
  AT_CHECK(at != std::string::npos);
  OrganisedGrid g;
  g.width = 640;
  g.height = 480;
  const std::size_t n = 640 * 480;
  std::uint32_t sizes[2];
  std::memcpy(sizes, bytes.data() + at + marker.size(), 8);
  std::vector<std::uint8_t> raw(sizes[1]);
  AT_CHECK(sizes[1] == n * 16);
  AT_CHECK(io::LzfDecompress(
      reinterpret_cast<const std::uint8_t*>(bytes.data()) + at + marker.size() + 8, sizes[0],
      raw.data(), raw.size()));
  g.x.resize(n);
  g.y.resize(n);
  g.z.resize(n);
  g.rgb.resize(n);
  std::memcpy(g.x.data(), raw.data(), 4 * n);
  std::memcpy(g.y.data(), raw.data() + 4 * n, 4 * n);
  std::memcpy(g.z.data(), raw.data() + 8 * n, 4 * n);
  std::memcpy(g.rgb.data(), raw.data() + 12 * n, 4 * n);
  return g;
}

// The must-show of the renderer: the organised Kinect cloud seen from its own capture pose
// (--up 0,-1,0 --pose 0,0,0,90,0, the identity camera) with its own intrinsics reproduces its own
// colour image. The intrinsics are recovered from the organised points by least squares on
// u = fx x/z + cx and v = fy y/z + cy over every finite point (u, v its grid position).
TEST(SplatRenderer, OrganisedKinectCloudReproducesItsImage) {
  AT_SHARED_DATA_OR_SKIP(path, "indoor_office_kinect/office1.pcd");
  const OrganisedGrid g = ReadOrganisedXyzRgb(path);
  Eigen::Matrix2d Au = Eigen::Matrix2d::Zero(), Av = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
  for (int v = 0; v < g.height; ++v) {
    for (int u = 0; u < g.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * g.width + u;
      if (!std::isfinite(g.z[i])) continue;
      const Eigen::Vector2d a(g.x[i] / g.z[i], 1.0), b(g.y[i] / g.z[i], 1.0);
      Au += a * a.transpose();
      bu += a * u;
      Av += b * b.transpose();
      bv += b * v;
    }
  }
  const Eigen::Vector2d ku = Au.ldlt().solve(bu), kv = Av.ldlt().solve(bv);
  Intrinsics K;
  K.width = g.width;
  K.height = g.height;
  K.fx = ku[0];
  K.cx = ku[1];
  K.fy = kv[0];
  K.cy = kv[1];

  io::Scan scan = io::ReadScan(path);
  ASSERT_EQ(scan.cloud.size(), 254456u);

  const CameraFrame frame = CameraFrame::FromUp(Eigen::Vector3d(0, -1, 0));
  Pose5 q;
  q.pan = DegToRad(90);
  const Rigid3 cam_from_world = CamFromWorld(q, frame);
  ASSERT_TRUE(cam_from_world.rotation.isIdentity(1e-12));
  ASSERT_TRUE(cam_from_world.translation.isZero());
  SplatRenderer renderer;  // the defaults, as `autotour render` and the explorer use them
  Frame f;
  renderer.Render(scan.cloud, 0.0085f, cam_from_world, K, &f);  // SOURCES.md: median spacing 8.5 mm
  double se = 0;
  std::size_t n = 0, depth_ok = 0;
  for (std::size_t i = 0; i < f.pixels(); ++i) {
    if (!std::isfinite(g.z[i])) continue;
    const std::uint32_t c = g.rgb[i];
    const int ref[3] = {static_cast<int>((c >> 16) & 255), static_cast<int>((c >> 8) & 255),
                        static_cast<int>(c & 255)};
    for (int k = 0; k < 3; ++k) {
      const double d = static_cast<double>(f.rgb[3 * i + k]) - ref[k];
      se += d * d;
    }
    ++n;
    depth_ok += std::abs(f.depth[i] - g.z[i]) <= 0.01f * g.z[i];
  }
  const double psnr = 10 * std::log10(255.0 * 255.0 / (se / (3.0 * n)));
  std::printf(
      "office1 reproduction: fx %.3f fy %.3f cx %.3f cy %.3f; PSNR %.2f dB over %zu pixels; "
      "depth within 1%% at %.3f%% of them\n",
      K.fx, K.fy, K.cx, K.cy, psnr, n, 100.0 * depth_ok / n);
  EXPECT_GE(psnr, 25.0);
  EXPECT_GE(static_cast<double>(depth_ok) / n, 0.99);
}

// A sphere of points around the camera, sampled evenly (Fibonacci lattice): the equirectangular
// view must be closed everywhere, up to the poles, where a point spans many pixels across.
TEST(SplatRenderer, EquirectangularViewOfASphereIsClosedUpToThePoles) {
  PointCloud c;
  const int n = 240000;  // about 0.4 px apart at the equator
  const double radius = 2.0, golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - y * y), phi = golden * i;
    c.points.push_back(Point{static_cast<float>(radius * r * std::cos(phi)),
                             static_cast<float>(radius * y),
                             static_cast<float>(radius * r * std::sin(phi)), 100, 100, 100, 0});
  }
  const float spacing = static_cast<float>(std::sqrt(4.0 * M_PI * radius * radius / n));
  RenderOptions o;
  o.projection = Projection::kEquirectangular;
  o.fill_levels = 0;  // the splats alone must close the view
  Intrinsics K;
  K.width = 360;
  K.height = 180;
  Frame f;
  SplatRenderer(o).Render(c, spacing, Identity(), K, &f);
  std::size_t empty = 0, empty_polar = 0;
  for (int y = 0; y < K.height; ++y) {
    for (int x = 0; x < K.width; ++x) {
      const bool bg =
          f.source[static_cast<std::size_t>(y) * K.width + x] == PixelSource::kBackground;
      empty += bg;
      empty_polar += bg && (y < 15 || y >= K.height - 15);  // within 15 degrees of a pole
    }
  }
  EXPECT_EQ(empty_polar, 0u);
  EXPECT_EQ(empty, 0u);
}

}  // namespace
}  // namespace autotour::render
