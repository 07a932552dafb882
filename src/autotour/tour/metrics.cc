#include "autotour/tour/metrics.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>

#include "autotour/core/error.h"

namespace autotour::tour {
namespace {

std::vector<std::string> Split(std::string_view line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.emplace_back(
        line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

// A value that may be undefined: empty when NaN (CSV readers take an empty cell as missing).
std::string Optional(double v, int decimals) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string();
}

}  // namespace

std::string FormatMetricsLine(const control::StepRecord& r) {
  return fmt::format(
      "{},{},{:.6f},{:.6g},{},{:.4f},{:.6g},{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{},{},{:.5f}\n",
      r.step, control::ToString(r.phase), r.entropy, r.obstacle_cost, r.obstacles, r.flow_mean,
      r.step_length, r.pose.eye.x(), r.pose.eye.y(), r.pose.eye.z(), RadToDeg(r.pose.pan),
      RadToDeg(r.pose.tilt), Optional(r.flow_cosine, 4), Optional(RadToDeg(r.move_angle), 3),
      r.surface_seen);
}

std::string FormatDiagnosticsLine(const control::StepRecord& r, double coverage) {
  const control::StepDiagnostics& d = r.diagnostics;
  return fmt::format(
      "{},{:d},{:d},{:d},{:d},{:.6g},{:.6g},{:.6g},{:.4f},{:d},{:d},{:.4g},{},{:d},{:.4g},{}\n",
      r.step, d.damped, d.gradient_fallback, d.flow_clamped, d.safety_clamped, d.lambda, d.scale,
      r.nearest_obstacle, coverage, d.shifted, d.braked, d.target_speed,
      Optional(r.direction_cosine, 4), r.to_goal, r.goal_flow, Optional(r.above_floor, 4));
}

int CsvTable::Column(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

CsvTable ReadCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open", path);
  CsvTable table;
  std::string line;
  if (!std::getline(in, line)) throw InputError("empty CSV file", path);
  table.columns = Split(line);
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    table.rows.push_back(Split(line));
    if (table.rows.back().size() != table.columns.size()) {
      throw InputError(fmt::format("line {} has {} fields, the header {}", number,
                                   table.rows.back().size(), table.columns.size()),
                       path);
    }
  }
  return table;
}

}  // namespace autotour::tour
