#pragma once

// metrics.csv and diagnostics.csv: one line per step (docs/outputs.md).
//
// metrics.csv (DESIGN.md, a contract; exactly these columns in this order):
//   step          control step k (0 = the start pose)
//   phase         "max" or "min": the entropy phase of the step (Sec. 3.4 of the paper)
//   entropy       E of the view at q_k, bits (Eq. 1)
//   obstacle_cost O at q_k (Eq. 3, normalised as features/obstacle.h documents)
//   obstacles     scan points within the obstacle radius of the eye
//   flow_mean     mean optical-flow magnitude, pixels, between this view and the next
//   step_length   |eye_{k+1} - eye_k|, scene units
//   x,y,z         eye position, world (file) coordinates
//   pan_deg       PAN, degrees, not wrapped (continuous over the tour; DESIGN.md conventions)
//   tilt_deg      TILT, degrees
//   (appended columns, after the contract's)
//   flow_cosine   cosine between the flow field of the step from here and the previous step's
//                 (control/smoothness.h: -1 when the image moves back); empty at the first step
//   move_angle_deg angle between this step's eye move and the previous one, degrees (empty
//                 when either is zero): above 90 the camera turned back
//   surface_seen  fraction of the scan's surface voxels seen so far, this view included
//                 (features/coverage.h)
// diagnostics.csv: what step 1 / step 2 of the controller did (control/controller.h):
//   step,damped,gradient_fallback,flow_clamped,safety_clamped,lambda,scale,nearest_obstacle,coverage,
//   shifted,braked,target_speed,direction_cosine,to_goal,goal_flow,above_floor
// (shifted: the entropy Hessian was shifted (modified Newton); braked: the dynamics slowed down
// for an obstacle ahead; target_speed: |target|_M of steps 1-2, px/step; direction_cosine: the
// M-cosine of the raw step-1 direction with the previous step's, empty when none; to_goal: the
// leave phase heads for a frontier goal, goal_flow px of image motion away from it, 0 otherwise;
// above_floor: the eye's height above the floor beneath it, features/floor_map.h, empty where none)
// (booleans as 0/1; coverage = fraction of pixels that show the scene).

#include <string>
#include <string_view>
#include <vector>

#include "autotour/control/explorer.h"

namespace autotour::tour {

// The header line of metrics.csv (with '\n').
inline constexpr std::string_view kMetricsHeader =
    "step,phase,entropy,obstacle_cost,obstacles,flow_mean,step_length,x,y,z,pan_deg,tilt_deg,"
    "flow_cosine,move_angle_deg,surface_seen\n";
// The header line of diagnostics.csv (with '\n').
inline constexpr std::string_view kDiagnosticsHeader =
    "step,damped,gradient_fallback,flow_clamped,safety_clamped,lambda,scale,nearest_obstacle,"
    "coverage,shifted,braked,target_speed,direction_cosine,to_goal,goal_flow,above_floor\n";

// One line of metrics.csv for a step (with '\n').
std::string FormatMetricsLine(const control::StepRecord& record);

// One line of diagnostics.csv for a step; `coverage` of the step's frame (with '\n').
std::string FormatDiagnosticsLine(const control::StepRecord& record, double coverage);

// A parsed CSV file: the header's column names and the rows as strings (for tests and exports).
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  // Index of a column, or -1.
  int Column(std::string_view name) const;
};

// Reads a comma-separated file with a header line (no quoting: our files need none). Throws
// InputError(what, path) when a row has a different number of fields than the header.
CsvTable ReadCsv(const std::string& path);

}  // namespace autotour::tour
