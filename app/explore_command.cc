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
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "app/commands.h"
#include "autotour/cloud/spacing.h"
#include "autotour/control/explorer.h"
#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/pipeline/export_tour.h"
#include "autotour/pipeline/run_tour.h"
#include "autotour/tour/config.h"
#include "autotour/tour/video.h"

namespace autotour::app {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct ExploreArgs {
  pipeline::ScanSource scan;
  CameraArgs camera;
  int steps = 0;
  std::string out;
  std::string mode;   // max|min|alternate
  std::string style;  // fly|walk
  std::string flow;   // C or "off"
  bool frames = false, video = false, report = false;
  bool no_video = false, no_report = false;
  std::string config_file;
  bool print_config = false;
  std::uint64_t seed = 1;
  int threads = 0;
  double fps = 25.0;
  bool force = false;
  std::string resume;                // --resume DIR
  std::vector<std::string> exports;  // --export F (after the tour, into DIR)
  std::string export_size;           // --export-size WxH
  const CLI::App* cmd = nullptr;     // the subcommand (which flags were given)
  // Which optional flags were given (they override the config file).
  const CLI::Option *steps_flag = nullptr, *mode_flag = nullptr, *flow_flag = nullptr,
                    *seed_flag = nullptr, *threads_flag = nullptr, *fps_flag = nullptr,
                    *style_flag = nullptr;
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
        spdlog::warn(
            "no ffmpeg on PATH: no video (scripts/install_deps.sh installs it; --no-video silences "
            "this)");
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

// Runs `run` (RunTour or ResumeTour) under the stop signals with the progress bar; returns the exit
// code (0 finished, 128 + signal when stopped by SIGINT/SIGTERM).
int RunWithProgress(
    const std::function<pipeline::TourResult(const pipeline::TourCallbacks&)>& run) {
  const bool log_progress = spdlog::default_logger()->should_log(spdlog::level::info);
  std::optional<Progress> progress;
  pipeline::TourResult result;
  // The stop signals are caught around the loop only: while the scan loads (minutes for a large
  // scan's first octree) or the outputs are finished, Ctrl-C ends the process at once, as it
  // always did; within the loop it stops the tour after the current step.
  std::optional<StopSignals> signals;
  pipeline::TourCallbacks callbacks;
  callbacks.stop = &g_stop;
  callbacks.on_loop_start = [&](int first_step, int planned_steps) {
    signals.emplace();
    progress.emplace(planned_steps - first_step, log_progress);
  };
  callbacks.on_step = [&](const control::StepRecord& r, const render::Frame&) {
    if (progress) progress->Update(r);
  };
  callbacks.on_loop_end = [&] {
    if (progress) progress->Done();
    signals.reset();
  };
  result = run(callbacks);
  signals.reset();
  const control::ExplorerSummary& summary = result.summary;
  const int stop_signal = g_signal;
  if (stop_signal != 0 && !summary.interrupted) {
    // The signal came after the explorer's last poll: the tour did finish.
    spdlog::debug("signal {} arrived after the last step", stop_signal);
  }
  if (result.outputs_only) return 0;
  const int done_here = summary.steps - result.first_step;
  const double rate = summary.control_seconds > 0 ? done_here / summary.control_seconds : 0.0;
  spdlog::info("{} steps in {:.1f} s ({:.1f} steps/s), termination: {}{}; outputs in {}", done_here,
               summary.control_seconds, rate, control::ToString(summary.termination),
               summary.interrupted ? " (interrupted)" : "", result.out);
  if (summary.interrupted) {
    spdlog::info("continue it with: autotour explore --resume {}", result.out);
    return 128 + (stop_signal != 0 ? stop_signal : SIGINT);
  }
  return 0;
}

// `--export F`: once the tour has ended (not when it was stopped), each format into the tour's
// directory (pipeline/export_tour.h): colmap/ and nerfstudio/ (images and model), open3d.json,
// blender.py, trajectory.csv (tum: trajectory.tum already is).
void ExportAfterTour(const ExploreArgs& args, const std::string& dir) {
  for (const std::string& name : args.exports) {
    pipeline::ExportRequest request;
    request.format = *ValueOf(pipeline::kExportFormatNames, name);  // checked by CLI11
    if (request.format == pipeline::ExportFormat::kTum) continue;
    const std::string out = name == "open3d"    ? "open3d.json"
                            : name == "blender" ? "blender.py"
                            : name == "csv"     ? "trajectory.csv"
                                                : name;
    request.out = (std::filesystem::path(dir) / out).string();
    request.force = true;  // the tour's own directory: a re-run (--force, --resume) replaces it
    if (!args.export_size.empty()) {
      const ImageSize size = ParseSize(args.export_size, "--export-size");
      request.width = size.width;
      request.height = size.height;
    }
    const pipeline::ExportResult r = pipeline::ExportTour(dir, request);
    spdlog::info("exported {} poses as {} ({} images) into {}", r.poses, name, r.images, r.out);
  }
}

// `explore --resume DIR`: continues the stopped tour in DIR with its own options.
int RunResume(const ExploreArgs& args) {
  // The options are the stopped tour's: any other tour flag is refused rather than ignored.
  for (const CLI::Option* o : args.cmd->get_options()) {
    const std::string name = o->get_name();
    if (o->count() == 0 || name == "--resume" || name == "--threads" || name == "--help" ||
        name == "--export" || name == "--export-size") {
      continue;
    }
    throw InputError(
        name +
            " cannot be combined with --resume (the tour continues with the "
            "options it was started with; only --threads, --export and --export-size may be given)",
        name);
  }
  pipeline::ResumeOverrides overrides;
  if (args.threads_flag->count() > 0) overrides.threads = args.threads;
  const int code = RunWithProgress([&](const pipeline::TourCallbacks& callbacks) {
    return pipeline::ResumeTour(args.resume, overrides, callbacks);
  });
  if (code == 0) ExportAfterTour(args, args.resume);
  return code;
}

int RunExplore(const ExploreArgs& args) {
  // --export's size is checked before a tour that may take an hour.
  if (!args.export_size.empty()) ParseSize(args.export_size, "--export-size");
  if (!args.resume.empty()) return RunResume(args);
  bool steps_given = false;
  pipeline::TourRequest request;
  request.config = ResolveConfig(args, &steps_given);
  if (args.print_config) {
    std::fputs(tour::FormatConfigWithComments(request.config).c_str(), stdout);
    return 0;
  }
  // What --print-config does not need but a tour does (CLI11 cannot say "required unless").
  if (args.scan.path.empty()) throw InputError("the scene file argument is missing", "SCENE");
  // --start auto (the default): chosen once the scan is loaded.
  const bool auto_start = args.camera.pose.empty() || args.camera.pose == "auto";
  CameraArgs camera_args = args.camera;
  if (auto_start) camera_args.pose = "0,0,0,0,0";
  // --up auto (the default with an automatic start; a given start's pan and tilt are about +Z
  // unless --up says otherwise, DESIGN.md): chosen once the scan is loaded.
  const bool auto_up = camera_args.up == "auto" || (camera_args.up.empty() && auto_start);
  if (auto_up || camera_args.up.empty()) camera_args.up = "0,0,1";
  const CameraSetup camera = ResolveCamera(camera_args);
  request.scan = args.scan;
  request.camera = camera.Camera();
  request.auto_up = auto_up;
  if (!auto_start) request.start = camera.pose;
  request.auto_start.seed = args.seed;
  request.out = args.out.empty() ? pipeline::DefaultOutDir(args.scan.path) : args.out;
  request.force = args.force;
  request.config_file = args.config_file;
  if (args.out.empty()) spdlog::info("no --out: writing the tour into {}", request.out);
  if (!steps_given) spdlog::info("no --steps: at most {} steps", request.config.explorer.steps);
  const int code = RunWithProgress([&](const pipeline::TourCallbacks& callbacks) {
    return pipeline::RunTour(request, callbacks);
  });
  if (code == 0) ExportAfterTour(args, request.out);
  return code;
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
  args->camera.up.clear();
  cmd->get_option("--up")
      ->description(
          "World up ux,uy,uz, or auto: LAS, LAZ, COPC and E57 are +Z by convention, other formats "
          "get the normal of their floor and horizontal planes (or -Y for a single depth image in "
          "its camera's frame); printed and recorded in summary.json (default: auto with an "
          "automatic start, 0,0,1 with a given --start)")
      ->default_str("");
  cmd->get_option("--start")->required(false)->description(
      "Start pose X,Y,Z (scene units),PAN,TILT (degrees), or auto (the default): a free place "
      "inside the scan with "
      "the richest view of 512 candidates (32 eyes, 8 pans, 2 tilts) (deterministic for a --seed)");
  args->steps_flag = cmd->add_option("--steps", args->steps,
                                     "Control steps to run (N >= 0; default: at most 3000, an "
                                     "alternate tour ends by itself when the scan is explored)");
  cmd->add_option("--out", args->out,
                  "Output directory (refused if not empty, unless --force; default: SCENE's name + "
                  ".tour in the "
                  "current directory, numbered -2, -3, ... when that exists)");
  args->mode_flag =
      cmd->add_option(
             "--mode", args->mode,
             "Entropy task: max, min or alternate (default: maximise, then leave for the view that "
             "shows the most unseen surface, and again; ends by itself when the scan is explored; "
             "config leave: entropy for the paper's minimisation)")
          ->check(CLI::IsMember(NameList(control::kModeNames)));
  args->style_flag =
      cmd->add_option(
             "--style", args->style,
             "fly (default: anywhere in free space) or walk: the eye stays walk.low..walk.high "
             "(default "
             "1.2..1.9 scene units) above the floor beneath it, as a visitor sees a building")
          ->check(CLI::IsMember(NameList(control::kStyleNames)));
  args->flow_flag = cmd->add_option(
      "--flow", args->flow,
      "Mean optical flow C in pixels per step (default 3), or 'off': no step 2 and no "
      "camera dynamics, the paper's uncontrolled step (Fig. 8)");
  cmd->add_flag("--frames", args->frames, "Write every frame to DIR/frames/NNNNNN.png");
  cmd->add_flag("--video", args->video, "Encode DIR/tour.mp4 (H.264, needs ffmpeg)");
  cmd->add_flag("--report", args->report, "Write DIR/report.html (one offline page)");
  cmd->add_flag(
      "--no-video", args->no_video,
      "No video (in an interactive terminal a tour writes its video and its report by default)");
  cmd->add_flag("--no-report", args->no_report, "No report (see --no-video)");
  cmd->add_option("--config", args->config_file, "JSON file of options (see --print-config)");
  cmd->add_flag("--print-config", args->print_config,
                "Print every option (value, default, unit) as commented JSON and exit");
  args->seed_flag =
      cmd->add_option("--seed", args->seed,
                      "Seed of the point-spacing sample and of the automatic start (default 1)");
  args->threads_flag = cmd->add_option("--threads", args->threads, "Rendering threads (0 = all)");
  args->fps_flag = cmd->add_option("--fps", args->fps,
                                   "Frames per second of trajectory time and video (default 25)");
  cmd->add_flag("--force", args->force, "Replace the tour files of an existing output directory");
  cmd->add_option(
         "--export", args->exports,
         "After the tour, also export it into DIR (repeatable): colmap (DIR/colmap/), "
         "nerfstudio (DIR/nerfstudio/), open3d (DIR/open3d.json), blender (DIR/blender.py), "
         "csv (DIR/trajectory.csv), tum; as `autotour export`")
      ->check(CLI::IsMember(NameList(pipeline::kExportFormatNames)))
      ->take_all();
  cmd->add_option("--export-size", args->export_size,
                  "Image size WxH of --export's rendered views (default: the tour's --size)");
  cmd->add_option("--resume", args->resume,
                  "Continue the stopped (killed or interrupted) tour in DIR with its own options "
                  "(only --threads, --export and --export-size may be given too)")
      ->type_name("DIR");
  args->cmd = cmd;
  AddLodOptions(cmd, &args->scan);
  cmd->callback([args, runner] { *runner = [args] { return RunExplore(*args); }; });
}

}  // namespace autotour::app
