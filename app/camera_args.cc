// The camera flags shared by render, probe and explore: --pose/--start, --up, --size, --fov,
// --intrinsics (DESIGN.md conventions).

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "autotour/core/error.h"

namespace autotour::app {

void AddCameraOptions(CLI::App* cmd, CameraArgs* args, const std::string& pose_flag) {
  args->pose_flag = pose_flag;
  cmd->add_option(pose_flag, args->pose, "Eye X,Y,Z (scene units) and PAN,TILT (degrees)")
      ->required();
  cmd->add_option("--up", args->up, "World up vector ux,uy,uz")->capture_default_str();
  cmd->add_option("--size", args->size, "Image size WxH")->capture_default_str();
  auto* fov = cmd->add_option("--fov", args->fov_deg, "Horizontal field of view, degrees")
                  ->capture_default_str();
  cmd->add_option("--intrinsics", args->intrinsics,
                  "Pinhole fx,fy,cx,cy in pixels (instead of --fov)")
      ->excludes(fov);
}

CameraSetup ResolveCamera(const CameraArgs& args) {
  CameraSetup setup;
  if (args.up == "auto") {
    throw InputError(
        "auto is for explore; render and probe take the up axis itself (`autotour info SCENE` "
        "prints the one explore would choose)",
        "--up");
  }
  setup.frame = ParseUp(args.up, "--up");
  setup.pose = ClampTilt(ParsePose(args.pose, args.pose_flag));
  const ImageSize size = ParseSize(args.size, "--size");
  if (!args.intrinsics.empty()) {
    setup.intrinsics = ParseIntrinsics(args.intrinsics, size, "--intrinsics");
  } else {
    if (!(args.fov_deg > 0 && args.fov_deg < 180))
      throw InputError("field of view must be in (0, 180) degrees", "--fov");
    setup.intrinsics = Intrinsics::FromFov(size.width, size.height, args.fov_deg);
  }
  std::string why;
  if (!setup.intrinsics.Check(&why)) throw InputError(why, "--intrinsics");
  return setup;
}

}  // namespace autotour::app
