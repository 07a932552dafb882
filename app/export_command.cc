// `autotour export DIR --format F -o OUT`: a finished (or stopped) tour's camera path for other
// tools (pipeline/export_tour.h; conventions in docs/formats.md, "Exports").

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>

#include "app/commands.h"
#include "autotour/core/enum_names.h"
#include "autotour/pipeline/export_tour.h"

namespace autotour::app {
namespace {

struct ExportArgs {
  std::string dir, format = "colmap", out, size;
  std::size_t points = pipeline::ExportRequest{}.points;
  bool force = false;
};

int RunExport(const ExportArgs& args) {
  pipeline::ExportRequest request;
  request.format = *ValueOf(pipeline::kExportFormatNames, args.format);  // checked by CLI11
  request.out = args.out;
  request.force = args.force;
  request.points = args.points;
  if (!args.size.empty()) {
    const ImageSize size = ParseSize(args.size, "--size");
    request.width = size.width;
    request.height = size.height;
  }
  const bool terminal =
      ::isatty(STDERR_FILENO) == 1 && spdlog::default_logger()->should_log(spdlog::level::info);
  const auto t0 = std::chrono::steady_clock::now();
  request.on_image = [&](int done, int total) {
    if (terminal) {
      std::fprintf(stderr, "\rexport: rendering %d / %d images", done, total);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done % 100 == 0 || done == total) {
      spdlog::info("export: {} / {} images", done, total);
    }
  };
  const pipeline::ExportResult r = pipeline::ExportTour(args.dir, request);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("exported {} poses as {} ({} images, {} points) into {} in {:.1f} s", r.poses,
               args.format, r.images, r.points, r.out, s);
  return 0;
}

}  // namespace

void AddExportCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app->add_subcommand(
      "export",
      "Write a tour's camera path for other tools: a COLMAP model or a nerfstudio dataset (with "
      "the views rendered along the path), an Open3D camera trajectory, a Blender script, TUM or "
      "CSV");
  cmd->add_option("DIR", args->dir, "Tour directory (written by explore)")->required();
  cmd->add_option("--format", args->format,
                  "colmap (DIR images/ + sparse/0/*.txt), nerfstudio (images/ + transforms.json), "
                  "open3d (PinholeCameraTrajectory .json), blender (a .py script building the "
                  "camera and the "
                  "scan), tum or csv")
      ->check(CLI::IsMember(NameList(pipeline::kExportFormatNames)))
      ->capture_default_str();
  cmd->add_option("-o,--output", args->out,
                  "Output: a directory for colmap and nerfstudio (new or empty), else a file")
      ->required();
  cmd->add_option("--size", args->size,
                  "Image size WxH of the rendered views (default: the tour's camera size; the "
                  "same horizontal field of view)");
  cmd->add_option("--points", args->points,
                  "Scan points in COLMAP's points3D.txt and Blender's point mesh (the LOD's top "
                  "levels; 0: none)")
      ->capture_default_str();
  cmd->add_flag("--force", args->force, "Replace an existing output");
  cmd->callback([args, runner] { *runner = [args] { return RunExport(*args); }; });
}

}  // namespace autotour::app
