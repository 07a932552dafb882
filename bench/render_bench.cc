// Renderer benchmark (issue: camera and renderer). Side by side in one run, on the same points:
//   * the memory-bandwidth bound: points/s that a plain streaming read of the 16-byte point array
//     achieves (sum of all coordinates and colours), on 1 and 2 threads;
//   * splatting throughput (projection + z-buffer), on 1 and 2 threads;
//   * a full 320x240 view of 1 M points (splat + merge + resolve + hole filling + luminance).
// Scene: the Sibenik cathedral (6 M points, nave start pose) from ../shared/data if present, else
// the sample room tiled to 6 M points. Usage: render_bench [--reps R] [--shared DIR]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/parallel.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/splat_renderer.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Streaming read of every byte of the points (the bound splatting cannot beat).
double StreamMs(const autotour::PointCloud& cloud, int threads, float* sink) {
  const auto t0 = Clock::now();
  std::vector<float> partial(threads, 0.f);
  autotour::ParallelChunks(cloud.size(), threads, [&](std::size_t b, std::size_t e, int t) {
    float acc0 = 0, acc1 = 0, acc2 = 0;
    std::uint32_t acc3 = 0;
    for (std::size_t i = b; i < e; ++i) {
      const autotour::Point& p = cloud.points[i];
      acc0 += p.x;
      acc1 += p.y;
      acc2 += p.z;
      acc3 += p.r + p.g + p.b + p.spacing_code;
    }
    partial[t] = acc0 + acc1 + acc2 + static_cast<float>(acc3);
  });
  *sink += partial[0];
  return Ms(t0);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 15;
  std::string shared = "../shared/data";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--reps"))
      reps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--shared"))
      shared = argv[i + 1];
  }
  using namespace autotour;
  const std::string cathedral = shared + "/cathedral_sibenik/sibenik.ply";
  PointCloud cloud;
  Pose5 pose;
  std::string scene;
  if (std::filesystem::exists(cathedral)) {
    cloud = io::ReadScan(cathedral).cloud;
    pose.eye = {-17.0, 0.0, 1.6};
    pose.tilt = DegToRad(5);
    scene = "sibenik.ply (6.0 M points), nave start (-17, 0, 1.6) pan 0 tilt 5";
  } else {
    const PointCloud room = io::ReadScan("data/sample/room.ply").cloud;
    while (cloud.size() < 6'000'000)
      cloud.points.insert(cloud.points.end(), room.points.begin(), room.points.end());
    pose.eye = {0.8, 2.5, 1.6};
    scene = "data/sample/room.ply tiled to 6 M points, pose (0.8, 2.5, 1.6) pan 0 tilt 0";
  }
  const double spacing = EstimateSpacing(cloud).median;
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  const Rigid3 cam_from_world = CamFromWorld(pose, CameraFrame::FromUp(Eigen::Vector3d::UnitZ()));
  float sink = 0;
  render::Frame frame;

  std::vector<double> stream1, stream2, splat1, splat2;
  render::RenderOptions o1, o2;
  o1.threads = 1;
  o2.threads = 2;
  render::SplatRenderer r1(o1), r2(o2);
  for (int r = 0; r < reps; ++r) {
    stream1.push_back(StreamMs(cloud, 1, &sink));
    stream2.push_back(StreamMs(cloud, 2, &sink));
    r1.Render(cloud, static_cast<float>(spacing), cam_from_world, K, &frame);
    splat1.push_back(r1.timings().splat_ms);
    r2.Render(cloud, static_cast<float>(spacing), cam_from_world, K, &frame);
    splat2.push_back(r2.timings().splat_ms);
  }
  // A 1 M-point view: the first million points (the file is shuffled: a uniform subsample).
  PointCloud million;
  million.origin = cloud.origin;
  million.points.assign(cloud.points.begin(),
                        cloud.points.begin() + std::min<std::size_t>(cloud.size(), 1'000'000));
  std::vector<double> full1m, fill1m, splat1m, merge1m, resolve1m;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    r2.Render(
        million,
        static_cast<float>(spacing * std::sqrt(static_cast<double>(cloud.size()) / million.size())),
        cam_from_world, K, &frame);
    full1m.push_back(Ms(t0));
    fill1m.push_back(r2.timings().fill_ms);
    splat1m.push_back(r2.timings().splat_ms);
    merge1m.push_back(r2.timings().merge_ms);
    resolve1m.push_back(r2.timings().resolve_ms);
  }
  const double n = static_cast<double>(cloud.size());
  const double s1 = Median(stream1), s2 = Median(stream2), p1 = Median(splat1), p2 = Median(splat2);
  std::printf("scene: %s; 320x240, 60 deg; %u hardware threads; median of %d runs\n\n",
              scene.c_str(), std::thread::hardware_concurrency(), reps);
  std::printf(
      "| measurement | threads | ms | M points/s | M points/s per core | ratio to bandwidth bound "
      "|\n|---|---|---|---|---|---|\n");
  std::printf("| streaming read of the points (bound) | 1 | %.2f | %.0f | %.0f | 1.00 |\n", s1,
              n / s1 / 1e3, n / s1 / 1e3);
  std::printf("| streaming read of the points (bound) | 2 | %.2f | %.0f | %.0f | 1.00 |\n", s2,
              n / s2 / 1e3, n / s2 / 2e3);
  std::printf("| splatting (project + z-buffer) | 1 | %.2f | %.0f | %.0f | %.2f |\n", p1,
              n / p1 / 1e3, n / p1 / 1e3, s1 / p1);
  std::printf("| splatting (project + z-buffer) | 2 | %.2f | %.0f | %.0f | %.2f |\n", p2,
              n / p2 / 1e3, n / p2 / 2e3, s2 / p2);
  std::printf(
      "\n1 M-point view at 320x240, 2 threads, everything included (splat, merge, resolve, hole "
      "filling, luminance): "
      "%.2f ms (splat %.2f, merge %.2f, resolve %.2f, hole filling + luminance %.2f ms)\n",
      Median(full1m), Median(splat1m), Median(merge1m), Median(resolve1m), Median(fill1m));
  return sink == 12345.f ? 1 : 0;
}
