// `autotour probe SCENE --pose X,Y,Z,PAN,TILT [--json]`: what the controller sees at one pose (the
// view rendered as the explorer renders it: through the LOD octree, or every point with --no-lod):
// the photometric entropy E (bits), the gradient and Hessian of -E in 6 DOF (twist [v, w], camera
// frame) and in 5 DOF (q = tx, ty, tz, pan, tilt; scene units and radians), the obstacle cost O,
// its gradient in 6 DOF and the number of scan points within the obstacle radius.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/enum_names.h"
#include "autotour/core/logging.h"
#include "autotour/features/entropy.h"
#include "autotour/features/obstacle.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::app {
namespace {

struct ProbeArgs {
  pipeline::ScanSource scan;
  CameraArgs camera;
  features::EntropyOptions entropy;
  features::ObstacleOptions obstacle;
  std::string spline = features::ToString(features::EntropyOptions{}.spline);
  std::string hessian = features::ToString(features::EntropyOptions{}.hessian);
  render::RenderOptions render;
  render::LodOptions lod;
  bool json = false;
};

template <typename Derived>
void PrintVector(const char* name, const Eigen::MatrixBase<Derived>& v) {
  std::printf("%-16s", name);
  for (Eigen::Index i = 0; i < v.size(); ++i) std::printf(" %12.6g", v(i));
  std::printf("\n");
}

template <typename Derived>
void PrintMatrix(const char* name, const Eigen::MatrixBase<Derived>& m) {
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    std::printf("%-16s", r == 0 ? name : "");
    for (Eigen::Index c = 0; c < m.cols(); ++c) std::printf(" %12.6g", m(r, c));
    std::printf("\n");
  }
}

int RunProbe(const ProbeArgs& args) {
  const CameraSetup cam = ResolveCamera(args.camera);
  // What the explorer's options would be: the view is rendered and evaluated as a tour does.
  control::ExplorerOptions options;
  options.entropy = args.entropy;
  options.entropy.spline = ValueOrThrow(features::kSplineOrderNames, args.spline, "--spline");
  options.entropy.hessian = ValueOrThrow(features::kHessianTermsNames, args.hessian, "--hessian");
  options.render = args.render;
  options.lod = args.lod;
  std::string why;
  if (!options.entropy.Check(&why)) throw InputError(why, "entropy options");
  if (!args.obstacle.Check(&why)) throw InputError(why, "--radius/--voxel");
  if (!args.lod.Check(&why)) throw InputError(why, "--point-budget");
  pipeline::LoadedScene scene = pipeline::LoadedScene::Open(args.scan);
  const pipeline::ProbeResult p =
      pipeline::Probe(scene, cam.Camera(), cam.pose, options, args.obstacle);
  const features::EntropyResult& e = p.entropy;
  const features::ObstacleCost& o = p.obstacle;
  const features::EntropyOptions& entropy_options = options.entropy;
  spdlog::info(
      "rendered {} of {} points ({}), coverage {:.1f} %; entropy + derivatives in {:.2f} ms (first "
      "call)",
      p.drawn, scene.scan().size(), scene.scan().octree ? "LOD" : "every point",
      100.0 * p.frame.Coverage(), p.entropy_ms);
  if (args.json) {
    std::printf("%s\n", pipeline::ProbeJson(p).dump(2).c_str());
    return 0;
  }
  std::printf(
      "pose            eye (%.4f, %.4f, %.4f), pan %.3f deg, tilt %.3f deg; %dx%d, fx %.2f\n",
      cam.pose.eye.x(), cam.pose.eye.y(), cam.pose.eye.z(), RadToDeg(cam.pose.pan),
      RadToDeg(cam.pose.tilt), cam.intrinsics.width, cam.intrinsics.height, cam.intrinsics.fx);
  std::printf("coverage        %.1f %% of the pixels show the scene\n", 100.0 * p.frame.Coverage());
  std::printf("entropy         %.6f bits (%d bins, %s spline, blur %.2g px, %lld pixels)\n",
              e.entropy, entropy_options.bins, features::ToString(entropy_options.spline),
              entropy_options.blur_sigma, static_cast<long long>(e.pixels));
  std::printf(
      "\nderivatives of -E; 6 DOF: twist [vx vy vz wx wy wz], camera frame; 5 DOF: q = "
      "[tx ty tz pan tilt] (scene units, radians); Hessian terms: %s\n",
      features::ToString(entropy_options.hessian));
  PrintVector("grad6", e.grad6);
  PrintMatrix("hess6", e.hess6);
  PrintVector("grad5", e.grad5);
  PrintMatrix("hess5", e.hess5);
  std::printf("\nobstacles       %lld points within %.3g (%lld voxels of %.3g), nearest %.4g\n",
              static_cast<long long>(o.points), args.obstacle.radius,
              static_cast<long long>(o.voxels), args.obstacle.voxel, o.nearest);
  std::printf("obstacle_cost   %.6g\n", o.cost);
  PrintVector("obstacle_grad6", o.grad6);
  return 0;
}

}  // namespace

void AddProbeCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ProbeArgs>();
  CLI::App* cmd = app->add_subcommand(
      "probe", "Entropy, its gradient and Hessian (6 and 5 DOF), obstacle cost at one pose");
  AddScanOptions(cmd, &args->scan);
  AddCameraOptions(cmd, &args->camera, /*pose_flag=*/"--pose");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->add_option("--bins", args->entropy.bins, "Histogram bins Nc (Eq. 2)")->capture_default_str();
  cmd->add_option("--spline", args->spline, "Histogram B-spline: quadratic or cubic")
      ->check(CLI::IsMember(NameList(features::kSplineOrderNames)))
      ->capture_default_str();
  cmd->add_option("--blur", args->entropy.blur_sigma, "Gaussian pre-blur sigma, pixels (0 = none)")
      ->capture_default_str();
  cmd->add_option("--hessian", args->hessian,
                  "Hessian terms: second-order-image, first-order-image or probability")
      ->check(CLI::IsMember(NameList(features::kHessianTermsNames)))
      ->capture_default_str();
  cmd->add_option("--radius", args->obstacle.radius, "Obstacle radius, scene units")
      ->capture_default_str();
  cmd->add_option("--voxel", args->obstacle.voxel,
                  "Obstacle voxel size, scene units (0 = every point)")
      ->capture_default_str();
  cmd->add_option("--threads", args->render.threads, "Render threads (0 = all)")
      ->capture_default_str();
  AddLodOptions(cmd, &args->scan, &args->lod);
  cmd->callback([args, runner] { *runner = [args] { return RunProbe(*args); }; });
}

}  // namespace autotour::app
