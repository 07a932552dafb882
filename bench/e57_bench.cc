// E57 reading benchmark (issue 16: >= 20 M points/s for uncompressed float fields). Side by side in
// one run, on the same points (cartesian x y z + 8-bit RGB, one scan, identity pose):
//   * ReadScan of a binary PLY (float x y z + uchar RGB), the reference,
//   * ReadScan of an E57 file with Float double x y z (the usual scanner export),
//   * ReadScan of an E57 file with Float single x y z,
//   * the E57 record decoding alone (e57::Reader::Decode of the double file: pages, CRC-32C,
//     packets, bit unpacking, batches of world points), without the CloudBuilder.
// The files are written by the test writer (io/e57/e57_writer.h) and WritePly into a temporary
// directory (removed at the end) and read once before timing, so every method reads from the
// page cache. Prints the median of --reps runs, M points/s and the ratios to the PLY.
//
// Usage: e57_bench [--points N] [--reps R]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "autotour/core/mapped_file.h"
#include "autotour/io/e57/e57_reader.h"
#include "autotour/io/e57/e57_writer.h"
#include "autotour/io/ply_writer.h"
#include "autotour/io/read_scan.h"

namespace {

namespace e57 = autotour::io::e57;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 4'000'000;
  int reps = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--points"))
      n = std::strtoull(argv[i + 1], nullptr, 10);
    else if (!std::strcmp(argv[i], "--reps"))
      reps = std::atoi(argv[i + 1]);
  }
  char tmpl[] = "/tmp/e57_bench_XXXXXX";
  if (mkdtemp(tmpl) == nullptr) return 1;
  const std::string dir = tmpl;

  // The points: floats (so that the single-precision file holds the same values), RGB bytes.
  std::fprintf(stderr, "writing %zu points into %s ...\n", n, dir.c_str());
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  autotour::PointCloud cloud;
  cloud.points.resize(n);
  e57::WriterScan scan;
  scan.name = "bench";
  for (auto& c : scan.coordinates) c.resize(n);
  scan.rgb.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float x = u(rng), y = u(rng), z = u(rng) * 0.1f;
    const std::uint8_t r = static_cast<std::uint8_t>(rng()), g = static_cast<std::uint8_t>(rng()),
                       b = static_cast<std::uint8_t>(rng());
    cloud.points[i] = autotour::Point{x, y, z, r, g, b, 0};
    scan.coordinates[0][i] = x;
    scan.coordinates[1][i] = y;
    scan.coordinates[2][i] = z;
    scan.rgb[i] = {r, g, b};
  }
  const std::string ply = dir + "/points.ply", e57d = dir + "/double.e57",
                    e57s = dir + "/single.e57";
  autotour::io::WritePly(cloud, ply);
  cloud = {};
  WriteBytes(e57d, e57::WriteE57({scan}));
  scan.single = true;
  WriteBytes(e57s, e57::WriteE57({scan}));
  scan = {};

  auto read = [&](const std::string& path) {
    const autotour::io::Scan s = autotour::io::ReadScan(path);
    if (s.cloud.size() != n) {
      std::fprintf(stderr, "%s: %zu points, %zu expected\n", path.c_str(), s.cloud.size(), n);
      std::exit(1);
    }
  };
  auto decode = [&](const std::string& path) {
    const autotour::MappedFile file(path);
    const autotour::io::InputBytes input(file.bytes(), path);
    const e57::Reader reader(input);
    std::size_t got = 0;
    double sum = 0;
    reader.Decode(0, [&](const e57::Batch& b) {
      got += b.size;
      sum += b.x[b.size - 1];
    });
    if (got != n || !(sum == sum)) std::exit(1);
  };

  struct Method {
    const char* name;
    std::string path;
    bool decode_only;
    std::vector<double> t;
  };
  std::vector<Method> methods = {
      {"ReadScan, binary PLY (float xyz + uchar RGB)", ply, false, {}},
      {"ReadScan, E57 Float double xyz + Integer RGB", e57d, false, {}},
      {"ReadScan, E57 Float single xyz + Integer RGB", e57s, false, {}},
      {"E57 record decoding alone (Reader::Decode, double)", e57d, true, {}}};
  for (int r = 0; r < reps + 1; ++r) {  // the first round warms the page cache and is dropped
    for (Method& m : methods) {
      const auto t0 = std::chrono::steady_clock::now();
      if (m.decode_only) {
        decode(m.path);
      } else {
        read(m.path);
      }
      if (r > 0) m.t.push_back(Seconds(t0));
    }
  }
  const double ply_s = Median(methods[0].t);
  std::printf("| method | file MB | median s | M points/s | time ratio to the PLY |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const Method& m : methods) {
    const double s = Median(m.t);
    std::printf("| %s | %.0f | %.3f | %.1f | %.2f |\n", m.name,
                static_cast<double>(std::filesystem::file_size(m.path)) / 1e6, s,
                static_cast<double>(n) / s / 1e6, s / ply_s);
  }
  std::printf("\n%zu points, median of %d reps\n", n, reps);
  std::filesystem::remove_all(dir);
  return 0;
}
