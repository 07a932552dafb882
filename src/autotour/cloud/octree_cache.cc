#include "autotour/cloud/octree_cache.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/core/hash.h"

namespace autotour {
namespace {

constexpr char kMagic[8] = {'A', 'T', 'L', 'O', 'D', 'v', '1', '\n'};
constexpr std::size_t kHeaderBytes = 256;
constexpr std::size_t kPage = 4096;
constexpr std::size_t kFingerprintBytes = 64 * 1024;
constexpr int kSampledPages = 64;

struct CacheHeader {
  char magic[8];
  std::uint32_t version;
  std::uint32_t header_bytes;
  std::uint64_t scan_size;
  std::int64_t scan_mtime_ns;
  std::uint64_t scan_hash;
  std::uint64_t options_hash;
  std::uint64_t point_count;
  std::uint64_t node_count;
  std::uint64_t metadata_offset, metadata_bytes;
  std::uint64_t points_offset;
  std::uint64_t nodes_offset;
  std::uint64_t file_size;
  double origin[3];
  double box_min[3], box_max[3];
  double spacing;
  std::uint64_t nodes_hash, metadata_hash, points_sample_hash;
  std::uint64_t header_hash;  // of every byte above
};
static_assert(sizeof(CacheHeader) <= kHeaderBytes);

std::uint64_t FullOptionsHash(const OctreeCacheKey& key, const OctreeOptions& options) {
  const std::uint64_t o[3] = {key.options_hash, options.leaf_points,
                              static_cast<std::uint64_t>(options.max_level)};
  return HashBytes(o, sizeof(o), 0x10d);
}

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

// Hash of kSampledPages pages spread over the points (all of them for small files).
std::uint64_t SamplePointsHash(const std::uint8_t* points, std::uint64_t bytes) {
  std::uint64_t h = HashBytes(&bytes, sizeof(bytes), 0x5a);
  const std::uint64_t pages = (bytes + kPage - 1) / kPage;
  const std::uint64_t step = std::max<std::uint64_t>(1, pages / kSampledPages);
  for (std::uint64_t p = 0; p < pages; p += step) {
    const std::uint64_t b = p * kPage, n = std::min<std::uint64_t>(kPage, bytes - b);
    h = HashBytes(points + b, n, h);
  }
  if (pages > 0) {  // and always the last page
    const std::uint64_t b = (pages - 1) * kPage;
    h = HashBytes(points + b, bytes - b, h);
  }
  return h;
}

// A read-only mapping released with the octree.
struct Mapping {
  void* data = nullptr;
  std::size_t size = 0;
  ~Mapping() {
    if (data != nullptr) ::munmap(data, size);
  }
};

// The nodes form a tree (breadth-first, children after parents, within bounds) whose spans tile
// [0, points) exactly once.
bool WellFormed(const OctreeNode* nodes, std::uint64_t count, std::uint64_t points,
                std::string* why) {
  if (count == 0) {
    *why = "no nodes";
    return false;
  }
  std::vector<std::pair<std::uint64_t, std::uint64_t>> spans;
  spans.reserve(count);
  std::uint64_t referenced = 1;  // the root
  for (std::uint64_t i = 0; i < count; ++i) {
    const OctreeNode& n = nodes[i];
    if (n.first > points || n.count > points - n.first) {
      *why = "a node's span is out of bounds";
      return false;
    }
    if (!(n.side > 0) || !std::isfinite(n.side) || !(n.spacing > 0)) {
      *why = "a node's cube is invalid";
      return false;
    }
    if (n.child_mask != 0) {
      const std::uint64_t k = static_cast<std::uint64_t>(n.child_count());
      if (n.first_child <= i || n.first_child + k > count) {
        *why = "a node's children are out of order";
        return false;
      }
      for (std::uint64_t c = 0; c < k; ++c) {
        if (nodes[n.first_child + c].level != n.level + 1) {
          *why = "a child's level is not its parent's + 1";
          return false;
        }
      }
      referenced += k;
    }
    spans.emplace_back(n.first, n.first + n.count);
  }
  if (referenced != count) {
    *why = "the node table is not one tree";
    return false;
  }
  std::sort(spans.begin(), spans.end());
  std::uint64_t at = 0;
  for (const auto& [b, e] : spans) {
    if (b != at) {
      *why = "the node spans do not tile the points";
      return false;
    }
    at = e;
  }
  if (at != points) {
    *why = "the node spans do not cover the points";
    return false;
  }
  return true;
}

}  // namespace

std::uint64_t HashBytes(const void* data, std::size_t bytes, std::uint64_t seed) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint64_t h = Fmix64(seed ^ 0x9e3779b97f4a7c15ULL ^ bytes);
  std::size_t i = 0;
  // Four independent lanes over 32-byte blocks (fast), then the tail.
  std::uint64_t lane[4] = {h, h ^ 1, h ^ 2, h ^ 3};
  for (; i + 32 <= bytes; i += 32) {
    for (int k = 0; k < 4; ++k) {
      std::uint64_t w;
      std::memcpy(&w, p + i + 8 * k, 8);
      lane[k] = (lane[k] ^ w) * 0x100000001b3ULL;
      lane[k] ^= lane[k] >> 29;
    }
  }
  h = Fmix64(lane[0] ^ Fmix64(lane[1] ^ Fmix64(lane[2] ^ Fmix64(lane[3]))));
  for (; i < bytes; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  return Fmix64(h);
}

ScanFingerprint FingerprintScan(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(Errno("cannot open the scan"), path);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw InputError(Errno("cannot stat the scan"), path);
  }
  ScanFingerprint f;
  f.size = static_cast<std::uint64_t>(st.st_size);
  f.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
  std::vector<std::uint8_t> buf(2 * kFingerprintBytes);
  const std::size_t head =
      static_cast<std::size_t>(std::min<std::uint64_t>(f.size, kFingerprintBytes));
  std::size_t got = 0;
  if (head > 0) {
    const ssize_t n = ::pread(fd, buf.data(), head, 0);
    got = n > 0 ? static_cast<std::size_t>(n) : 0;
  }
  if (f.size > kFingerprintBytes) {
    const std::uint64_t tail_at =
        std::max<std::uint64_t>(kFingerprintBytes, f.size - kFingerprintBytes);
    const ssize_t n = ::pread(fd, buf.data() + got, static_cast<std::size_t>(f.size - tail_at),
                              static_cast<off_t>(tail_at));
    got += n > 0 ? static_cast<std::size_t>(n) : 0;
  }
  ::close(fd);
  f.header_hash = HashBytes(buf.data(), got, f.size);
  return f;
}

