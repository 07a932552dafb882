#include "autotour/pipeline/run_tour.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/features/coverage.h"
#include "autotour/tour/checkpoint.h"
#include "autotour/tour/output_dir.h"
#include "autotour/tour/recorder.h"
#include "autotour/tour/summary.h"
#include "autotour/tour/video.h"

namespace autotour::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d VecFromJson(const nlohmann::json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

void CheckFfmpeg(const tour::TourConfig& config) {
  if (config.recording.video && !tour::FindProgram("ffmpeg")) {
    throw InputError(
        "ffmpeg not found on PATH, needed for the video (install the Debian package ffmpeg: "
        "scripts/install_deps.sh)",
        "--video");
  }
}

// The checks of a request that need no scan.
void CheckRequest(const TourRequest& request) {
  std::string why;
  if (!request.config.Check(&why)) {
    throw InputError(why, request.config_file.empty() ? "explore options" : request.config_file);
  }
  if (!request.camera.intrinsics.Check(&why)) throw InputError(why, "camera intrinsics");
  if (request.out.empty()) throw InputError("no output directory given", "--out");
  tour::CheckOutputDir(request.out, request.force);
  CheckFfmpeg(request.config);
}

// The automatic start (control/auto_start.h), or InputError saying why there is none.
control::StartChoice ChooseStart(const control::Explorer& explorer,
                                 const control::AutoStartOptions& options) {
  const Clock::time_point t0 = Clock::now();
  const control::StartChoice c = explorer.ChooseStart(options);
  if (!c.found) {
    throw InputError(c.eyes == 0 ? fmt::format("no automatic start: none of {} eyes drawn in the "
                                               "scan's box is clear of every point by two "
                                               "safety distances and between a floor and a ceiling "
                                               "of the scan; give one with --start "
                                               "X,Y,Z,PAN,TILT (and check --up)",
                                               c.drawn)
                                 : fmt::format("no automatic start: from none of the {} free eyes "
                                               "does the scan cover 5 % of a view; give "
                                               "one with --start X,Y,Z,PAN,TILT (and check --up)",
                                               c.eyes),
                     "--start");
  }
  if (c.relaxed) {
    spdlog::warn(
        "start (auto): no view from the {} free eyes is 80 % covered by the scan; starting from "
        "the most "
        "covered one ({:.0f} %)",
        c.eyes, 100.0 * c.coverage);
  }
  spdlog::info(
      "start (auto): {:.4g},{:.4g},{:.4g},{:.1f},{:.1f}: entropy {:.3f} bits, the best of {} views "
      "from {} "
      "free eyes (median {:.3f}), {:.1f} s",
      c.pose.eye.x(), c.pose.eye.y(), c.pose.eye.z(), RadToDeg(c.pose.pan), RadToDeg(c.pose.tilt),
      c.entropy, c.views, c.eyes, c.entropy_median, Since(t0));
  return c;
}

// The loop from `state` with the recorder, then Finish.
control::ExplorerSummary RunLoop(control::Explorer& explorer, const control::ExplorerState& state,
                                 int planned_steps, tour::TourRecorder& recorder,
                                 const TourCallbacks& callbacks) {
  const control::StepObserver record = recorder.Observer();
  if (callbacks.on_loop_start) callbacks.on_loop_start(state.next_step, planned_steps);
  recorder.StartLoop();
  // The state before the first step of this run, so that a kill at any moment is resumable.
  recorder.SaveCheckpoint(state);
  const control::ExplorerSummary summary = explorer.Run(
      state,
      [&](const control::StepRecord& r, const render::Frame& frame) {
        record(r, frame);
        if (callbacks.on_step) callbacks.on_step(r, frame);
      },
      callbacks.stop, recorder.CheckpointObserver());
  if (callbacks.on_loop_end) callbacks.on_loop_end();
  recorder.Finish(summary);
  return summary;
}

tour::RunInfo MakeRunInfo(LoadedScene& scene, const tour::TourConfig& config,
                          const Camera& camera) {
  tour::RunInfo info;
  info.load_seconds = scene.scan().total_seconds + scene.obstacle_seconds();
  info.planned_steps = config.explorer.steps;
  info.flow_target = config.explorer.controller.flow_off ? 0.0 : config.explorer.controller.flow;
  info.cloud = config.recording.report ? scene.ReportCloud() : nullptr;
  info.frame = camera.frame;
  return info;
}

}  // namespace

