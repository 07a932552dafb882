// `autotour info SCENE [--json]`: what the file holds (format, counts, bounds, colour, origin,
// spacing, load time, the LOD octree) and what explore would choose by itself (up axis, start).

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "app/commands.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/error.h"
#include "autotour/pipeline/open_scan.h"
#include "autotour/pipeline/scene_up.h"

namespace autotour::app {
namespace {

struct InfoCommandArgs {
  pipeline::ScanSource scan;
  bool json = false;
  bool suggest = true;
};

int RunInfo(const InfoCommandArgs& args) {
  pipeline::LoadedScene scene(pipeline::OpenScan(args.scan), args.scan);
  const pipeline::OpenedScan& scan = scene.scan();
  const BoundingBox& box = scan.box;
  const SpacingEstimate& spacing = scan.spacing;
  const io::ScanInfo& info = scan.info;
  // What explore would choose by itself (--up auto, --start auto).
  std::optional<pipeline::TourSuggestion> suggestion;
  // A scan the explorer cannot start in (a few points, a plane) still gets its description.
  std::string no_suggestion;
  if (args.suggest) {
    try {
      suggestion = pipeline::SuggestTour(scene);
    } catch (const InputError& e) {
      no_suggestion = e.message();
    }
  }
  if (args.json) {
    nlohmann::json j = pipeline::ScanJson(scan);
    if (suggestion) j["suggested"] = suggestion->Json();
    if (!no_suggestion.empty()) j["suggested"] = {{"error", no_suggestion}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  const Eigen::Vector3d ext = box.Extent();
  std::printf("file        %s\n", info.path.c_str());
  std::printf("format      %s\n", info.format.c_str());
  std::printf("points      %llu", static_cast<unsigned long long>(info.points));
  if (info.dropped > 0)
    std::printf(info.sub_scans.empty() ? " (%llu non-finite dropped)" : " (%llu invalid dropped)",
                static_cast<unsigned long long>(info.dropped));
  if (info.declared_points != 0 && info.declared_points != info.points + info.dropped) {
    std::printf(" (header declares %llu)", static_cast<unsigned long long>(info.declared_points));
  }
  std::printf("\nbbox min    %.6f %.6f %.6f\n", box.min.x(), box.min.y(), box.min.z());
  std::printf("bbox max    %.6f %.6f %.6f\n", box.max.x(), box.max.y(), box.max.z());
  std::printf("extent      %.4f x %.4f x %.4f\n", ext.x(), ext.y(), ext.z());
  if (info.has_color) {
    std::printf("colour      yes, %d-bit in the file (%s)\n", info.color_bits,
                ToString(info.color_source));
  } else {
    std::printf("colour      no (fallback: %s)\n", ToString(info.color_source));
  }
  std::printf("origin      %.3f %.3f %.3f\n", scan.origin.x(), scan.origin.y(), scan.origin.z());
  std::printf("spacing     %.6g median, %.6g p90 (nearest neighbour, %d samples)\n", spacing.median,
              spacing.p90, spacing.queries);
  for (std::size_t k = 0; k < info.sub_scans.size(); ++k) {
    // E57: one line per scan of the file, with its pose (world = R(q) p + t).
    const io::SubScanInfo& s = info.sub_scans[k];
    const auto& q = s.rotation_wxyz;
    const auto& t = s.translation;
    std::printf(
        "scan %-6zu '%s': %llu records, %s, pose q (w x y z) %.9g %.9g %.9g %.9g, "
        "t %.9g %.9g %.9g\n",
        k, s.name.c_str(), static_cast<unsigned long long>(s.records),
        s.selected ? (std::to_string(s.points) + " points read").c_str() : "not read", q[0], q[1],
        q[2], q[3], t[0], t[1], t[2]);
  }
  std::printf("load time   %.3f s\n", info.load_seconds);
  if (scan.octree) {
    const OctreeStats stats = scan.octree->Stats();
    std::printf("lod         %d levels, %zu nodes (%zu leaves), points per level", stats.levels,
                stats.nodes, stats.leaves);
    for (const std::size_t n : stats.points_per_level) std::printf(" %zu", n);
    std::printf(", nodes per level");
    for (const std::size_t n : stats.nodes_per_level) std::printf(" %zu", n);
    std::printf("\n");
    if (scan.copc) {
      const pipeline::OpenedScan::CopcHierarchy& h = *scan.copc;
      std::printf(
          "lod source  the file's own COPC hierarchy: %zu page%s, cube centre %.3f %.3f %.3f "
          "halfsize %.6g, root spacing %.6g\n",
          h.pages, h.pages == 1 ? "" : "s", h.center.x(), h.center.y(), h.center.z(), h.halfsize,
          h.root_spacing);
    } else {
      std::printf("lod source  autotour's octree, built from the points\n");
    }
    if (!scan.cache_path.empty()) {
      std::printf("lod cache   %s, %.1f MiB, %s\n", scan.cache_path.c_str(),
                  static_cast<double>(scan.cache_bytes) / (1 << 20), scan.cache_status.c_str());
    } else {
      std::printf("lod cache   none: %s\n", scan.cache_status.c_str());
    }
    if (scan.build_seconds > 0) std::printf("lod build   %.3f s\n", scan.build_seconds);
  } else {
    std::printf("lod         off (--no-lod)\n");
  }
  if (suggestion) {
    std::printf("up          auto: %s\n", suggestion->up.Describe().c_str());
    if (suggestion->start) {
      const Pose5& p = suggestion->start->pose;
      std::printf(
          "start       auto: %.3f,%.3f,%.3f,%.1f,%.1f (entropy %.3f bits, median of the "
          "candidates %.3f)\n",
          p.eye.x(), p.eye.y(), p.eye.z(), RadToDeg(p.pan), RadToDeg(p.tilt),
          suggestion->start->entropy, suggestion->start->entropy_median);
    } else {
      std::printf("start       auto: none (%s)\n", suggestion->why.c_str());
    }
  }
  if (!no_suggestion.empty()) std::printf("start       auto: none (%s)\n", no_suggestion.c_str());
  for (const auto& w : info.warnings) std::printf("warning     %s\n", w.c_str());
  return 0;
}

}  // namespace

void AddInfoCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<InfoCommandArgs>();
  CLI::App* cmd = app->add_subcommand("info",
                                      "Describe a scan: format, points, bounds, colour, spacing, "
                                      "level-of-detail octree, and the up "
                                      "axis and start explore would choose");
  AddScanOptions(cmd, &args->scan);
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->add_flag(
      "--no-suggest{false}", args->suggest,
      "Skip the up axis and the start that explore would choose by itself (lines up, start)");
  AddLodOptions(cmd, &args->scan);
  cmd->callback([args, runner] { *runner = [args] { return RunInfo(*args); }; });
}

}  // namespace autotour::app