std::optional<CachedOctree> LoadOctreeCache(const std::string& path, const OctreeCacheKey& key,
                                            const OctreeOptions& options, std::string* why) {
  std::string local_why;
  if (why == nullptr) why = &local_why;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *why = errno == ENOENT ? "no cache yet" : Errno("cannot open");
    return std::nullopt;
  }
  struct stat st {};
  CacheHeader h{};
  const bool read_ok = ::fstat(fd, &st) == 0 && st.st_size >= static_cast<off_t>(kHeaderBytes) &&
                       ::pread(fd, &h, sizeof(h), 0) == static_cast<ssize_t>(sizeof(h));
  auto fail = [&](const std::string& reason) -> std::optional<CachedOctree> {
    *why = reason;
    return std::nullopt;
  };
  if (!read_ok) {
    ::close(fd);
    return fail("truncated header");
  }
  if (std::memcmp(h.magic, kMagic, sizeof(kMagic)) != 0) {
    ::close(fd);
    return fail("not an autotour LOD cache");
  }
  if (h.version != kOctreeCacheVersion) {
    ::close(fd);
    return fail("cache version " + std::to_string(h.version) + ", expected " +
                std::to_string(kOctreeCacheVersion));
  }
  if (h.header_hash != HashBytes(&h, offsetof(CacheHeader, header_hash))) {
    ::close(fd);
    return fail("corrupt header");
  }
  const ScanFingerprint stored{h.scan_size, h.scan_mtime_ns, h.scan_hash};
  if (!(stored == key.scan)) {
    ::close(fd);
    return fail("stale: the scan changed (size, time or content)");
  }
  if (h.options_hash != FullOptionsHash(key, options)) {
    ::close(fd);
    return fail("stale: built with other options");
  }
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  const bool layout_ok =
      h.file_size == file_size && h.header_bytes == kHeaderBytes &&
      h.metadata_offset == kHeaderBytes && h.metadata_bytes <= file_size &&
      h.points_offset % kPage == 0 && h.points_offset >= h.metadata_offset + h.metadata_bytes &&
      h.point_count <= (file_size - std::min(file_size, h.points_offset)) / sizeof(Point) &&
      h.nodes_offset == h.points_offset + h.point_count * sizeof(Point) && h.node_count > 0 &&
      h.node_count <= (file_size - std::min(file_size, h.nodes_offset)) / sizeof(OctreeNode) &&
      h.nodes_offset + h.node_count * sizeof(OctreeNode) == file_size;
  if (!layout_ok) {
    ::close(fd);
    return fail("corrupt: sizes do not add up (truncated?)");
  }
  void* data = ::mmap(nullptr, file_size, PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (data == MAP_FAILED) return fail(Errno("cannot map"));
  auto mapping = std::make_shared<Mapping>();
  mapping->data = data;
  mapping->size = file_size;
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  const auto* nodes = reinterpret_cast<const OctreeNode*>(bytes + h.nodes_offset);
  if (HashBytes(nodes, h.node_count * sizeof(OctreeNode)) != h.nodes_hash)
    return fail("corrupt node table");
  if (HashBytes(bytes + h.metadata_offset, h.metadata_bytes) != h.metadata_hash)
    return fail("corrupt metadata");
  if (!WellFormed(nodes, h.node_count, h.point_count, why)) {
    *why = "corrupt node table: " + *why;
    return std::nullopt;
  }
  if (SamplePointsHash(bytes + h.points_offset, h.point_count * sizeof(Point)) !=
      h.points_sample_hash) {
    return fail("corrupt points");
  }
  CachedOctree out;
  out.metadata.assign(reinterpret_cast<const char*>(bytes + h.metadata_offset), h.metadata_bytes);
  out.path = path;
  out.file_bytes = file_size;
  BoundingBox box;
  box.min = Eigen::Vector3d(h.box_min[0], h.box_min[1], h.box_min[2]);
  box.max = Eigen::Vector3d(h.box_max[0], h.box_max[1], h.box_max[2]);
  out.octree = Octree::FromStorage(
      std::span<const Point>(reinterpret_cast<const Point*>(bytes + h.points_offset),
                             h.point_count),
      std::span<const OctreeNode>(nodes, h.node_count),
      Eigen::Vector3d(h.origin[0], h.origin[1], h.origin[2]), h.spacing, box, mapping);
  return out;
}

