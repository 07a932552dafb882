#include "autotour/pipeline/open_scan.h"

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "autotour/cloud/octree_cache.h"
#include "autotour/core/error.h"
#include "autotour/core/file_arena.h"
#include "autotour/core/logging.h"
#include "autotour/core/mapped_file.h"
#include "autotour/pipeline/copc_octree.h"

namespace autotour::pipeline {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string Hex(std::uint64_t x) {
  char b[17];
  std::snprintf(b, sizeof(b), "%016llx", static_cast<unsigned long long>(x));
  return b;
}

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The sub-scans of an E57 file (`info` lists them; the cache keeps them for the next `info`).
nlohmann::json SubScansJson(const std::vector<io::SubScanInfo>& scans) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const io::SubScanInfo& s = scans[k];
    out.push_back({{"index", k},
                   {"name", s.name},
                   {"guid", s.guid},
                   {"records", s.records},
                   {"points", s.points},
                   {"selected", s.selected},
                   {"rotation_wxyz", s.rotation_wxyz},
                   {"translation", s.translation}});
  }
  return out;
}

std::vector<io::SubScanInfo> SubScansFromJson(const nlohmann::json& j) {
  std::vector<io::SubScanInfo> out;
  for (const nlohmann::json& e : j) {
    io::SubScanInfo s;
    s.name = e.at("name").get<std::string>();
    s.guid = e.at("guid").get<std::string>();
    s.records = e.at("records").get<std::uint64_t>();
    s.points = e.at("points").get<std::uint64_t>();
    s.selected = e.at("selected").get<bool>();
    s.rotation_wxyz = e.at("rotation_wxyz").get<std::array<double, 4>>();
    s.translation = e.at("translation").get<std::array<double, 3>>();
    out.push_back(std::move(s));
  }
  return out;
}

// The cache's metadata: what reading the scan told (the rest is in the octree itself).
nlohmann::json CacheMetadata(const io::ScanInfo& i, const SpacingEstimate& s) {
  return {{"path", i.path},
          {"format", i.format},
          {"declared_points", i.declared_points},
          {"points", i.points},
          {"dropped", i.dropped},
          {"has_color", i.has_color},
          {"color_bits", i.color_bits},
          {"color_source", ToString(i.color_source)},
          {"warnings", i.warnings},
          {"scans", SubScansJson(i.sub_scans)},
          {"load_seconds", i.load_seconds},
          {"spacing", s.median},
          {"spacing_p90", s.p90},
          {"spacing_queries", s.queries}};
}

ColorSource ColorSourceFromJson(const nlohmann::json& j) {
  if (j.is_number_integer()) return static_cast<ColorSource>(j.get<int>());  // caches before 0.2
  const std::string name = j.get<std::string>();
  for (ColorSource c : {ColorSource::kRgb8, ColorSource::kRgb16, ColorSource::kRgbFloat,
                        ColorSource::kIntensity, ColorSource::kHeightRamp}) {
    if (name == ToString(c)) return c;
  }
  throw std::invalid_argument("unknown color_source '" + name + "'");
}

void InfoFromJson(const nlohmann::json& j, io::ScanInfo* i, SpacingEstimate* s) {
  i->path = j.at("path").get<std::string>();
  i->format = j.at("format").get<std::string>();
  i->declared_points = j.at("declared_points").get<std::uint64_t>();
  i->points = j.at("points").get<std::uint64_t>();
  i->dropped = j.at("dropped").get<std::uint64_t>();
  i->has_color = j.at("has_color").get<bool>();
  i->color_bits = j.at("color_bits").get<int>();
  i->color_source = ColorSourceFromJson(j.at("color_source"));
  i->warnings = j.at("warnings").get<std::vector<std::string>>();
  if (j.contains("scans")) i->sub_scans = SubScansFromJson(j.at("scans"));  // caches before E57
  i->load_seconds = j.at("load_seconds").get<double>();
  s->median = j.at("spacing").get<double>();
  s->p90 = j.at("spacing_p90").get<double>();
  s->queries = j.at("spacing_queries").get<int>();
}

// Writable by its permission bits, not only by access(): root passes access() on every
// directory, and a shared read-only data folder must not receive caches.
bool WritableDir(const fs::path& dir) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return false;
  if (::geteuid() == 0 && (st.st_mode & (S_IWUSR | S_IWGRP | S_IWOTH)) == 0) return false;
  return ::access(dir.c_str(), W_OK | X_OK) == 0;
}

void SetBounds(OpenedScan* out) {
  if (out->octree) {
    out->box = out->octree->box();
    out->origin = out->octree->origin();
  } else {
    out->box = ComputeBoundingBox(*out->cloud);
    out->origin = out->cloud->origin;
  }
}

}  // namespace

