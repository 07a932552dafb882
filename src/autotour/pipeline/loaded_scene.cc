#include "autotour/pipeline/loaded_scene.h"

#include <chrono>
#include <filesystem>
#include <optional>

#include "autotour/core/error.h"
#include "autotour/features/entropy.h"

namespace autotour::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

nlohmann::json Array(const auto& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

nlohmann::json Rows(const auto& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) out.push_back(Array(m.row(r)));
  return out;
}

}  // namespace

struct LoadedScene::State {
  OpenedScan scan;
  ScanSource source;
  SpacingOptions spacing;
  std::optional<features::ObstacleOptions> obstacle_options;
  std::unique_ptr<features::ObstacleField> obstacles;
  double obstacle_seconds = 0.0;
  std::optional<PointCloud> coarse;
};

LoadedScene LoadedScene::Open(const ScanSource& source, const SpacingOptions& spacing) {
  OpenedScan scan = OpenScan(source, spacing);
  if (scan.size() == 0) throw InputError("the scan has no points", source.path);
  return LoadedScene(std::move(scan), source, spacing);
}

LoadedScene::LoadedScene(OpenedScan scan, ScanSource source, const SpacingOptions& spacing)
    : s_(std::make_unique<State>()) {
  if (scan.size() == 0) throw InputError("the scan has no points", scan.info.path);
  s_->scan = std::move(scan);
  s_->source = std::move(source);
  s_->spacing = spacing;
}

LoadedScene::LoadedScene(LoadedScene&&) noexcept = default;
LoadedScene& LoadedScene::operator=(LoadedScene&&) noexcept = default;
LoadedScene::~LoadedScene() = default;

const OpenedScan& LoadedScene::scan() const { return s_->scan; }
const ScanSource& LoadedScene::source() const { return s_->source; }
const SpacingOptions& LoadedScene::spacing_options() const { return s_->spacing; }
double LoadedScene::obstacle_seconds() const { return s_->obstacle_seconds; }

const features::ObstacleField& LoadedScene::Obstacles(const features::ObstacleOptions& options) {
  const bool same = s_->obstacle_options && s_->obstacle_options->radius == options.radius &&
                    s_->obstacle_options->voxel == options.voxel;
  if (!s_->obstacles || !same) {
    std::string why;
    if (!options.Check(&why)) throw InputError(why, "obstacle options");
    const Clock::time_point t0 = Clock::now();
    const OpenedScan& scan = s_->scan;
    s_->obstacles = scan.octree ? std::make_unique<features::ObstacleField>(*scan.octree, options)
                                : std::make_unique<features::ObstacleField>(*scan.cloud, options);
    s_->obstacle_seconds = Since(t0);
    s_->obstacle_options = options;
  }
  return *s_->obstacles;
}

const PointCloud* LoadedScene::ReportCloud() {
  if (s_->scan.cloud) return &*s_->scan.cloud;
  if (!s_->coarse) s_->coarse = s_->scan.octree->CoarseCloud(2'000'000);
  return &*s_->coarse;
}

control::Scene LoadedScene::View(const Camera& camera, const features::ObstacleOptions& obstacles) {
  control::Scene scene;
  scene.cloud = s_->scan.cloud ? &*s_->scan.cloud : nullptr;
  scene.lod = s_->scan.octree ? &*s_->scan.octree : nullptr;
  scene.spacing = s_->scan.spacing.median;
  scene.obstacles = &Obstacles(obstacles);
  scene.frame = camera.frame;
  scene.intrinsics = camera.intrinsics;
  return scene;
}

nlohmann::json LoadedScene::Json() const {
  nlohmann::json j = ScanJson(s_->scan);
  std::int64_t bytes = -1;
  if (!s_->source.path.empty()) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(s_->source.path, ec);
    if (!ec) bytes = static_cast<std::int64_t>(n);
  }
  j["bytes"] = bytes;
  j["obstacle_index_seconds"] = s_->obstacle_seconds;
  return j;
}

std::size_t RenderView(const OpenedScan& scan, const Rigid3& cam_from_world,
                       const Intrinsics& intrinsics, const render::RenderOptions& render,
                       const render::LodOptions& lod, render::Frame* frame) {
  if (scan.octree) {
    render::LodRenderer renderer(render, lod);
    renderer.Render(*scan.octree, cam_from_world, intrinsics, frame);
    return renderer.selection().points;
  }
  render::SplatRenderer renderer(render);
  renderer.Render(*scan.cloud, static_cast<float>(scan.spacing.median), cam_from_world, intrinsics,
                  frame);
  return scan.cloud->size();
}

ProbeResult Probe(LoadedScene& scene, const Camera& camera, const Pose5& pose,
                  const control::ExplorerOptions& options,
                  const features::ObstacleOptions& obstacles) {
  std::string why;
  if (!options.entropy.Check(&why)) throw InputError(why, "entropy options");
  if (!obstacles.Check(&why)) throw InputError(why, "obstacle options");
  ProbeResult out;
  const Rigid3 cam_from_world = CamFromWorld(pose, camera.frame);
  out.drawn = RenderView(scene.scan(), cam_from_world, camera.intrinsics, options.render,
                         options.lod, &out.frame);
  // Entropy and its derivatives (features/entropy.h), 5 DOF through cJc (Eq. 21-22).
  features::EntropyEvaluator evaluator(options.entropy);
  const Clock::time_point t0 = Clock::now();
  evaluator.Evaluate(out.frame, camera.intrinsics, CameraTwistFromQDot(pose, camera.frame),
                     &out.entropy);
  out.entropy_ms = 1e3 * Since(t0);
  out.obstacle = scene.Obstacles(obstacles).Evaluate(cam_from_world);
  return out;
}

nlohmann::json ProbeJson(const ProbeResult& p) {
  nlohmann::json j;
  j["entropy"] = p.entropy.entropy;
  j["grad6"] = Array(p.entropy.grad6);
  j["hess6"] = Rows(p.entropy.hess6);
  j["grad5"] = Array(p.entropy.grad5);
  j["hess5"] = Rows(p.entropy.hess5);
  j["obstacle_cost"] = p.obstacle.cost;
  j["obstacle_grad6"] = Array(p.obstacle.grad6);
  j["obstacles"] = p.obstacle.points;
  j["coverage"] = p.frame.Coverage();
  return j;
}

}  // namespace autotour::pipeline
