#pragma once

// summary.json: what a tour did, rewritten atomically while it runs (docs/outputs.md). Keys:
//   steps, planned_steps, steps_per_second (control loop only: no loading, no index build),
//   control_seconds, record_seconds (the part of the loop spent recording), load_seconds,
//   termination ("running" while the tour runs, then the explorer's reason: "steps",
//   "converged", "stalled", "interrupted"; "aborted" when the run ended by an error),
//   interrupted (true until the tour finished normally), finished, phase_switches,
//   started_at / updated_at (UTC, ISO 8601), statistics {...}, smoothness {...}, files {...},
//   options {...}, scene {...}.

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/control/explorer.h"
#include "autotour/control/smoothness.h"

namespace autotour::tour {

// What the recorder is told about the run besides its steps (summary.json, report.html).
struct RunInfo {
  nlohmann::json options = nlohmann::json::object();  // every resolved option
  nlohmann::json scene = nlohmann::json::object();    // path, points, bbox, spacing, ...
  double load_seconds = 0.0;  // reading the scan and building its indexes, before the loop
  int planned_steps = 0;      // steps asked for (picks the report's thumbnails)
  // Target of the optical-flow regulation, pixels per step (the report draws it); <= 0: none.
  double flow_target = 0.0;
  // The scan, for the report's top-down density map (read in the recorder's constructor only;
  // optional).
  const PointCloud* cloud = nullptr;
  CameraFrame frame;  // world up: "top-down" looks along -up
  // A resumed tour: {"sessions", "resumed_at_step", "lines_dropped", "frames_rendered"}
  // (summary.json's "resume"); null for a tour run in one go.
  nlohmann::json resume = nullptr;
};

// Running statistics of the recorded steps (summary.json's "statistics").
struct TourStatistics {
  int steps = 0;
  int first_step = -1, last_step = -1;
  double entropy_first = 0.0, entropy_last = 0.0;  // bits
  double entropy_min = std::numeric_limits<double>::infinity();
  double entropy_max = -std::numeric_limits<double>::infinity();
  double entropy_sum = 0.0;
  double distance = 0.0;  // path length: sum of step_length, scene units
  int max_phase_steps = 0, min_phase_steps = 0;
  int phase_changes = 0;                  // phase differs from the previous step's
  double flow_sum = 0.0, flow_max = 0.0;  // pixels
  std::int64_t obstacles_max = 0;
  double nearest_obstacle_min = std::numeric_limits<double>::infinity();
  int damped = 0, gradient_fallback = 0, flow_clamped = 0, safety_clamped = 0;  // steps
  // The coverage map after the last step (features/coverage.h): fraction and count of the scan's
  // surface voxels seen.
  double surface_seen = 0.0;
  std::int64_t surface_seen_voxels = 0;
  control::Phase last_phase = control::Phase::kMax;

  // Adds one step.
  void Add(const control::StepRecord& record);
  // The "statistics" object of summary.json.
  nlohmann::json ToJson() const;
};

// The state of the run that summary.json reports.
struct SummaryState {
  std::string termination = "running";
  bool interrupted = true;  // true until the tour finished normally
  bool finished = false;
  double control_seconds = 0.0;  // wall time of the loop so far
  double record_seconds = 0.0;   // of which spent in the recorder
  int phase_switches = 0;
  // Frontier goals of the leave phases chosen and reached (control::ExplorerSummary).
  int goals = 0, goals_reached = 0;
  // The surface within the coverage reach of the start: voxels, of which seen (-1: not known yet).
  std::int64_t near_start_voxels = -1, near_start_seen = -1;
  std::string started_at, updated_at;
  nlohmann::json files = nlohmann::json::object();
  // How smooth the tour is so far (control/smoothness.h; summary.json's "smoothness").
  control::SmoothnessFigures smoothness;
};

// summary.json's "smoothness" object.
nlohmann::json SmoothnessToJson(const control::SmoothnessFigures& figures);

// Builds summary.json's object.
nlohmann::json MakeSummary(const TourStatistics& stats, const SummaryState& state,
                           const RunInfo& info);

// The current UTC time as ISO 8601 ("2024-05-01T12:34:56Z").
std::string UtcNow();

// Reads a summary.json and checks the keys of the contract (DESIGN.md: steps, steps_per_second,
// load_seconds, termination, interrupted, options, scene). Throws InputError(what, path).
nlohmann::json ReadSummary(const std::string& path);

}  // namespace autotour::tour
