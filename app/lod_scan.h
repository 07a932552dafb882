#pragma once

// Opening a scan for rendering: through the LOD octree (default), loaded from its cache when the
// cache is valid, otherwise read, built and cached; or every point in file order (--no-lod).
//
// Cache location: --cache DIR, else beside the scan ("<scan>.atlod") when its directory is
// writable by its permission bits (also for root), else $XDG_CACHE_HOME/autotour (or ~/.cache/autotour); in a cache directory the name
// is "<scan file name>-<hash of its absolute path>.atlod". If the cache cannot be written the
// octree is built in memory (a warning says why) and the run goes on.

#include <optional>
#include <string>

#include "app/commands.h"
#include "autotour/cloud/octree_cache.h"
#include "autotour/cloud/spacing.h"
#include "autotour/render/lod_traversal.h"

namespace autotour::app {

struct LodArgs {
  bool no_lod = false;
  std::string cache_dir;
  std::size_t point_budget = render::LodOptions{}.point_budget;
  double min_spacing_px = render::LodOptions{}.min_spacing_px;
  OctreeOptions octree;
  render::LodOptions Options() const { return {point_budget, min_spacing_px}; }
};
// --no-lod and --cache; with `render_options`, also --point-budget and --lod-spacing-px
// (explore takes those from its config: lod.point_budget, lod.min_spacing_px).
void AddLodOptions(CLI::App* cmd, LodArgs* args, bool render_options);

struct OpenedScan {
  io::ScanInfo info;
  SpacingEstimate spacing;
  BoundingBox box;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::optional<PointCloud> cloud;  // --no-lod
  std::optional<Octree> octree;     // default
  std::string cache_path;           // empty when not cached
  std::uint64_t cache_bytes = 0;
  std::string cache_status;         // "loaded", "built (<why the cache was not used>)", "off"
  double read_seconds = 0, spacing_seconds = 0, build_seconds = 0, total_seconds = 0;
  std::size_t size() const { return octree ? octree->size() : cloud ? cloud->size() : 0; }
};

// Opens the scan. `spacing_options` change the spacing estimate (and so are part of the cache key).
OpenedScan OpenScan(const ScanArgs& scan, const LodArgs& lod, const SpacingOptions& spacing_options = {});

// Where the cache of `scan_path` goes (see the top of the file).
std::string CachePath(const std::string& scan_path, const std::string& cache_dir);

}  // namespace autotour::app
