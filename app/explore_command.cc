// `autotour explore SCENE [--start X,Y,Z,PAN,TILT|auto] [--steps N] [--out DIR] [...]`: the
// automatic tour (control/explorer.h) from a given or an automatic start (control/auto_start.h),
// recorded into DIR (default <scene name>.tour) by the tour recorder (tour/recorder.h,
// docs/outputs.md).
//
// Options come from three places, later ones overriding earlier ones: the defaults, the JSON file
// of --config, then the flags. --print-config prints every option (resolved value, default, unit)
// as commented JSON, a valid --config file, and exits 0.
//
// Ctrl-C (SIGINT) or SIGTERM stops the tour cleanly after the current step: everything written
// stays valid, summary.json says "interrupted": true, and the exit code is 128 + the signal
// (130 for SIGINT, 143 for SIGTERM, the shell's convention), so that a script can tell an
// interrupted tour from a finished one (exit 0). A second signal kills the process at once (the
// files are still valid, summary.json then says "running").
//
// `explore --resume DIR` continues a stopped tour (Ctrl-C, SIGTERM or a kill) with the options
// recorded in DIR/summary.json, from the checkpoint DIR/state.json that the recorder writes after
// every step; the result is the uninterrupted tour, byte for byte (docs/outputs.md).

#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "app/lod_scan.h"
#include "autotour/cloud/spacing.h"
#include "autotour/control/explorer.h"
#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/features/obstacle.h"
#include "autotour/tour/checkpoint.h"
#include "autotour/tour/config.h"
#include "autotour/tour/output_dir.h"
#include "autotour/tour/recorder.h"
#include "autotour/tour/video.h"

namespace autotour::app {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct ExploreArgs {
  ScanArgs scan;
  CameraArgs camera;
  int steps = 0;
  std::string out;
  std::string mode;  // max|min|alternate
  std::string style;  // fly|walk
  std::string flow;  // C or "off"
  bool frames = false, video = false, report = false;
  bool no_video = false, no_report = false;
  std::string config_file;
  bool print_config = false;
  std::uint64_t seed = 1;
  int threads = 0;
  double fps = 25.0;
  bool force = false;
  std::string resume;           // --resume DIR
  const CLI::App* cmd = nullptr;  // the subcommand (which flags were given)
  LodArgs lod;
  // Which optional flags were given (they override the config file).
  const CLI::Option *steps_flag = nullptr, *mode_flag = nullptr, *flow_flag = nullptr,
                    *seed_flag = nullptr, *threads_flag = nullptr, *fps_flag = nullptr, *style_flag = nullptr;
};

// The signal that stopped the tour (0 = none) and the flag Explorer::Run polls.
std::atomic<bool> g_stop{false};
volatile sig_atomic_t g_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free, "the stop flag is set from a signal handler");

extern "C" void OnStopSignal(int signal_number) {
  g_signal = signal_number;
  g_stop.store(true);
}

// Installs OnStopSignal for SIGINT and SIGTERM for its lifetime. SA_RESETHAND: a second signal
// takes the default action (terminate) for a user who does not want to wait for the step.
class StopSignals {
 public:
  StopSignals() {
    g_stop.store(false);
    g_signal = 0;
    struct sigaction action {};
    action.sa_handler = OnStopSignal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {
  }, old_term_{};
};

// The progress of the tour on stderr: a bar updated in place on a terminal (at most 10 times a
// second), plain log lines every 50 steps otherwise; nothing with --quiet.
class Progress {
 public:
  Progress(int planned, bool enabled)
      : planned_(std::max(planned, 1)),
        enabled_(enabled),
        terminal_(enabled && ::isatty(STDERR_FILENO) == 1),
        start_(Clock::now()) {}