CachedOctree WriteOctreeCache(const std::string& path, const PointCloud& cloud, double spacing,
                              const OctreeCacheKey& key, const OctreeOptions& options,
                              const std::string& metadata) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "octree options");
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(Errno("cannot create the LOD cache"), tmp);
  struct Cleanup {
    int fd;
    std::string tmp;
    bool done = false;
    ~Cleanup() {
      if (fd >= 0) ::close(fd);
      if (!done) ::unlink(tmp.c_str());
    }
  } cleanup{fd, tmp};
  CacheHeader h{};
  std::memcpy(h.magic, kMagic, sizeof(kMagic));
  h.version = kOctreeCacheVersion;
  h.header_bytes = kHeaderBytes;
  h.scan_size = key.scan.size;
  h.scan_mtime_ns = key.scan.mtime_ns;
  h.scan_hash = key.scan.header_hash;
  h.options_hash = FullOptionsHash(key, options);
  h.point_count = cloud.size();
  h.metadata_offset = kHeaderBytes;
  h.metadata_bytes = metadata.size();
  h.points_offset = (kHeaderBytes + metadata.size() + kPage - 1) / kPage * kPage;
  h.nodes_offset = h.points_offset + h.point_count * sizeof(Point);
  const std::uint64_t points_bytes = h.point_count * sizeof(Point);
  if (::posix_fallocate(fd, 0, static_cast<off_t>(h.nodes_offset)) != 0) {
    throw InputError("cannot reserve " + std::to_string(h.nodes_offset >> 20) +
                         " MiB for the LOD cache (disk full?)",
                     tmp);
  }
  for (int a = 0; a < 3; ++a) h.origin[a] = cloud.origin[a];
  h.spacing = spacing;
  BoundingBox box;
  for (const Point& p : cloud.points) {
    const Eigen::Vector3d x = cloud.origin + Eigen::Vector3d(p.x, p.y, p.z);
    box.min = box.min.cwiseMin(x);
    box.max = box.max.cwiseMax(x);
  }
  for (int a = 0; a < 3; ++a) {
    h.box_min[a] = box.min[a];
    h.box_max[a] = box.max[a];
  }
  std::vector<OctreeNode> nodes;
  if (points_bytes > 0) {
    void* data = ::mmap(nullptr, h.nodes_offset, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (data == MAP_FAILED) throw InputError(Errno("cannot map the LOD cache for writing"), tmp);
    auto* pts = reinterpret_cast<Point*>(static_cast<std::uint8_t*>(data) + h.points_offset);
    std::memcpy(pts, cloud.points.data(), points_bytes);
    const std::span<Point> span(pts, cloud.size());
    Eigen::Vector3f lo;
    float side = 0;
    Octree::RootCube(span, &lo, &side);
    try {
      nodes = Octree::BuildInPlace(span, lo, side, options);
    } catch (...) {
      ::munmap(data, h.nodes_offset);
      throw;
    }
    h.points_sample_hash =
        SamplePointsHash(reinterpret_cast<const std::uint8_t*>(pts), points_bytes);
    ::munmap(data, h.nodes_offset);
  } else {
    Eigen::Vector3f lo = Eigen::Vector3f::Zero();
    nodes = Octree::BuildInPlace({}, lo, 1.0f, options);
    h.points_sample_hash = SamplePointsHash(nullptr, 0);
  }
  h.node_count = nodes.size();
  h.file_size = h.nodes_offset + nodes.size() * sizeof(OctreeNode);
  h.nodes_hash = HashBytes(nodes.data(), nodes.size() * sizeof(OctreeNode));
  h.metadata_hash = HashBytes(metadata.data(), metadata.size());
  h.header_hash = HashBytes(&h, offsetof(CacheHeader, header_hash));
  auto write_at = [&](const void* src, std::size_t n, std::uint64_t at) {
    const auto* b = static_cast<const std::uint8_t*>(src);
    while (n > 0) {
      const ssize_t w = ::pwrite(fd, b, n, static_cast<off_t>(at));
      if (w <= 0) throw InputError(Errno("cannot write the LOD cache"), tmp);
      b += w;
      at += static_cast<std::uint64_t>(w);
      n -= static_cast<std::size_t>(w);
    }
  };
  write_at(nodes.data(), nodes.size() * sizeof(OctreeNode), h.nodes_offset);
  write_at(metadata.data(), metadata.size(), h.metadata_offset);
  std::vector<std::uint8_t> header(kHeaderBytes, 0);
  std::memcpy(header.data(), &h, sizeof(h));
  write_at(header.data(), header.size(), 0);
  if (::ftruncate(fd, static_cast<off_t>(h.file_size)) != 0)
    throw InputError(Errno("cannot size the LOD cache"), tmp);
  ::close(cleanup.fd);
  cleanup.fd = -1;
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError("cannot rename the LOD cache into place: " + ec.message(), path);
  cleanup.done = true;
  std::string load_why;
  auto loaded = LoadOctreeCache(path, key, options, &load_why);
  if (!loaded) throw InputError("the LOD cache just written does not validate: " + load_why, path);
  return std::move(*loaded);
}

}  // namespace autotour
