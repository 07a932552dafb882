// `autotour render SCENE --pose X,Y,Z,PAN,TILT -o OUT.png [--depth OUT.pfm] ...`: one view,
// exactly as the explorer sees it.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>

#include "app/commands.h"
#include "autotour/camera/pose5.h"
#include "autotour/cloud/local_spacing.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/logging.h"
#include "autotour/io/image_io.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::app {
namespace {

struct RenderArgs {
  ScanArgs scan;
  CameraArgs camera;
  std::string output, depth_output, projection = "pinhole";
  render::RenderOptions render;
  bool local_spacing = false;
};

int RunRender(const RenderArgs& args) {
  io::Scan scan = io::ReadScan(args.scan.path, args.scan.read);
  const CameraSetup cam = ResolveCamera(args.camera);
  render::RenderOptions options = args.render;
  options.projection = args.projection == "equirect" ? render::Projection::kEquirectangular
                                                     : render::Projection::kPinhole;
  const SpacingEstimate spacing = EstimateSpacing(scan.cloud);
  if (args.local_spacing) AssignLocalSpacing(spacing.median, &scan.cloud);
  render::SplatRenderer renderer(options);
  render::Frame frame;
  const auto t0 = std::chrono::steady_clock::now();
  renderer.Render(scan.cloud, static_cast<float>(spacing.median), CamFromWorld(cam.pose, cam.frame),
                  cam.intrinsics, &frame);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  io::WritePng(args.output, frame.width, frame.height, 3, frame.rgb.data());
  if (!args.depth_output.empty()) {
    io::WritePfm(args.depth_output, frame.width, frame.height, frame.depth.data());
  }
  spdlog::info("rendered {} points in {:.1f} ms, coverage {:.1f} % -> {}", scan.cloud.size(), ms,
               100.0 * frame.Coverage(), args.output);
  return 0;
}

}  // namespace

void AddRenderCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app->add_subcommand("render", "Render one view of a scan to PNG (and depth to PFM)");
  AddScanOptions(cmd, &args->scan);
  AddCameraOptions(cmd, &args->camera, /*pose_flag=*/"--pose");
  cmd->add_option("-o,--output", args->output, "Output PNG")->required();
  cmd->add_option("--depth", args->depth_output, "Also write the depth (scene units, +inf on background) as PFM");
  cmd->add_option("--projection", args->projection, "pinhole or equirect (360 degrees around the eye)")
      ->check(CLI::IsMember({"pinhole", "equirect"}))
      ->capture_default_str();
  cmd->add_option("--splat-scale", args->render.splat_scale, "Splat side as a multiple of the point spacing")
      ->capture_default_str();
  cmd->add_option("--fill-levels", args->render.fill_levels, "Pull-push levels of hole filling (0 = off)")
      ->capture_default_str();
  cmd->add_flag("--local-spacing", args->local_spacing,
                "Splat size from a per-region density estimate instead of the global spacing "
                "(helps clouds whose density varies, e.g. overlapping aerial strips)");
  cmd->add_option("--far", args->render.far, "Ignore points farther than this range (scene units)");
  cmd->add_option("--threads", args->render.threads, "Threads (0 = all)")->capture_default_str();
  cmd->callback([args, runner] { *runner = [args] { return RunRender(*args); }; });
}

}  // namespace autotour::app
