#include "autotour/tour/summary.h"

#include <fmt/format.h>

#include <cmath>
#include <ctime>
#include <fstream>

#include "autotour/core/error.h"

namespace autotour::tour {
namespace {

// JSON has no infinity: null for "none".
nlohmann::json FiniteOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

void TourStatistics::Add(const control::StepRecord& r) {
  if (steps == 0) {
    first_step = r.step;
    entropy_first = r.entropy;
  } else if (r.phase != last_phase) {
    ++phase_changes;
  }
  ++steps;
  last_step = r.step;
  last_phase = r.phase;
  entropy_last = r.entropy;
  entropy_min = std::min(entropy_min, r.entropy);
  entropy_max = std::max(entropy_max, r.entropy);
  entropy_sum += r.entropy;
  distance += r.step_length;
  (r.phase == control::Phase::kMax ? max_phase_steps : min_phase_steps) += 1;
  flow_sum += r.flow_mean;
  flow_max = std::max(flow_max, r.flow_mean);
  obstacles_max = std::max(obstacles_max, r.obstacles);
  nearest_obstacle_min = std::min(nearest_obstacle_min, r.nearest_obstacle);
  damped += r.diagnostics.damped;
  gradient_fallback += r.diagnostics.gradient_fallback;
  flow_clamped += r.diagnostics.flow_clamped;
  safety_clamped += r.diagnostics.safety_clamped;
  surface_seen = r.surface_seen;
  surface_seen_voxels = r.surface_seen_voxels;
}

nlohmann::json TourStatistics::ToJson() const {
  nlohmann::json j;
  j["first_step"] = first_step;
  j["last_step"] = last_step;
  j["entropy"] = {{"first", steps ? FiniteOrNull(entropy_first) : nullptr},
                  {"last", steps ? FiniteOrNull(entropy_last) : nullptr},
                  {"min", FiniteOrNull(entropy_min)},
                  {"max", FiniteOrNull(entropy_max)},
                  {"mean", steps ? FiniteOrNull(entropy_sum / steps) : nullptr}};
  j["distance"] = distance;
  j["max_phase_steps"] = max_phase_steps;
  j["min_phase_steps"] = min_phase_steps;
  j["flow_mean"] = {{"mean", steps ? FiniteOrNull(flow_sum / steps) : nullptr}, {"max", flow_max}};
  j["obstacles_max"] = obstacles_max;
  j["nearest_obstacle_min"] = FiniteOrNull(nearest_obstacle_min);
  j["damped_steps"] = damped;
  j["gradient_fallback_steps"] = gradient_fallback;
  j["flow_clamped_steps"] = flow_clamped;
  j["safety_clamped_steps"] = safety_clamped;
  j["surface_seen"] = surface_seen;
  j["surface_seen_voxels"] = surface_seen_voxels;
  return j;
}

nlohmann::json MakeSummary(const TourStatistics& stats, const SummaryState& state,
                           const RunInfo& info) {
  nlohmann::json j;
  j["format"] = "autotour tour summary";
  j["version"] = 1;
  j["steps"] = stats.steps;
  j["planned_steps"] = info.planned_steps;
  j["steps_per_second"] = state.control_seconds > 0.0
                              ? nlohmann::json(stats.steps / state.control_seconds)
                              : nlohmann::json(0.0);
  j["control_seconds"] = state.control_seconds;
  j["record_seconds"] = state.record_seconds;
  j["load_seconds"] = info.load_seconds;
  j["termination"] = state.termination;
  j["interrupted"] = state.interrupted;
  j["finished"] = state.finished;
  j["phase_switches"] = state.phase_switches;
  j["frontier"] = {{"goals", state.goals}, {"reached", state.goals_reached}};
  if (state.near_start_voxels >= 0) {
    j["near_start"] = {
        {"voxels", state.near_start_voxels},
        {"seen", state.near_start_seen},
        {"fraction", state.near_start_voxels > 0 ? static_cast<double>(state.near_start_seen) /
                                                       static_cast<double>(state.near_start_voxels)
                                                 : 0.0}};
  }
  j["started_at"] = state.started_at;
  j["updated_at"] = state.updated_at;
  j["statistics"] = stats.ToJson();
  j["smoothness"] = SmoothnessToJson(state.smoothness);
  j["files"] = state.files;
  j["options"] = info.options;
  j["scene"] = info.scene;
  if (!info.resume.is_null()) j["resume"] = info.resume;
  return j;
}

nlohmann::json SmoothnessToJson(const control::SmoothnessFigures& f) {
  return {{"eye_turn_back", f.eye_turn_back},
          {"eye_pairs", f.eye_pairs},
          {"eye_angle_median_deg", FiniteOrNull(f.eye_angle_median_deg)},
          {"view_turn_back", f.view_turn_back},
          {"view_pairs", f.view_pairs},
          {"view_angle_median_deg", FiniteOrNull(f.view_angle_median_deg)},
          {"flow_cosine_median", FiniteOrNull(f.flow_cosine_median)},
          {"flow_cosine_negative", f.flow_cosine_negative},
          {"flow_pairs", f.flow_pairs}};
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

nlohmann::json ReadSummary(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open", path);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) throw InputError("not a JSON object", path);
  for (const char* key : {"steps", "steps_per_second", "load_seconds", "termination", "interrupted",
                          "options", "scene"}) {
    if (!j.contains(key)) throw InputError(fmt::format("summary has no key '{}'", key), path);
  }
  return j;
}

}  // namespace autotour::tour
