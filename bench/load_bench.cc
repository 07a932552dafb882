// Loading benchmark (issue: foundation). Compares, side by side in one run, on the same 10 M-point
// binary PLY (float x y z + uchar RGB, the layout of the shared scans):
//   * plain fread of the file's bytes into freshly allocated memory (the I/O bound),
//   * autotour::io::ReadScan,
//   * Open3D's io::ReadPointCloud (when built with Open3D: scripts/install_deps.sh --bench).
// The file is generated once into bench/data/ (not committed) and read once before timing, so
// every method reads from the page cache. Prints the median of --reps runs and the ratios.
//
// Usage: load_bench [--points N] [--reps R] [--data DIR]

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "autotour/io/ply_writer.h"
#include "autotour/io/read_scan.h"
#ifdef AUTOTOUR_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/io/PointCloudIO.h>
#endif

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string MakeFile(const std::string& dir, std::size_t n) {
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/load_" + std::to_string(n) + ".ply";
  if (std::filesystem::exists(path)) return path;
  std::fprintf(stderr, "generating %s ...\n", path.c_str());
  autotour::PointCloud cloud;
  cloud.points.resize(n);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  for (auto& p : cloud.points) {
    p = autotour::Point{u(rng),
                        u(rng),
                        u(rng) * 0.1f,
                        static_cast<std::uint8_t>(rng()),
                        static_cast<std::uint8_t>(rng()),
                        static_cast<std::uint8_t>(rng()),
                        0};
  }
  autotour::io::WritePly(cloud, path);
  return path;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 10'000'000;
  int reps = 5;
  std::string dir = "bench/data";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--points"))
      n = std::strtoull(argv[i + 1], nullptr, 10);
    else if (!std::strcmp(argv[i], "--reps"))
      reps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--data"))
      dir = argv[i + 1];
  }
  const std::string path = MakeFile(dir, n);
  const double mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;

  std::vector<double> t_fread, t_ours, t_o3d;
  for (int r = 0; r < reps + 1; ++r) {  // the first round warms the page cache and is dropped
    {
      const auto t0 = std::chrono::steady_clock::now();
      std::FILE* f = std::fopen(path.c_str(), "rb");
      const std::size_t size = std::filesystem::file_size(path);
      char* buf = static_cast<char*>(std::malloc(size));
      const std::size_t got = std::fread(buf, 1, size, f);
      std::fclose(f);
      volatile char sink = buf[got / 2];
      (void)sink;
      std::free(buf);
      if (r > 0) t_fread.push_back(Seconds(t0));
    }
    {
      const auto t0 = std::chrono::steady_clock::now();
      const autotour::io::Scan scan = autotour::io::ReadScan(path);
      if (scan.cloud.size() != n) return 1;
      if (r > 0) t_ours.push_back(Seconds(t0));
    }
#ifdef AUTOTOUR_HAVE_OPEN3D
    {
      const auto t0 = std::chrono::steady_clock::now();
      open3d::geometry::PointCloud pc;
      open3d::io::ReadPointCloud(path, pc, {"ply", false, false, false});
      if (pc.points_.size() != n) return 1;
      if (r > 0) t_o3d.push_back(Seconds(t0));
    }
#endif
  }
  const double f = Median(t_fread), o = Median(t_ours);
  std::printf("| method | median s | MB/s | ratio to autotour |\n|---|---|---|---|\n");
  std::printf("| fread into fresh memory | %.3f | %.0f | %.2f |\n", f, mb / f, f / o);
  std::printf("| autotour ReadScan | %.3f | %.0f | 1.00 |\n", o, mb / o);
  if (!t_o3d.empty()) {
    const double d = Median(t_o3d);
    std::printf("| Open3D ReadPointCloud | %.3f | %.0f | %.2f |\n", d, mb / d, d / o);
    std::printf(
        "\nautotour is %.1fx faster than Open3D and takes %.2fx the time of fread (%zu points, "
        "%.0f MB, %d reps)\n",
        d / o, o / f, n, mb, reps);
  } else {
    std::printf("\n(Open3D not built in: run scripts/install_deps.sh --bench and reconfigure)\n");
    std::printf("autotour takes %.2fx the time of fread (%zu points, %.0f MB, %d reps)\n", o / f, n,
                mb, reps);
  }
  return 0;
}