std::string CachePath(const std::string& scan_path, const std::string& cache_dir, int e57_scan) {
  const fs::path scan = fs::absolute(scan_path).lexically_normal();
  // One cache per selected E57 scan (--scan N), beside the one of the whole file.
  const std::string suffix = e57_scan >= 0 ? ".scan" + std::to_string(e57_scan) : std::string();
  auto in_dir = [&](const fs::path& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    const std::string abs = scan.string();
    return (dir / (scan.filename().string() + "-" +
                   Hex(HashBytes(abs.data(), abs.size())).substr(0, 12) + suffix + ".atlod"))
        .string();
  };
  if (!cache_dir.empty()) return in_dir(cache_dir);
  if (WritableDir(scan.parent_path())) return scan.string() + suffix + ".atlod";
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const fs::path base = xdg != nullptr && *xdg != '\0'     ? fs::path(xdg)
                        : home != nullptr && *home != '\0' ? fs::path(home) / ".cache"
                                                           : fs::temp_directory_path();
  return in_dir(base / "autotour");
}

OpenedScan OpenScan(const ScanSource& args, const SpacingOptions& spacing_options) {
  const ScanSource& lod = args;
  const Clock::time_point start = Clock::now();
  OpenedScan out;
  std::string why;
  if (!lod.octree.Check(&why)) throw InputError(why, "octree options");
  if (!lod.no_lod && IsCopcFile(args.path)) {
    // COPC: its own octree is the LOD (pipeline/copc_octree.h); nothing is built or cached.
    const std::uint64_t bound = args.copc_cache_mb << 20;
    CopcOctree copc =
        CopcPointCount(args.path) * sizeof(Point) <= bound
            ? ReadCopcOctree(args.path, args.read, spacing_options, lod.octree.threads)
            : OpenCopcOnDemand(args.path, bound, spacing_options);
    out.copc_cache = copc.cache;
    for (const std::string& w : copc.info.warnings) {
      if (copc.cache) spdlog::warn("{} ({})", w, args.path);
    }
    out.info = std::move(copc.info);
    out.spacing = copc.spacing;
    out.octree = std::move(copc.octree);
    out.read_seconds = out.info.load_seconds;
    out.cache_status = out.copc_cache
                           ? fmt::format(
                                 "the COPC file's own octree, nodes decoded on demand (at most "
                                 "{} MiB resident)",
                                 args.copc_cache_mb)
                           : "the COPC file's own octree (nothing to build or cache)";
    out.lod_source = "copc";
    const io::CopcInfo& ci = copc.copc.info;
    out.copc = OpenedScan::CopcHierarchy{copc.copc.pages,
                                         Eigen::Vector3d(ci.center[0], ci.center[1], ci.center[2]),
                                         ci.halfsize, ci.spacing};
    SetBounds(&out);
    out.total_seconds = Since(start);
    return out;
  }
  OctreeCacheKey key;
  if (!lod.no_lod) {
    CheckReadableFile(args.path);           // the readers' error for a missing file or a directory
    key.scan = FingerprintScan(args.path);  // InputError if unreadable
    const std::uint64_t opts[4] = {args.read.drop_invalid, args.read.strict,
                                   static_cast<std::uint64_t>(spacing_options.queries),
                                   spacing_options.seed};
    key.options_hash = HashBytes(opts, sizeof(opts), 0xa7);
    // The selected E57 scan is part of the key (mixed in only when set, so that the caches of
    // every other file keep their keys).
    if (args.read.e57_scan >= 0) {
      const std::int64_t selected = args.read.e57_scan;
      key.options_hash = HashBytes(&selected, sizeof(selected), key.options_hash);
    }
    out.cache_path = CachePath(args.path, lod.cache_dir, args.read.e57_scan);
    auto cached = LoadOctreeCache(out.cache_path, key, lod.octree, &why);
    if (cached) {
      try {
        InfoFromJson(nlohmann::json::parse(cached->metadata), &out.info, &out.spacing);
        out.info.path = args.path;
        out.octree = std::move(cached->octree);
        out.cache_bytes = cached->file_bytes;
        out.cache_status = "loaded";
      } catch (const std::exception& e) {
        why = std::string("unreadable metadata: ") + e.what();
      }
    }
  }
  if (!out.octree) {
    Clock::time_point t0 = Clock::now();
    io::ReadOptions read = args.read;
    if (!lod.no_lod) {
      // The points of a scan read for the LOD live in file-backed memory beside the cache (its
      // disk, never /tmp, which may be RAM): the kernel writes them back and drops them under
      // memory pressure, so a scan larger than the RAM still builds (docs/lod.md, "Memory").
      auto arena = std::make_shared<FileArena>(fs::absolute(out.cache_path).parent_path().string());
      std::string arena_why;
      if (arena->Usable(&arena_why)) {
        read.point_storage = std::move(arena);
      } else {
        spdlog::info("points read into memory: {}", arena_why);
      }
    }
    io::Scan scan = io::ReadScan(args.path, read);
    out.read_seconds = Since(t0);
    // Only now (a bad scan's error stays the one line on stderr).
    if (!lod.no_lod) {
      if (why == "no cache yet") {
        spdlog::debug("LOD cache {}: {}; building it", out.cache_path, why);
      } else {
        spdlog::info("LOD cache {}: {}; building it", out.cache_path, why);
      }
    }
    out.info = scan.info;
    t0 = Clock::now();
    SpacingOptions so = spacing_options;
    if (so.threads == 0) so.threads = lod.octree.threads;
    out.spacing = EstimateSpacing(scan.cloud, so);
    out.spacing_seconds = Since(t0);
    if (lod.no_lod) {
      out.cloud = std::move(scan.cloud);
      out.cache_status = "off";
    } else {
      t0 = Clock::now();
      try {
        CachedOctree c = WriteOctreeCache(out.cache_path, scan.cloud, out.spacing.median, key,
                                          lod.octree, CacheMetadata(scan.info, out.spacing).dump());
        out.octree = std::move(c.octree);
        out.cache_bytes = c.file_bytes;
        out.cache_status = "built (" + why + ")";
      } catch (const InputError& e) {
        spdlog::warn("cannot write the LOD cache ({}); building the octree in memory",
                     FormatInputError(e));
        out.octree = Octree::Build(std::move(scan.cloud), out.spacing.median, lod.octree);
        out.cache_path.clear();
        out.cache_status = "in memory (" + e.message() + ")";
      }
      out.build_seconds = Since(t0);
    }
  }
  if (out.octree) out.lod_source = "autotour";
  SetBounds(&out);
  out.total_seconds = Since(start);
  if (out.cache_status == "loaded") out.info.load_seconds = out.total_seconds;  // no read happened
  return out;
}

