#pragma once

// The subcommands of the `autotour` CLI. Each one parses nothing itself: main.cc fills its
// arguments with CLI11, and the command calls one library function and prints the result.

#include <functional>
#include <string>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/io/read_scan.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/render/lod_traversal.h"

namespace CLI {
class App;
}

namespace autotour::app {

// What a parsed subcommand will run; returns the process exit code.
using Runner = std::function<int()>;

// Adds the positional SCENE and the read options (--drop-invalid, --strict, --scan) to a
// subcommand.
void AddScanOptions(CLI::App* cmd, pipeline::ScanSource* source);
// --no-lod and --cache; with `lod`, also --point-budget and --lod-spacing-px (explore takes those
// from its config: lod.point_budget, lod.min_spacing_px).
void AddLodOptions(CLI::App* cmd, pipeline::ScanSource* source, render::LodOptions* lod = nullptr);

// The camera flags (DESIGN.md): eye pose, up, image size, field of view or intrinsics.
struct CameraArgs {
  std::string pose;
  std::string pose_flag = "--pose";
  std::string up = "0,0,1";
  std::string size = "320x240";
  double fov_deg = 60.0;
  std::string intrinsics;
};
struct CameraSetup {
  Pose5 pose;
  CameraFrame frame;
  Intrinsics intrinsics;
  pipeline::Camera Camera() const { return {frame, intrinsics}; }
};
void AddCameraOptions(CLI::App* cmd, CameraArgs* args, const std::string& pose_flag);
// Parses and validates the camera flags; InputError names the flag.
CameraSetup ResolveCamera(const CameraArgs& args);

void AddInfoCommand(CLI::App* app, Runner* runner);
void AddRenderCommand(CLI::App* app, Runner* runner);
// `autotour probe`: entropy, its derivatives (6 and 5 DOF) and the obstacle cost at one pose.
void AddProbeCommand(CLI::App* app, Runner* runner);
// `explore`: the automatic tour, recorded into an output directory (app/explore_command.cc).
void AddExploreCommand(CLI::App* app, Runner* runner);
// `export`: a tour's camera path for other tools (app/export_command.cc).
void AddExportCommand(CLI::App* app, Runner* runner);

}  // namespace autotour::app