std::string DefaultOutDir(const std::string& scan_path) {
  const std::string stem = std::filesystem::path(scan_path).stem().string();
  const std::string base = (stem.empty() ? std::string("scan") : stem) + ".tour";
  std::error_code ec;
  if (!std::filesystem::exists(base, ec)) return base;
  for (int k = 2;; ++k) {
    const std::string name = base + "-" + std::to_string(k);
    if (!std::filesystem::exists(name, ec)) return name;
  }
}

nlohmann::json RequestToJson(const TourRequest& request, const Pose5& start,
                             const std::optional<control::StartChoice>& c) {
  nlohmann::json options = tour::ConfigToJson(request.config);
  nlohmann::json auto_json = nullptr;
  if (c) {
    auto_json = {{"seed", request.auto_start.seed},
                 {"eyes", c->eyes},
                 {"drawn", c->drawn},
                 {"views", c->views},
                 {"entropy", c->entropy},
                 {"entropy_median", c->entropy_median},
                 {"coverage", c->coverage},
                 {"relaxed", c->relaxed}};
  }
  const Intrinsics& k = request.camera.intrinsics;
  options["camera"] = {{"start",
                        {{"eye", Vec(start.eye)},
                         {"pan_deg", RadToDeg(start.pan)},
                         {"tilt_deg", RadToDeg(start.tilt)},
                         {"auto", auto_json}}},
                       {"up", Vec(request.camera.frame.up)},
                       {"width", k.width},
                       {"height", k.height},
                       {"fx", k.fx},
                       {"fy", k.fy},
                       {"cx", k.cx},
                       {"cy", k.cy}};
  options["command"] = {
      {"scene", request.scan.path},
      {"out", request.out},
      {"config",
       request.config_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(request.config_file)},
      {"force", request.force},
      {"drop_invalid", request.scan.read.drop_invalid},
      {"strict", request.scan.read.strict},
      {"scan", request.scan.read.e57_scan},
      {"no_lod", request.scan.no_lod},
      {"cache", request.scan.cache_dir},
      {"copc_cache_mb", request.scan.copc_cache_mb}};
  return options;
}

TourRequest RequestFromJson(const nlohmann::json& options, const std::string& where) {
  TourRequest request;
  nlohmann::json tour_options = options;
  for (const char* key : {"camera", "command"}) tour_options.erase(key);
  tour::ApplyConfigJson(tour_options, &request.config, where);
  try {
    const nlohmann::json& c = options.at("camera");
    request.camera.frame = CameraFrame::FromUp(VecFromJson(c.at("up")));
    Intrinsics& k = request.camera.intrinsics;
    k.width = c.at("width").get<int>();
    k.height = c.at("height").get<int>();
    k.fx = c.at("fx").get<double>();
    k.fy = c.at("fy").get<double>();
    k.cx = c.at("cx").get<double>();
    k.cy = c.at("cy").get<double>();
    const nlohmann::json& s = c.at("start");
    request.start = Pose5{VecFromJson(s.at("eye")), DegToRad(s.at("pan_deg").get<double>()),
                          DegToRad(s.at("tilt_deg").get<double>())};
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("options.camera is incomplete: ") + e.what(), where);
  }
  std::string why;
  if (!request.camera.intrinsics.Check(&why)) throw InputError(why, where);
  try {
    const nlohmann::json& command = options.at("command");
    request.scan.path = command.at("scene").get<std::string>();
    request.scan.read.drop_invalid = command.at("drop_invalid").get<bool>();
    request.scan.read.strict = command.at("strict").get<bool>();
    request.scan.read.e57_scan = command.value("scan", -1);
    request.scan.no_lod = command.value("no_lod", false);
    request.scan.cache_dir = command.value("cache", std::string());
    request.scan.copc_cache_mb = command.value("copc_cache_mb", ScanSource{}.copc_cache_mb);
    request.out = command.value("out", std::string());
    request.force = command.value("force", false);
    if (command.contains("config") && command["config"].is_string()) {
      request.config_file = command["config"].get<std::string>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("options.command is incomplete: ") + e.what(), where);
  }
  return request;
}

namespace {
// RunTour after CheckRequest.
TourResult RunChecked(LoadedScene& scene, const TourRequest& request,
                      const TourCallbacks& callbacks);
}  // namespace

TourResult RunTour(const TourRequest& request, const TourCallbacks& callbacks) {
  // Refuse early, before loading a scan that may take minutes.
  CheckRequest(request);
  LoadedScene scene = LoadedScene::Open(request.scan, request.config.spacing);
  return RunChecked(scene, request, callbacks);
}

TourResult RunTour(LoadedScene& scene, const TourRequest& request, const TourCallbacks& callbacks) {
  CheckRequest(request);
  return RunChecked(scene, request, callbacks);
}

