#include "autotour/io/ply_writer.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "autotour/core/error.h"

namespace autotour::io {

void WritePly(const PointCloud& cloud, const std::string& path, const std::string& comment) {
  const bool use_double = !cloud.origin.isZero();
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) throw InputError(std::string("cannot write: ") + std::strerror(errno), path);
  std::string header = "ply\nformat binary_little_endian 1.0\n";
  if (!comment.empty()) header += "comment " + comment + "\n";
  header += "element vertex " + std::to_string(cloud.size()) + "\n";
  const char* t = use_double ? "double" : "float";
  for (const char* axis : {"x", "y", "z"})
    header += std::string("property ") + t + " " + axis + "\n";
  header += "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  bool ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
  const std::size_t record = (use_double ? 24 : 12) + 3;
  std::vector<unsigned char> buffer;
  constexpr std::size_t kBatch = 1 << 16;
  buffer.reserve(kBatch * record);
  for (std::size_t i = 0; ok && i < cloud.size(); i += kBatch) {
    buffer.clear();
    const std::size_t end = std::min(cloud.size(), i + kBatch);
    for (std::size_t k = i; k < end; ++k) {
      const Point& p = cloud.points[k];
      unsigned char rec[27];
      if (use_double) {
        const double xyz[3] = {cloud.origin.x() + p.x, cloud.origin.y() + p.y,
                               cloud.origin.z() + p.z};
        std::memcpy(rec, xyz, 24);
      } else {
        std::memcpy(rec, &p.x, 12);
      }
      const std::size_t o = use_double ? 24 : 12;
      rec[o] = p.r;
      rec[o + 1] = p.g;
      rec[o + 2] = p.b;
      buffer.insert(buffer.end(), rec, rec + record);
    }
    ok = std::fwrite(buffer.data(), 1, buffer.size(), f) == buffer.size();
  }
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    std::filesystem::remove(tmp);
    throw InputError("write failed (disk full?)", path);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace autotour::io
