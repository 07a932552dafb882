// Makes the large scans of the LOD benchmark from a real scan (not committed: bench/data/ is
// git-ignored). The source is tiled nx x nz times in the X-Z plane (the 7-Scenes kitchen's floor
// is nearly that plane: up = (0.025, -0.881, -0.473)), each tile `gap` apart, and densified: each
// source point gives `densify` points jittered uniformly in the cube of side `jitter` around it
// (the kitchen's points are the centres of 1 cm voxels, so jitter = 1 cm spreads them over their
// voxel). Of the tiles x densify x source candidates, exactly N are written, evenly spread
// (candidate i is kept when floor((i + 1) N / C) > floor(i N / C)). Output: binary PLY, float xyz +
// uchar rgb (15 bytes a point). Deterministic (fixed seed).
//
//   make_big_scan SOURCE OUT.ply --points N [--tiles NX,NZ] [--densify D] [--jitter J] [--gap G]

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "autotour/io/read_scan.h"

int main(int argc, char** argv) {
  using namespace autotour;
  if (argc < 5) {
    std::fprintf(stderr,
                 "usage: make_big_scan SOURCE OUT.ply --points N [--tiles NX,NZ] [--densify D] "
                 "[--jitter J] [--gap G]\n");
    return 2;
  }
  const std::string source = argv[1], out = argv[2];
  std::uint64_t n = 0;
  int nx = 1, nz = 1, densify = 1;
  double jitter = 0.01, gap = 0.5;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string f = argv[i], v = argv[i + 1];
    if (f == "--points")
      n = std::stoull(v);
    else if (f == "--tiles")
      std::sscanf(v.c_str(), "%d,%d", &nx, &nz);
    else if (f == "--densify")
      densify = std::stoi(v);
    else if (f == "--jitter")
      jitter = std::stod(v);
    else if (f == "--gap")
      gap = std::stod(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", f.c_str());
      return 2;
    }
  }
  const io::Scan scan = io::ReadScan(source);
  const BoundingBox box = ComputeBoundingBox(scan.cloud);
  const Eigen::Vector3d ext = box.Extent();
  const std::uint64_t candidates =
      static_cast<std::uint64_t>(nx) * nz * densify * scan.cloud.size();
  if (n == 0 || n > candidates) {
    std::fprintf(stderr, "--points must be in 1..%llu (tiles x densify x source)\n",
                 static_cast<unsigned long long>(candidates));
    return 2;
  }
  std::FILE* f = std::fopen(out.c_str(), "wb");
  if (f == nullptr) {
    std::perror(out.c_str());
    return 2;
  }
  std::fprintf(
      f,
      "ply\nformat binary_little_endian 1.0\ncomment made by autotour bench/make_big_scan from %s: "
      "%dx%d tiles, densify %d, jitter %g\nelement vertex %llu\nproperty float x\nproperty float "
      "y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar "
      "blue\nend_header\n",
      source.c_str(), nx, nz, densify, jitter, static_cast<unsigned long long>(n));
  std::mt19937_64 rng(20261213u);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::vector<unsigned char> buf;
  buf.reserve(15 * 65536);
  std::uint64_t i = 0, written = 0;
  for (int tz = 0; tz < nz; ++tz) {
    for (int tx = 0; tx < nx; ++tx) {
      const Eigen::Vector3d shift(tx * (ext.x() + gap), 0.0, tz * (ext.z() + gap));
      const Eigen::Vector3d base = scan.cloud.origin + shift;
      for (const Point& p : scan.cloud.points) {
        for (int d = 0; d < densify; ++d, ++i) {
          // Random draws for every candidate (kept or not): the output does not depend on N's
          // rounding of earlier candidates.
          const float jx = u(rng), jy = u(rng), jz = u(rng);
          if ((i + 1) * n / candidates == i * n / candidates) continue;
          const float j = static_cast<float>(jitter);
          const float xyz[3] = {static_cast<float>(base.x() + p.x + (densify > 1 ? j * jx : 0.0f)),
                                static_cast<float>(base.y() + p.y + (densify > 1 ? j * jy : 0.0f)),
                                static_cast<float>(base.z() + p.z + (densify > 1 ? j * jz : 0.0f))};
          const std::size_t at = buf.size();
          buf.resize(at + 15);
          std::memcpy(buf.data() + at, xyz, 12);
          buf[at + 12] = p.r;
          buf[at + 13] = p.g;
          buf[at + 14] = p.b;
          ++written;
          if (buf.size() >= 15 * 65536) {
            if (std::fwrite(buf.data(), 1, buf.size(), f) != buf.size()) {
              std::perror(out.c_str());
              return 2;
            }
            buf.clear();
          }
        }
      }
    }
  }
  if (std::fwrite(buf.data(), 1, buf.size(), f) != buf.size() || std::fclose(f) != 0) {
    std::perror(out.c_str());
    return 2;
  }
  std::printf(
      "%s: %llu points (%dx%d tiles of %zu, densify %d), extent %.2f x %.2f x %.2f per tile\n",
      out.c_str(), static_cast<unsigned long long>(written), nx, nz, scan.cloud.size(), densify,
      ext.x(), ext.y(), ext.z());
  return written == n ? 0 : 3;
}