namespace {
TourResult RunChecked(LoadedScene& scene, const TourRequest& request,
                      const TourCallbacks& callbacks) {
  // The spacing estimate (splat size, LOD) was made when the scan was opened: a tour recorded with
  // other spacing options would not be the one its summary.json describes.
  const SpacingOptions& opened = scene.spacing_options();
  if (opened.queries != request.config.spacing.queries ||
      opened.seed != request.config.spacing.seed) {
    throw InputError(
        fmt::format(
            "the scan was opened with spacing.queries {} and spacing.seed {}, the tour asks for {} "
            "and {}: open it again with the tour's spacing options",
            opened.queries, opened.seed, request.config.spacing.queries,
            request.config.spacing.seed),
        "spacing options");
  }
  const tour::TourConfig& config = request.config;
  TourResult result;
  // --up auto: the frame chosen once the scan is loaded, recorded as an explicit up.
  Camera camera = request.camera;
  if (request.auto_up) {
    result.up_choice = ChooseUp(scene.scan(), request.up_options);
    camera.frame = CameraFrame::FromUp(result.up_choice->up);
    spdlog::info("{}", result.up_choice->Describe());
    if (result.up_choice->method == "default") {
      spdlog::warn("the up axis could not be estimated (too few planar surfaces): +Z; give --up");
    } else if (result.up_choice->estimate.margin < kUncertainUpMargin) {
      spdlog::warn(
          "the up axis is uncertain: another family of planes scores within {:.0f} % (a closed "
          "room turned in its file?); check the first frames, or give --up",
          100.0 * (result.up_choice->estimate.margin - 1.0));
    }
  }
  control::Explorer explorer(scene.View(camera, config.obstacles), config.explorer);
  result.out = request.out;
  result.planned_steps = config.explorer.steps;
  if (request.start) {
    result.start = ClampTilt(*request.start);
  } else {
    result.start_choice = ChooseStart(explorer, request.auto_start);
    result.start = result.start_choice->pose;
  }
  const BoundingBox& box = scene.scan().box;
  const Eigen::Vector3d& eye = result.start.eye;
  if (((eye - box.min).array() < 0).any() || ((box.max - eye).array() < 0).any()) {
    spdlog::warn(
        "the start eye ({}, {}, {}) is outside the scan's bounding box ({}, {}, {}) - ({}, {}, "
        "{}); the eye may come "
        "in but never goes farther out of the box grown by box_margin",
        eye.x(), eye.y(), eye.z(), box.min.x(), box.min.y(), box.min.z(), box.max.x(), box.max.y(),
        box.max.z());
  }
  tour::RunInfo info = MakeRunInfo(scene, config, camera);
  // The scan and its cache directory by absolute paths, so that `--resume DIR` finds them from any
  // working directory.
  TourRequest recorded = request;
  recorded.camera = camera;
  for (std::string* path : {&recorded.scan.path, &recorded.scan.cache_dir}) {
    if (!path->empty()) *path = std::filesystem::absolute(*path).lexically_normal().string();
  }
  info.options = RequestToJson(recorded, result.start, result.start_choice);
  if (result.up_choice) info.options["camera"]["up_auto"] = result.up_choice->Json();
  info.scene = scene.Json();
  info.scene["surface_voxels"] = {{"count", explorer.surface().size()},
                                  {"voxel", explorer.surface().voxel()},
                                  {"reach", explorer.surface().reach()},
                                  {"pan_at_start", explorer.PanCoverage(result.start)}};
  spdlog::info("loaded {} points in {:.2f} s (spacing {:.4g}); exploring {} steps into {}",
               scene.scan().size(), info.load_seconds, scene.scan().spacing.median,
               config.explorer.steps, request.out);
  if (config.explorer.steps == 0) spdlog::info("--steps 0: the outputs hold no step");
  tour::TourRecorder recorder(request.out, request.force, config.recording, std::move(info));
  result.summary = RunLoop(explorer, explorer.InitialState(result.start), config.explorer.steps,
                           recorder, callbacks);
  return result;
}

}  // namespace