  void Update(const control::StepRecord& r) {
    ++steps_;
    if (!enabled_) return;
    const double seconds = Since(start_);
    const double rate = seconds > 0 ? steps_ / seconds : 0.0;
    if (terminal_) {
      if (steps_ < planned_ && Since(last_draw_) < 0.1) return;
      last_draw_ = Clock::now();
      constexpr int kWidth = 28;
      const int filled = std::clamp(kWidth * steps_ / planned_, 0, kWidth);
      const double eta = rate > 0 ? (planned_ - steps_) / rate : 0.0;
      std::fprintf(stderr, "\r[%s%s] %d/%d  %.1f steps/s  %s  E %.3f bits  ETA %.0f s\x1b[K",
                   std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(),
                   steps_, planned_, rate, control::ToString(r.phase), r.entropy, eta);
      std::fflush(stderr);
      drawn_ = true;
    } else if (steps_ % 50 == 0) {
      spdlog::info("step {}/{}: {:.1f} steps/s, phase {}, entropy {:.3f} bits, obstacles {}",
                   steps_, planned_, rate, control::ToString(r.phase), r.entropy, r.obstacles);
    }
  }

  // Ends the bar's line.
  void Done() {
    if (drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  int planned_, steps_ = 0;
  bool enabled_, terminal_, drawn_ = false;
  Clock::time_point start_, last_draw_{};
};

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Without --out: `<scan name>.tour` in the current directory, or `<scan name>.tour-2`, -3, ...
// when that exists (never a directory that is there already).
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

// defaults -> --config file -> flags. Sets *steps_given when --steps or the file gave steps.
tour::TourConfig ResolveConfig(const ExploreArgs& args, bool* steps_given) {
  tour::TourConfig config;
  *steps_given = false;
  bool file_sets_video = false, file_sets_report = false;
  if (!args.config_file.empty()) {
    const nlohmann::json j = tour::ReadConfigJson(args.config_file);
    tour::ApplyConfigJson(j, &config, args.config_file);
    *steps_given = j.contains("steps");
    const auto sets = [&j](const char* key) {
      return j.contains(std::string("tour.") + key) ||
             (j.contains("tour") && j["tour"].is_object() && j["tour"].contains(key));
    };
    file_sets_video = sets("video");
    file_sets_report = sets("report");
  }
  if (args.steps_flag->count() > 0) {
    config.explorer.steps = args.steps;
    *steps_given = true;
  }
  if (args.mode_flag->count() > 0) {
    config.explorer.mode = ValueOrThrow(control::kModeNames, args.mode, "--mode");
  }
  if (args.style_flag->count() > 0) {
    config.explorer.style = ValueOrThrow(control::kStyleNames, args.style, "--style");
  }
  if (args.flow_flag->count() > 0) {
    if (args.flow == "off") {
      config.explorer.controller.flow_off = true;
    } else {
      double c = 0.0;
      std::size_t used = 0;
      try {
        c = std::stod(args.flow, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != args.flow.size() || !(std::isfinite(c) && c > 0.0)) {
        throw InputError(
            "--flow takes a positive number of pixels per step or 'off', not '" + args.flow + "'",
            "--flow");
      }
      config.explorer.controller.flow = c;
      config.explorer.controller.flow_off = false;
    }
  }
  if (args.seed_flag->count() > 0) config.spacing.seed = args.seed;
  if (args.threads_flag->count() > 0) config.explorer.threads = args.threads;
  if (args.fps_flag->count() > 0) config.recording.fps = args.fps;
  // Flags only switch outputs on (a config file may switch them on too).
  config.recording.frames = config.recording.frames || args.frames;
  config.recording.video = config.recording.video || args.video;
  config.recording.report = config.recording.report || args.report;
  // In an interactive terminal a tour also writes its video and its report, unless --no-video,
  // --no-report or the config file says otherwise (scripts and pipes get only what they ask for).
  if (isatty(STDIN_FILENO) && isatty(STDERR_FILENO) && !args.print_config) {
    if (!args.no_video && !file_sets_video && !config.recording.video) {
      if (tour::FindProgram("ffmpeg")) {
        config.recording.video = true;
      } else {
        spdlog::warn("no ffmpeg on PATH: no video (scripts/install_deps.sh installs it; --no-video silences this)");
      }
    }
    if (!args.no_report && !file_sets_report) config.recording.report = true;
  }
  if (args.no_video) config.recording.video = false;
  if (args.no_report) config.recording.report = false;
  std::string why;
  if (!config.Check(&why)) {
    throw InputError(why, args.config_file.empty() ? "explore options" : args.config_file);
  }
  return config;
}

// The scan (its LOD octree, or every point with --no-lod) and what the loop needs of it, with the
// loading times (load_seconds).
struct LoadedScene {
  OpenedScan scan;
  std::unique_ptr<features::ObstacleField> obstacles;
  std::optional<PointCloud> coarse;  // the report's density map when the scan is an octree
  double obstacle_seconds = 0, load_seconds = 0;
};

LoadedScene LoadScene(const ScanArgs& scan_args, const LodArgs& lod, const tour::TourConfig& config) {
  LoadedScene s;
  const Clock::time_point load_start = Clock::now();
  s.scan = OpenScan(scan_args, lod, config.spacing);
  if (s.scan.size() == 0) throw InputError("the scan has no points", scan_args.path);
  const Clock::time_point t0 = Clock::now();
  s.obstacles = s.scan.octree ? std::make_unique<features::ObstacleField>(*s.scan.octree, config.obstacles)
                              : std::make_unique<features::ObstacleField>(*s.scan.cloud, config.obstacles);
  s.obstacle_seconds = Since(t0);
  s.load_seconds = Since(load_start);
  // The report's density map: the whole scan, or the octree's top levels (2 M points at most).
  if (config.recording.report && s.scan.octree) s.coarse = s.scan.octree->CoarseCloud(2'000'000);
  return s;
}

const PointCloud* ReportCloud(const LoadedScene& s) {
  return s.scan.cloud ? &*s.scan.cloud : s.coarse ? &*s.coarse : nullptr;
}

// Size of the scene file in bytes (part of the tour's identity for --resume), -1 if unknown.
std::int64_t FileBytes(const std::string& path) {
  std::error_code ec;
  const auto n = std::filesystem::file_size(path, ec);
  return ec ? -1 : static_cast<std::int64_t>(n);
}

nlohmann::json SceneJson(const LoadedScene& s, const std::string& path) {
  const OpenedScan& scan = s.scan;
  const io::ScanInfo& i = scan.info;
  return {{"path", i.path},
          {"bytes", FileBytes(path)},
          {"format", i.format},
          {"points", i.points},
          {"dropped", i.dropped},
          {"bbox_min", Vec(scan.box.min)},
          {"bbox_max", Vec(scan.box.max)},
          {"origin", Vec(scan.origin)},
          {"spacing", scan.spacing.median},
          {"spacing_p90", scan.spacing.p90},
          {"has_color", i.has_color},
          {"color_source", ToString(i.color_source)},
          {"read_seconds", scan.read_seconds},
          {"spacing_seconds", scan.spacing_seconds},
          {"obstacle_index_seconds", s.obstacle_seconds},
          {"lod", scan.octree ? nlohmann::json{{"nodes", scan.octree->nodes().size()},
                                               {"levels", scan.octree->Stats().levels},
                                               {"cache", scan.cache_path},
                                               {"cache_bytes", scan.cache_bytes},
                                               {"cache_status", scan.cache_status},
                                               {"build_seconds", scan.build_seconds}}
                              : nlohmann::json(nullptr)},
          {"warnings", i.warnings}};
}

control::Scene MakeScene(const LoadedScene& s, const CameraSetup& camera) {
  control::Scene scene;
  scene.cloud = s.scan.cloud ? &*s.scan.cloud : nullptr;
  scene.lod = s.scan.octree ? &*s.scan.octree : nullptr;
  scene.spacing = s.scan.spacing.median;
  scene.obstacles = s.obstacles.get();
  scene.frame = camera.frame;
  scene.intrinsics = camera.intrinsics;
  return scene;
}

// Runs the loop from `state` under the stop signals, then finishes the recorder; returns the exit
// code (0 finished, 128 + signal when stopped by SIGINT/SIGTERM).
int RunLoop(control::Explorer& explorer, const control::ExplorerState& state,
            tour::TourRecorder& recorder, int planned, const std::string& out) {
  Progress progress(planned - state.next_step,
                    spdlog::default_logger()->should_log(spdlog::level::info));
  const control::StepObserver record = recorder.Observer();
  control::ExplorerSummary summary;
  {
    const StopSignals signals;
    recorder.StartLoop();
    // The state before the first step of this run, so that a kill at any moment is resumable.
    recorder.SaveCheckpoint(state);
    summary = explorer.Run(
        state,
        [&](const control::StepRecord& r, const render::Frame& frame) {
          record(r, frame);
          progress.Update(r);
        },
        &g_stop, recorder.CheckpointObserver());
    progress.Done();
  }
  const int stop_signal = g_signal;
  if (stop_signal != 0 && !summary.interrupted) {
    // The signal came after the explorer's last poll: the tour did finish.
    spdlog::debug("signal {} arrived after the last step", stop_signal);
  }
  const int done_here = summary.steps - state.next_step;
  recorder.Finish(summary);
  const double rate = summary.control_seconds > 0 ? done_here / summary.control_seconds : 0.0;
  spdlog::info("{} steps in {:.1f} s ({:.1f} steps/s), termination: {}{}; outputs in {}",
               done_here, summary.control_seconds, rate, control::ToString(summary.termination),
               summary.interrupted ? " (interrupted)" : "", out);
  if (summary.interrupted) {
    spdlog::info("continue it with: autotour explore --resume {}", out);
    return 128 + (stop_signal != 0 ? stop_signal : SIGINT);
  }
  return 0;
}

// `explore --resume DIR`: continues the stopped tour in DIR with its own options.
int RunResume(const ExploreArgs& args) {
  const std::string& dir = args.resume;
  // The options are the stopped tour's: any other tour flag is refused rather than ignored.
  for (const CLI::Option* o : args.cmd->get_options()) {
    const std::string name = o->get_name();
    if (o->count() == 0 || name == "--resume" || name == "--threads" || name == "--help") continue;
    throw InputError(name + " cannot be combined with --resume (the tour continues with the "
                            "options it was started with; only --threads may be given)",
                     name);
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw InputError("no such tour directory", dir);
  const std::string summary_path = (std::filesystem::path(dir) / tour::kSummaryFile).string();
  const std::string state_path = (std::filesystem::path(dir) / tour::kStateFile).string();
  const nlohmann::json previous = tour::ReadSummary(summary_path);
  if (previous.value("finished", false) && !previous.value("interrupted", true)) {
    throw InputError("the tour finished (termination: " +
                         previous.value("termination", std::string("?")) +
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
  tour::TourConfig config;
  nlohmann::json tour_options = options;
  for (const char* key : {"camera", "command"}) tour_options.erase(key);
  tour::ApplyConfigJson(tour_options, &config, summary_path);
  if (args.threads_flag->count() > 0) config.explorer.threads = args.threads;
  std::string why;
  if (!config.Check(&why)) throw InputError(why, summary_path);
  CameraSetup camera;
  try {
    const nlohmann::json& c = options.at("camera");
    camera.frame = CameraFrame::FromUp(
        {c.at("up")[0].get<double>(), c.at("up")[1].get<double>(), c.at("up")[2].get<double>()});
    camera.intrinsics.width = c.at("width").get<int>();
    camera.intrinsics.height = c.at("height").get<int>();
    camera.intrinsics.fx = c.at("fx").get<double>();
    camera.intrinsics.fy = c.at("fy").get<double>();
    camera.intrinsics.cx = c.at("cx").get<double>();
    camera.intrinsics.cy = c.at("cy").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("options.camera is incomplete: ") + e.what(), summary_path);
  }
  if (!camera.intrinsics.Check(&why)) throw InputError(why, summary_path);
  ScanArgs scan_args;
  LodArgs lod;
  try {
    const nlohmann::json& command = options.at("command");
    scan_args.path = command.at("scene").get<std::string>();
    scan_args.read.drop_invalid = command.at("drop_invalid").get<bool>();
    scan_args.read.strict = command.at("strict").get<bool>();
    lod.no_lod = command.value("no_lod", false);
    lod.cache_dir = command.value("cache", std::string());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("options.command is incomplete: ") + e.what(), summary_path);
  }
  // Refuse a changed scan before loading it, when its size tells, and after, by its points.
  const nlohmann::json& id = checkpoint.scene;
  if (id.contains("bytes") && id["bytes"].get<std::int64_t>() != FileBytes(scan_args.path)) {
    throw InputError("the scan is not the one the tour started on (its size changed)",
                     scan_args.path);
  }
  if (config.recording.video && !tour::FindProgram("ffmpeg")) {
    throw InputError("ffmpeg not found on PATH, needed for the video", "--video");
  }
  LoadedScene loaded = LoadScene(scan_args, lod, config);
  const nlohmann::json scene_json = SceneJson(loaded, scan_args.path);
  for (const char* key : {"points", "bbox_min", "bbox_max"}) {
    if (id.contains(key) && id[key] != scene_json[key]) {
      throw InputError(std::string("the scan is not the one the tour started on (") + key +
                           " differ)",
                       scan_args.path);
    }
  }
  // The loop had ended (its termination is final) and the run was stopped while it wrote the
  // video or the report.
  const bool ended = !previous.value("interrupted", true) && !previous.value("finished", false);
  if (!ended && checkpoint.explorer.next_step >= config.explorer.steps) {
    spdlog::info("resume: the checkpoint is at the last step; finishing the outputs");
  }
  control::Explorer explorer(MakeScene(loaded, camera), config.explorer);
  tour::RunInfo info;
  info.options = options;
  info.scene = previous["scene"];
  info.load_seconds = loaded.load_seconds;
  info.planned_steps = config.explorer.steps;
  info.flow_target = config.explorer.controller.flow_off ? 0.0 : config.explorer.controller.flow;
  info.cloud = ReportCloud(loaded);
  info.frame = camera.frame;
  tour::ResumeInput resume;
  resume.checkpoint = checkpoint;
  resume.previous_summary = previous;
  resume.render = [&explorer](const Rigid3& cam_from_world, render::Frame* frame) {
    explorer.RenderView(cam_from_world, frame);
  };
  spdlog::info("resuming the tour in {} at step {} of {} (session {})", dir,
               checkpoint.explorer.next_step, config.explorer.steps, checkpoint.sessions + 1);
  tour::TourRecorder recorder(dir, resume, config.recording, std::move(info));
  if (ended) {
    // Write the video and the report again without stepping (the same tour, complete outputs).
    spdlog::info("resume: the tour had ended ({}); finishing its outputs",
                 previous.value("termination", std::string("?")));
    control::ExplorerSummary summary;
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
    return 0;
  }
  return RunLoop(explorer, checkpoint.explorer, recorder, config.explorer.steps, dir);
}

int RunExplore(const ExploreArgs& args) {
  if (!args.resume.empty()) return RunResume(args);
  bool steps_given = false;
  const tour::TourConfig config = ResolveConfig(args, &steps_given);
  if (args.print_config) {
    std::fputs(tour::FormatConfigWithComments(config).c_str(), stdout);
    return 0;
  }
  // What --print-config does not need but a tour does (CLI11 cannot say "required unless").
  if (args.scan.path.empty()) throw InputError("the scene file argument is missing", "SCENE");
  // --start auto (the default): chosen once the scan is loaded.
  const bool auto_start = args.camera.pose.empty() || args.camera.pose == "auto";
  CameraArgs camera_args = args.camera;
  if (auto_start) camera_args.pose = "0,0,0,0,0";
  CameraSetup camera = ResolveCamera(camera_args);
  const std::string out = args.out.empty() ? DefaultOutDir(args.scan.path) : args.out;
  if (args.out.empty()) spdlog::info("no --out: writing the tour into {}", out);
  if (!steps_given) spdlog::info("no --steps: at most {} steps", config.explorer.steps);
  // Refuse early, before loading a scan that may take minutes.
  tour::CheckOutputDir(out, args.force);
  if (config.recording.video && !tour::FindProgram("ffmpeg")) {
    throw InputError(
        "ffmpeg not found on PATH, needed for the video (install the Debian package "
        "ffmpeg: scripts/install_deps.sh)",
        "--video");
  }

  // Loading: the scan (or its LOD cache), its spacing and the obstacles' index (load_seconds).
  LoadedScene loaded = LoadScene(args.scan, args.lod, config);
  const BoundingBox& box = loaded.scan.box;
  control::Explorer explorer(MakeScene(loaded, camera), config.explorer);
  nlohmann::json auto_json = nullptr;
  if (auto_start) {
    control::AutoStartOptions so;
    so.seed = args.seed;
    const Clock::time_point t0 = Clock::now();
    const control::StartChoice c = explorer.ChooseStart(so);
    if (!c.found) {
      throw InputError(
          c.eyes == 0
              ? fmt::format("no automatic start: none of {} eyes drawn in the scan's box is clear of every point by two "
                            "safety distances and between a floor and a ceiling of the scan; give one with --start "
                            "X,Y,Z,PAN,TILT (and check --up)",
                            c.drawn)
              : fmt::format("no automatic start: from none of the {} free eyes does the scan cover 5 % of a view; give "
                            "one with --start X,Y,Z,PAN,TILT (and check --up)",
                            c.eyes),
          "--start");
    }
    if (c.relaxed) {
      spdlog::warn("start (auto): no view from the {} free eyes is 80 % covered by the scan; starting from the most "
                   "covered one ({:.0f} %)",
                   c.eyes, 100.0 * c.coverage);
    }
    camera.pose = c.pose;
    spdlog::info("start (auto): {:.4g},{:.4g},{:.4g},{:.1f},{:.1f}: entropy {:.3f} bits, the best of {} views from {} "
                 "free eyes (median {:.3f}), {:.1f} s",
                 c.pose.eye.x(), c.pose.eye.y(), c.pose.eye.z(), RadToDeg(c.pose.pan), RadToDeg(c.pose.tilt), c.entropy,
                 c.views, c.eyes, c.entropy_median, Since(t0));
    auto_json = {{"seed", so.seed},      {"eyes", c.eyes},         {"drawn", c.drawn},
                 {"views", c.views},     {"entropy", c.entropy},   {"entropy_median", c.entropy_median},
                 {"coverage", c.coverage}, {"relaxed", c.relaxed}};
  }
  if (((camera.pose.eye - box.min).array() < 0).any() ||
      ((box.max - camera.pose.eye).array() < 0).any()) {
    spdlog::warn(
        "the start eye ({}, {}, {}) is outside the scan's bounding box ({}, {}, {}) - ({}, {}, "
        "{}); the eye may come in but never goes farther out of the box grown by box_margin",
        camera.pose.eye.x(), camera.pose.eye.y(), camera.pose.eye.z(), box.min.x(), box.min.y(),
        box.min.z(), box.max.x(), box.max.y(), box.max.z());
  }

  tour::RunInfo info;
  info.options = tour::ConfigToJson(config);
  const Intrinsics& k = camera.intrinsics;
  info.options["camera"] = {{"start",
                             {{"eye", Vec(camera.pose.eye)},
                              {"pan_deg", RadToDeg(camera.pose.pan)},
                              {"tilt_deg", RadToDeg(camera.pose.tilt)},
                              {"auto", auto_json}}},
                            {"up", Vec(camera.frame.up)},
                            {"width", k.width},
                            {"height", k.height},
                            {"fx", k.fx},
                            {"fy", k.fy},
                            {"cx", k.cx},
                            {"cy", k.cy}};
  info.options["command"] = {
      {"scene", args.scan.path},
      {"out", out},
      {"config",
       args.config_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.config_file)},
      {"force", args.force},
      {"drop_invalid", args.scan.read.drop_invalid},
      {"strict", args.scan.read.strict},
      {"no_lod", args.lod.no_lod},
      {"cache", args.lod.cache_dir}};
  info.scene = SceneJson(loaded, args.scan.path);
  info.scene["surface_voxels"] = {{"count", explorer.surface().size()},
                                  {"voxel", explorer.surface().voxel()},
                                  {"reach", explorer.surface().reach()},
                                  {"pan_at_start", explorer.PanCoverage(camera.pose)}};
  info.load_seconds = loaded.load_seconds;
  info.planned_steps = config.explorer.steps;
  info.flow_target = config.explorer.controller.flow_off ? 0.0 : config.explorer.controller.flow;
  info.cloud = ReportCloud(loaded);
  info.frame = camera.frame;
  spdlog::info("loaded {} points in {:.2f} s (spacing {:.4g}); exploring {} steps into {}",
               loaded.scan.size(), loaded.load_seconds, loaded.scan.spacing.median,
               config.explorer.steps, out);
  if (config.explorer.steps == 0) spdlog::info("--steps 0: the outputs hold no step");

  tour::TourRecorder recorder(out, args.force, config.recording, std::move(info));
  return RunLoop(explorer, explorer.InitialState(camera.pose), recorder, config.explorer.steps, out);
}

}  // namespace

void AddExploreCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ExploreArgs>();
  CLI::App* cmd = app->add_subcommand(
      "explore",
      "Explore a scan automatically and record the tour (trajectory, metrics, summary, "
      "frames, video, report) into a directory");
  AddScanOptions(cmd, &args->scan);
  AddCameraOptions(cmd, &args->camera, /*pose_flag=*/"--start");
  // Required for a tour, but not for --print-config: checked in RunExplore.
  cmd->get_option("SCENE")->required(false);
  cmd->get_option("--start")->required(false)->description(
      "Start pose X,Y,Z (scene units),PAN,TILT (degrees), or auto (the default): a free place inside the scan with "
      "the richest view of 512 candidates (32 eyes, 8 pans, 2 tilts) (deterministic for a --seed)");
  args->steps_flag = cmd->add_option(
      "--steps", args->steps,
      "Control steps to run (N >= 0; default: at most 3000, an alternate tour ends by itself when the scan is explored)");
  cmd->add_option("--out", args->out,
                  "Output directory (refused if not empty, unless --force; default: SCENE's name + .tour in the "
                  "current directory, numbered -2, -3, ... when that exists)");
  args->mode_flag =
      cmd->add_option("--mode", args->mode,
                      "Entropy task: max, min or alternate (default: maximise, then leave for the view that "
                      "shows the most unseen surface, and again; ends by itself when the scan is explored; "
                      "config leave: entropy for the paper's minimisation)")
          ->check(CLI::IsMember(NameList(control::kModeNames)));
  args->style_flag =
      cmd->add_option("--style", args->style,
                      "fly (default: anywhere in free space) or walk: the eye stays walk.low..walk.high (default "
                      "1.2..1.9 scene units) above the floor beneath it, as a visitor sees a building")
          ->check(CLI::IsMember(NameList(control::kStyleNames)));
  args->flow_flag = cmd->add_option("--flow", args->flow,
                                    "Mean optical flow C in pixels per step (default 3), or 'off': no step 2 and no "
                                    "camera dynamics, the paper's uncontrolled step (Fig. 8)");
  cmd->add_flag("--frames", args->frames, "Write every frame to DIR/frames/NNNNNN.png");
  cmd->add_flag("--video", args->video, "Encode DIR/tour.mp4 (H.264, needs ffmpeg)");
  cmd->add_flag("--report", args->report, "Write DIR/report.html (one offline page)");
  cmd->add_flag("--no-video", args->no_video,
                "No video (in an interactive terminal a tour writes its video and its report by default)");
  cmd->add_flag("--no-report", args->no_report, "No report (see --no-video)");
  cmd->add_option("--config", args->config_file, "JSON file of options (see --print-config)");
  cmd->add_flag("--print-config", args->print_config,
                "Print every option (value, default, unit) as commented JSON and exit");
  args->seed_flag =
      cmd->add_option("--seed", args->seed, "Seed of the point-spacing sample and of the automatic start (default 1)");
  args->threads_flag = cmd->add_option("--threads", args->threads, "Rendering threads (0 = all)");
  args->fps_flag = cmd->add_option("--fps", args->fps,
                                   "Frames per second of trajectory time and video (default 25)");
  cmd->add_flag("--force", args->force, "Replace the tour files of an existing output directory");
  cmd->add_option("--resume", args->resume,
                  "Continue the stopped (killed or interrupted) tour in DIR with its own options "
                  "(only --threads may be given too)")
      ->type_name("DIR");
  args->cmd = cmd;
  AddLodOptions(cmd, &args->lod, /*render_options=*/false);
  cmd->callback([args, runner] { *runner = [args] { return RunExplore(*args); }; });
}

}  // namespace autotour::app
