#pragma once

// The LOD octree's cache file: built once per scan, memory-mapped on later runs (no point is read
// at load time: a second start costs a header, the node table and a few sampled pages).
//
// Layout (little-endian, this machine's layout of the structs):
//   [0, 256)             CacheHeader (below)
//   [256, ...)           metadata: opaque bytes of the caller (the app stores the scan's
//                        description as JSON)
//   [points_offset, ...) the points in node order (16 bytes each), points_offset page-aligned
//   [nodes_offset, ...)  the node table (OctreeNode, 40 bytes each)
//
// Validation before anything is trusted: magic, version and sizes; the header's own hash; the
// scan's fingerprint (size, mtime in ns, hash of its first and last 64 KiB) and the options hash
// must equal the caller's; the file size must be exact; the node table and the metadata must
// match their hashes, and the node table must be a well-formed tree whose spans tile the points
// exactly once; 64 pages of the point array, spread over it, must match their hash. A cache that
// fails any check is reported as stale or corrupt (LoadOctreeCache returns nullopt with the
// reason) and the caller rebuilds it. The points between the sampled pages are not hashed (that
// would read the whole file at every start).
//
// Writing: into "<path>.tmp.<pid>" (space reserved with posix_fallocate first, so a full disk is
// an error, not a SIGBUS), the octree built in place in the mapped file, header written last,
// then renamed over `path`: a reader never sees a partial cache.

#include <cstdint>
#include <optional>
#include <string>

#include "autotour/cloud/octree.h"

namespace autotour {

inline constexpr std::uint32_t kOctreeCacheVersion = 2;  // 2: points of a node in Morton order

// What identifies the scan file a cache was built from.
struct ScanFingerprint {
  std::uint64_t size = 0;
  std::int64_t mtime_ns = 0;
  std::uint64_t header_hash = 0;  // hash of the first and the last 64 KiB
  bool operator==(const ScanFingerprint&) const = default;
};

// Throws InputError if the file cannot be read.
ScanFingerprint FingerprintScan(const std::string& path);

// 64-bit hash of bytes (not cryptographic; detects corruption and stale files).
std::uint64_t HashBytes(const void* data, std::size_t bytes, std::uint64_t seed = 0);

// Identifies a cache's content: the scan and everything that changes the tree (the caller mixes
// in its read options; the octree options are mixed in by the functions below).
struct OctreeCacheKey {
  ScanFingerprint scan;
  std::uint64_t options_hash = 0;
};

struct CachedOctree {
  Octree octree;
  std::string metadata;
  std::string path;
  std::uint64_t file_bytes = 0;
};

// Loads a valid cache, or returns nullopt with the reason in *why (missing, stale, corrupt).
std::optional<CachedOctree> LoadOctreeCache(const std::string& path, const OctreeCacheKey& key,
                                            const OctreeOptions& options, std::string* why);

// Builds the octree of `cloud` into the cache at `path` and loads it (the cloud is not changed;
// the caller may free it afterwards). Throws InputError if the cache cannot be written.
CachedOctree WriteOctreeCache(const std::string& path, const PointCloud& cloud, double spacing,
                              const OctreeCacheKey& key, const OctreeOptions& options,
                              const std::string& metadata);

}  // namespace autotour
