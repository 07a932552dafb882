#pragma once

// Opening a scan for rendering and touring: through the LOD octree (default), loaded from its
// cache when the cache is valid, otherwise read, built and cached; or every point in file order
// (no_lod). `info`, `render`, `probe`, `explore` and the Python module all open a scan here.
//
// Cache location: ScanSource::cache_dir, else beside the scan ("<scan>.atlod") when its directory
// is writable by its permission bits (also for root), else $XDG_CACHE_HOME/autotour (or
// ~/.cache/autotour); in a cache directory the name is "<scan file name>-<hash of its absolute
// path>.atlod". If the cache cannot be written the octree is built in memory (a warning says why)
// and the run goes on.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "autotour/cloud/octree.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/cloud/spacing.h"
#include "autotour/io/read_scan.h"
#include "autotour/pipeline/copc_octree.h"

namespace autotour::pipeline {

// Where a scan comes from and how it is read and indexed.
struct ScanSource {
  std::string path;
  io::ReadOptions read;
  bool no_lod = false;    // every point, brute force, instead of the LOD octree
  std::string cache_dir;  // empty: the default place (see the top of the file)
  OctreeOptions octree;
  // A COPC file whose points (16 bytes each) fit in this many MiB is decoded whole when opened;
  // a larger one is decoded node by node on demand, keeping at most this much resident
  // (pipeline/copc_octree.h CopcNodeCache; docs/lod.md "Nodes on demand").
  std::uint64_t copc_cache_mb = 2048;
};

struct OpenedScan {
  io::ScanInfo info;
  SpacingEstimate spacing;
  BoundingBox box;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::optional<PointCloud> cloud;  // no_lod
  std::optional<Octree> octree;     // default
  std::string cache_path;           // empty when not cached
  std::uint64_t cache_bytes = 0;
  std::string cache_status;  // "loaded", "built (<why the cache was not used>)", "in memory", "off"
  // Where the octree comes from: "autotour" (built here, or its cache) or "copc" (the file's own
  // hierarchy, io/copc.h: then `copc` says what the file declared).
  std::string lod_source;
  struct CopcHierarchy {
    std::size_t pages = 0;  // hierarchy pages read
    Eigen::Vector3d center = Eigen::Vector3d::Zero();
    double halfsize = 0, root_spacing = 0;
  };
  std::optional<CopcHierarchy> copc;
  std::shared_ptr<CopcNodeCache> copc_cache;  // nodes decoded on demand (null: all decoded)
  double read_seconds = 0, spacing_seconds = 0, build_seconds = 0, total_seconds = 0;
  std::size_t size() const { return octree ? octree->size() : cloud ? cloud->size() : 0; }
};

// Opens the scan file. `spacing_options` change the spacing estimate (and so are part of the cache
// key). Throws InputError for a missing, unreadable or malformed file.
OpenedScan OpenScan(const ScanSource& source, const SpacingOptions& spacing_options = {});

// A cloud already in memory (the Python module's Scan.from_arrays): its spacing estimated, its
// octree built in memory unless `no_lod` (nothing cached). `info.path` names it in messages.
OpenedScan OpenCloud(PointCloud cloud, io::ScanInfo info, bool no_lod,
                     const OctreeOptions& octree = {}, const SpacingOptions& spacing_options = {});

// Where the cache of `scan_path` goes (see the top of the file).
std::string CachePath(const std::string& scan_path, const std::string& cache_dir,
                      int e57_scan = -1);

// The scan's description, the one JSON form of `info --json`, of summary.json's "scene" and of the
// cache's metadata: path, format, declared_points, points, dropped, bbox_min, bbox_max, origin,
// has_color, color_bits, color_source (a name: "file", ...), warnings, load_seconds, spacing,
// spacing_p90, spacing_queries, spacing_seconds, scans (an E57 file's scans, else empty), and
// "lod" (null without an octree; its "source" is "autotour" or "copc", and a COPC file adds
// "copc": pages, center, halfsize, root_spacing).
nlohmann::json ScanJson(const OpenedScan& scan);

}  // namespace autotour::pipeline
