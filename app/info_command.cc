// `autotour info SCENE [--json]`: what the file holds (format, counts, bounds, colour, origin,
// spacing, load time).

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "autotour/cloud/spacing.h"

namespace autotour::app {
namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

int RunInfo(const InfoArgs& args) {
  const io::Scan scan = io::ReadScan(args.scan.path, args.scan.read);
  const BoundingBox box = ComputeBoundingBox(scan.cloud);
  const auto t0 = std::chrono::steady_clock::now();
  const SpacingEstimate spacing = EstimateSpacing(scan.cloud);
  const double spacing_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const io::ScanInfo& info = scan.info;
  if (args.json) {
    nlohmann::json j;
    j["path"] = info.path;
    j["format"] = info.format;
    j["points"] = info.points;
    j["declared_points"] = info.declared_points;
    j["dropped"] = info.dropped;
    j["bbox_min"] = Vec(box.min);
    j["bbox_max"] = Vec(box.max);
    j["has_color"] = info.has_color;
    j["color_bits"] = info.color_bits;
    j["color_source"] = ToString(info.color_source);
    j["origin"] = Vec(scan.cloud.origin);
    j["spacing"] = spacing.median;
    j["spacing_p90"] = spacing.p90;
    j["load_seconds"] = info.load_seconds;
    j["spacing_seconds"] = spacing_seconds;
    j["warnings"] = info.warnings;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  const Eigen::Vector3d ext = box.Extent();
  std::printf("file        %s\n", info.path.c_str());
  std::printf("format      %s\n", info.format.c_str());
  std::printf("points      %llu", static_cast<unsigned long long>(info.points));
  if (info.dropped > 0) std::printf(" (%llu non-finite dropped)", static_cast<unsigned long long>(info.dropped));
  if (info.declared_points != 0 && info.declared_points != info.points + info.dropped) {
    std::printf(" (header declares %llu)", static_cast<unsigned long long>(info.declared_points));
  }
  std::printf("\nbbox min    %.6f %.6f %.6f\n", box.min.x(), box.min.y(), box.min.z());
  std::printf("bbox max    %.6f %.6f %.6f\n", box.max.x(), box.max.y(), box.max.z());
  std::printf("extent      %.4f x %.4f x %.4f\n", ext.x(), ext.y(), ext.z());
  if (info.has_color) {
    std::printf("colour      yes, %d-bit in the file (%s)\n", info.color_bits, ToString(info.color_source));
  } else {
    std::printf("colour      no (fallback: %s)\n", ToString(info.color_source));
  }
  std::printf("origin      %.3f %.3f %.3f\n", scan.cloud.origin.x(), scan.cloud.origin.y(), scan.cloud.origin.z());
  std::printf("spacing     %.6g median, %.6g p90 (nearest neighbour, %d samples)\n", spacing.median,
              spacing.p90, spacing.queries);
  std::printf("load time   %.3f s\n", info.load_seconds);
  for (const auto& w : info.warnings) std::printf("warning     %s\n", w.c_str());
  return 0;
}

}  // namespace

void AddInfoCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* cmd = app->add_subcommand("info", "Describe a scan: format, points, bounds, colour, spacing");
  AddScanOptions(cmd, &args->scan);
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args, runner] { *runner = [args] { return RunInfo(*args); }; });
}

}  // namespace autotour::app
