#pragma once

// A whole tour as one library call: the scan opened (or given), the start chosen (given or
// automatic, control/auto_start.h), the explorer's loop run and every output recorded into a
// directory (tour/recorder.h, docs/outputs.md); and the continuation of a stopped tour from its
// directory (`explore --resume`). The command line (app/explore_command.cc) maps its flags to a
// TourRequest and prints progress; the Python module does the same from keyword arguments.
//
// Options are recorded in summary.json's "options": the TourConfig (tour/config.h) with two more
// objects, "camera" (the start, up, size and intrinsics) and "command" (where the scan came from
// and how it was read, the output directory). ResumeTour reads them back (RequestFromJson), so a
// resumed tour runs with exactly the options it started with.

#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "autotour/control/auto_start.h"
#include "autotour/control/explorer.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/pipeline/scene_up.h"
#include "autotour/tour/config.h"

namespace autotour::pipeline {

struct TourRequest {
  ScanSource scan;  // where the scan comes from (RunTour with a LoadedScene: recorded only)
  Camera camera;
  std::optional<Pose5> start;  // none: the automatic start (auto_start)
  control::AutoStartOptions auto_start;
  // The up axis chosen from the scan (scene_up.h) instead of camera.frame's (`--up auto`):
  // recorded as options.camera.up (and up_auto, how it was chosen).
  bool auto_up = false;
  UpOptions up_options;
  tour::TourConfig config;
  std::string out;          // the output directory (required)
  bool force = false;       // replace the tour files of a non-empty `out`
  std::string config_file;  // recorded in options.command.config (empty: none)
};

// What the caller hears during a tour. Every member may be empty.
struct TourCallbacks {
  // Once the scan is loaded and the start chosen, before the first step, with the step the loop
  // begins at (0, or the checkpoint's when resuming) and the steps planned in all.
  std::function<void(int first_step, int planned_steps)> on_loop_start;
  // After the last step, before the outputs are finished (video, report).
  std::function<void()> on_loop_end;
  // After each step, with its record and the frame the step saw (valid during the call only).
  control::StepObserver on_step;
  // Polled before each step: the tour stops cleanly (outputs valid, summary "interrupted") once it
  // becomes true (Ctrl-C in the tool and in Python).
  const std::atomic<bool>* stop = nullptr;
};

struct TourResult {
  control::ExplorerSummary summary;
  std::string out;                                   // the output directory
  Pose5 start;                                       // q_0 (the chosen one when automatic)
  std::optional<control::StartChoice> start_choice;  // set when the start was automatic
  std::optional<UpChoice> up_choice;                 // set when the up axis was (auto_up)
  int first_step = 0;  // the step this run began at (0, or the checkpoint's on resume)
  int planned_steps = 0;
  bool resumed = false;
  bool outputs_only = false;  // resume of a tour whose loop had ended: outputs written again
};

// Runs the tour of `request` on a scene already loaded, writing into request.out. Throws
// InputError for invalid options, spacing options other than those the scene was opened with, an
// output directory that is not empty (without force), a missing ffmpeg for the video, or when no
// automatic start is found.
TourResult RunTour(LoadedScene& scene, const TourRequest& request,
                   const TourCallbacks& callbacks = {});
// The same, opening request.scan first (after the checks that need no scan, so that a bad output
// directory is refused before a scan that may take minutes is read).
TourResult RunTour(const TourRequest& request, const TourCallbacks& callbacks = {});

// What may change when a tour is continued: nothing of its course, only how fast it runs.
struct ResumeOverrides {
  std::optional<int> threads;
};
// Continues the stopped tour in `dir` with the options recorded in its summary.json, from the
// checkpoint state.json; the result is the uninterrupted tour, byte for byte. Throws InputError
// when there is nothing to resume, the files do not belong together, or the scan changed.
TourResult ResumeTour(const std::string& dir, const ResumeOverrides& overrides = {},
                      const TourCallbacks& callbacks = {});

// summary.json's "options" of a request (TourConfig + "camera" + "command"), with the start as
// chosen (`start`) and the automatic start's figures (`start_choice`, null when given).
nlohmann::json RequestToJson(const TourRequest& request, const Pose5& start,
                             const std::optional<control::StartChoice>& start_choice);
// The request recorded in `options` (`where` names the file in errors); the start is set.
TourRequest RequestFromJson(const nlohmann::json& options, const std::string& where);

// Without an output directory given: `<scan name>.tour` in the current directory, or
// `<scan name>.tour-2`, -3, ... when that exists (never a directory that is there already).
std::string DefaultOutDir(const std::string& scan_path);

}  // namespace autotour::pipeline