OpenedScan OpenCloud(PointCloud cloud, io::ScanInfo info, bool no_lod, const OctreeOptions& octree,
                     const SpacingOptions& spacing_options) {
  const Clock::time_point start = Clock::now();
  std::string why;
  if (!octree.Check(&why)) throw InputError(why, "octree options");
  if (cloud.size() == 0) throw InputError("the scan has no points", info.path);
  OpenedScan out;
  out.info = std::move(info);
  Clock::time_point t0 = Clock::now();
  SpacingOptions so = spacing_options;
  if (so.threads == 0) so.threads = octree.threads;
  out.spacing = EstimateSpacing(cloud, so);
  out.spacing_seconds = Since(t0);
  if (no_lod) {
    out.cloud = std::move(cloud);
    out.cache_status = "off";
  } else {
    t0 = Clock::now();
    out.octree = Octree::Build(std::move(cloud), out.spacing.median, octree);
    out.build_seconds = Since(t0);
    out.cache_status = "in memory (not a file)";
    out.lod_source = "autotour";
  }
  SetBounds(&out);
  out.total_seconds = Since(start);
  return out;
}

nlohmann::json ScanJson(const OpenedScan& scan) {
  const io::ScanInfo& i = scan.info;
  nlohmann::json lod = nullptr;
  if (scan.octree) {
    const OctreeStats stats = scan.octree->Stats();
    lod = {{"levels", stats.levels},
           {"nodes", stats.nodes},
           {"leaves", stats.leaves},
           {"points_per_level", stats.points_per_level},
           {"nodes_per_level", stats.nodes_per_level},
           {"cache",
            scan.cache_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(scan.cache_path)},
           {"cache_bytes", scan.cache_bytes},
           {"cache_status", scan.cache_status},
           {"build_seconds", scan.build_seconds},
           {"open_seconds", scan.total_seconds},
           {"source", scan.lod_source}};
    if (scan.copc) {
      lod["copc"] = {{"pages", scan.copc->pages},
                     {"center", Vec(scan.copc->center)},
                     {"halfsize", scan.copc->halfsize},
                     {"root_spacing", scan.copc->root_spacing}};
    }
  }
  return {{"path", i.path},
          {"format", i.format},
          {"points", i.points},
          {"declared_points", i.declared_points},
          {"dropped", i.dropped},
          {"bbox_min", Vec(scan.box.min)},
          {"bbox_max", Vec(scan.box.max)},
          {"has_color", i.has_color},
          {"color_bits", i.color_bits},
          {"color_source", ToString(i.color_source)},
          {"origin", Vec(scan.origin)},
          {"spacing", scan.spacing.median},
          {"spacing_p90", scan.spacing.p90},
          {"spacing_queries", scan.spacing.queries},
          {"load_seconds", i.load_seconds},
          {"read_seconds", scan.read_seconds},
          {"spacing_seconds", scan.spacing_seconds},
          {"warnings", i.warnings},
          {"scans", SubScansJson(i.sub_scans)},
          {"lod", lod}};
}

}  // namespace autotour::pipeline
