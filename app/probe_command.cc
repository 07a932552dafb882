// `autotour probe SCENE --pose X,Y,Z,PAN,TILT [--json]`: what the controller sees at one pose:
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
#include "autotour/render/splat_renderer.h"

namespace autotour::app {
namespace {

struct ProbeArgs {
  ScanArgs scan;
  CameraArgs camera;
  features::EntropyOptions entropy;
  features::ObstacleOptions obstacle;
  std::string spline = features::ToString(features::EntropyOptions{}.spline);
  std::string hessian = features::ToString(features::EntropyOptions{}.hessian);
  render::RenderOptions render;
  bool json = false;
};

template <typename Derived>
nlohmann::json Array(const Eigen::MatrixBase<Derived>& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

template <typename Derived>
nlohmann::json Rows(const Eigen::MatrixBase<Derived>& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) out.push_back(Array(m.row(r)));
  return out;
}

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
  const io::Scan scan = io::ReadScan(args.scan.path, args.scan.read);
  const CameraSetup cam = ResolveCamera(args.camera);
  features::EntropyOptions entropy_options = args.entropy;
  entropy_options.spline = ValueOrThrow(features::kSplineOrderNames, args.spline, "--spline");
  entropy_options.hessian = ValueOrThrow(features::kHessianTermsNames, args.hessian, "--hessian");
  std::string why;
  if (!entropy_options.Check(&why)) throw InputError(why, "entropy options");
  if (!args.obstacle.Check(&why)) throw InputError(why, "--radius/--voxel");
  // The view, rendered exactly as `autotour render` does (global median spacing).
  const SpacingEstimate spacing = EstimateSpacing(scan.cloud);
  const Rigid3 cam_from_world = CamFromWorld(cam.pose, cam.frame);
  render::SplatRenderer renderer(args.render);
  render::Frame frame;
  renderer.Render(scan.cloud, static_cast<float>(spacing.median), cam_from_world, cam.intrinsics,
                  &frame);
  // Entropy and its derivatives (features/entropy.h), 5 DOF through cJc (Eq. 21-22).
  features::EntropyEvaluator evaluator(entropy_options);
  features::EntropyResult e;
  const auto t0 = std::chrono::steady_clock::now();
  evaluator.Evaluate(frame, cam.intrinsics, CameraTwistFromQDot(cam.pose, cam.frame), &e);
  const double entropy_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // Obstacles (features/obstacle.h).
  const features::ObstacleField field(scan.cloud, args.obstacle);
  const features::ObstacleCost o = field.Evaluate(cam_from_world);
  spdlog::info(
      "rendered {} points, coverage {:.1f} %; entropy + derivatives in {:.2f} ms (first call)",
      scan.cloud.size(), 100.0 * frame.Coverage(), entropy_ms);
  if (args.json) {
    nlohmann::json j;
    j["entropy"] = e.entropy;
    j["grad6"] = Array(e.grad6);
    j["hess6"] = Rows(e.hess6);
    j["grad5"] = Array(e.grad5);
    j["hess5"] = Rows(e.hess5);
    j["obstacle_cost"] = o.cost;
    j["obstacle_grad6"] = Array(o.grad6);
    j["obstacles"] = o.points;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf(
      "pose            eye (%.4f, %.4f, %.4f), pan %.3f deg, tilt %.3f deg; %dx%d, fx %.2f\n",
      cam.pose.eye.x(), cam.pose.eye.y(), cam.pose.eye.z(), RadToDeg(cam.pose.pan),
      RadToDeg(cam.pose.tilt), cam.intrinsics.width, cam.intrinsics.height, cam.intrinsics.fx);
  std::printf("coverage        %.1f %% of the pixels show the scene\n", 100.0 * frame.Coverage());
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
  cmd->callback([args, runner] { *runner = [args] { return RunProbe(*args); }; });
}

}  // namespace autotour::app
