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
#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/io/image_io.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::app {
namespace {

struct RenderArgs {
  pipeline::ScanSource scan;
  CameraArgs camera;
  std::string output, depth_output, projection = "pinhole";
  render::RenderOptions render;
  bool local_spacing = false;
  render::LodOptions lod;
};

int RunRender(const RenderArgs& args) {
  const CameraSetup cam = ResolveCamera(args.camera);
  render::RenderOptions options = args.render;
  options.projection = ValueOrThrow(render::kProjectionNames, args.projection, "--projection");
  pipeline::ScanSource source = args.scan;
  source.no_lod = source.no_lod || args.local_spacing;  // per-point spacing codes: every point
  std::string why;
  if (!args.lod.Check(&why)) throw InputError(why, "--point-budget");
  pipeline::OpenedScan scan = pipeline::OpenScan(source);
  if (args.local_spacing) AssignLocalSpacing(scan.spacing.median, &*scan.cloud);
  const Rigid3 cam_from_world = CamFromWorld(cam.pose, cam.frame);
  render::Frame frame;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t drawn =
      pipeline::RenderView(scan, cam_from_world, cam.intrinsics, options, args.lod, &frame);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  io::WritePng(args.output, frame.width, frame.height, 3, frame.rgb.data());
  if (!args.depth_output.empty()) {
    io::WritePfm(args.depth_output, frame.width, frame.height, frame.depth.data());
  }
  spdlog::info("rendered {} of {} points in {:.1f} ms ({}), coverage {:.1f} % -> {}", drawn,
               scan.size(), ms,
               scan.octree ? "LOD, cache " + scan.cache_status : std::string("every point"),
               100.0 * frame.Coverage(), args.output);
  return 0;
}

}  // namespace

void AddRenderCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd =
      app->add_subcommand("render", "Render one view of a scan to PNG (and depth to PFM)");
  AddScanOptions(cmd, &args->scan);
  AddCameraOptions(cmd, &args->camera, /*pose_flag=*/"--pose");
  cmd->add_option("-o,--output", args->output, "Output PNG")->required();
  cmd->add_option("--depth", args->depth_output,
                  "Also write the depth (scene units, +inf on background) as PFM");
  cmd->add_option("--projection", args->projection,
                  "pinhole or equirect (360 degrees around the eye)")
      ->check(CLI::IsMember(NameList(render::kProjectionNames)))
      ->capture_default_str();
  cmd->add_option("--splat-scale", args->render.splat_scale,
                  "Splat side as a multiple of the point spacing")
      ->capture_default_str();
  cmd->add_option("--fill-levels", args->render.fill_levels,
                  "Pull-push levels of hole filling (0 = off)")
      ->capture_default_str();
  cmd->add_flag(
      "--local-spacing", args->local_spacing,
      "Splat size from a per-region density estimate instead of the global spacing "
      "(helps clouds whose density varies, e.g. overlapping aerial strips); renders every "
      "point (implies --no-lod)");
  AddLodOptions(cmd, &args->scan, &args->lod);
  cmd->add_option("--far", args->render.far, "Ignore points farther than this range (scene units)");
  cmd->add_option("--threads", args->render.threads, "Threads (0 = all)")->capture_default_str();
  cmd->callback([args, runner] { *runner = [args] { return RunRender(*args); }; });
}

}  // namespace autotour::app