TourResult ResumeTour(const std::string& dir, const ResumeOverrides& overrides,
                      const TourCallbacks& callbacks) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw InputError("no such tour directory", dir);
  const std::string summary_path = (std::filesystem::path(dir) / tour::kSummaryFile).string();
  const std::string state_path = (std::filesystem::path(dir) / tour::kStateFile).string();
  const nlohmann::json previous = tour::ReadSummary(summary_path);
  if (previous.value("finished", false) && !previous.value("interrupted", true)) {
    throw InputError(
        "the tour finished (termination: " + previous.value("termination", std::string("?")) +
            "); there is nothing to resume",
        dir);
  }
  const tour::Checkpoint checkpoint = tour::ReadCheckpoint(state_path);
  const nlohmann::json& options = previous["options"];
  if (tour::OptionsHash(options) != checkpoint.options_hash) {
    throw InputError("summary.json and state.json do not belong to the same tour (options differ)",
                     dir);
  }
  // The options as the tour resolved them.
  TourRequest request = RequestFromJson(options, summary_path);
  if (overrides.threads) request.config.explorer.threads = *overrides.threads;
  std::string why;
  if (!request.config.Check(&why)) throw InputError(why, summary_path);
  if (request.scan.path.empty()) {
    throw InputError(
        "the tour's scan was not read from a file (points given in memory): it cannot be resumed",
        dir);
  }
  // Refuse a changed scan before loading it, when its size tells, and after, by its points.
  const nlohmann::json& id = checkpoint.scene;
  if (id.contains("bytes")) {
    const auto bytes = std::filesystem::file_size(request.scan.path, ec);
    if (ec || id["bytes"].get<std::int64_t>() != static_cast<std::int64_t>(bytes)) {
      throw InputError("the scan is not the one the tour started on (its size changed)",
                       request.scan.path);
    }
  }
  CheckFfmpeg(request.config);
  LoadedScene scene = LoadedScene::Open(request.scan, request.config.spacing);
  const tour::TourConfig& config = request.config;
  control::Explorer explorer(scene.View(request.camera, config.obstacles), config.explorer);
  const nlohmann::json scene_json = scene.Json();
  for (const char* key : {"points", "bbox_min", "bbox_max"}) {
    if (id.contains(key) && id[key] != scene_json[key]) {
      throw InputError(
          std::string("the scan is not the one the tour started on (") + key + " differ)",
          request.scan.path);
    }
  }
  // The loop had ended (its termination is final) and the run was stopped while it wrote the
  // video or the report.
  const bool ended = !previous.value("interrupted", true) && !previous.value("finished", false);
  if (!ended && checkpoint.explorer.next_step >= config.explorer.steps) {
    spdlog::info("resume: the checkpoint is at the last step; finishing the outputs");
  }
  tour::RunInfo info = MakeRunInfo(scene, config, request.camera);
  info.options = options;
  info.scene = previous["scene"];
  tour::ResumeInput resume;
  resume.checkpoint = checkpoint;
  resume.previous_summary = previous;
  resume.render = [&explorer](const Rigid3& cam_from_world, render::Frame* frame) {
    explorer.RenderView(cam_from_world, frame);
  };
  spdlog::info("resuming the tour in {} at step {} of {} (session {})", dir,
               checkpoint.explorer.next_step, config.explorer.steps, checkpoint.sessions + 1);
  tour::TourRecorder recorder(dir, resume, config.recording, std::move(info));
  TourResult result;
  result.out = dir;
  result.start = *request.start;
  result.first_step = checkpoint.explorer.next_step;
  result.planned_steps = config.explorer.steps;
  result.resumed = true;
  if (ended) {
    // Write the video and the report again without stepping (the same tour, complete outputs).
    spdlog::info("resume: the tour had ended ({}); finishing its outputs",
                 previous.value("termination", std::string("?")));
    control::ExplorerSummary& summary = result.summary;
    summary.steps = previous.value("steps", checkpoint.explorer.next_step);
    // The loop's own reason, as it wrote it (one of the explorer's names: a summary that says
    // anything else was not written by this tool).
    summary.termination = ValueOrThrow(control::kTerminationNames,
                                       previous.value("termination", std::string("steps")),
                                       summary_path + ": termination");
    summary.phase_switches = previous.value("phase_switches", 0);
    summary.landmarks = checkpoint.explorer.landmarks_total;
    summary.goals = checkpoint.explorer.goals;
    summary.goals_reached = checkpoint.explorer.goals_reached;
    features::CoverageMap coverage(&explorer.surface());
    if (coverage.FromHex(checkpoint.explorer.coverage_bits)) {
      control::SummariseCoverage(coverage, checkpoint.explorer.start_eye, &summary);
    }
    recorder.StartLoop();
    recorder.Finish(summary);
    result.outputs_only = true;
    result.first_step = summary.steps;
    return result;
  }
  result.summary =
      RunLoop(explorer, checkpoint.explorer, config.explorer.steps, recorder, callbacks);
  return result;
}

}  // namespace autotour::pipeline
