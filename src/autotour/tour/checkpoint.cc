#include "autotour/tour/checkpoint.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstdlib>
#include <fstream>

#include "autotour/core/error.h"

namespace autotour::tour {
namespace {

nlohmann::json Hex(const double* v, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(HexDouble(v[i]));
  return a;
}

template <int N>
Eigen::Matrix<double, N, 1> HexVector(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != N) {
    throw InputError(fmt::format("checkpoint: expected an array of {} numbers", N), where);
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = ParseHexDouble(j[i], where);
  return v;
}

const nlohmann::json& Key(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) {
    throw InputError(fmt::format("checkpoint: no key '{}'", key), where);
  }
  return j[key];
}

int Int(const nlohmann::json& j, const char* key, const std::string& where) {
  const nlohmann::json& v = Key(j, key, where);
  if (!v.is_number_integer())
    throw InputError(fmt::format("checkpoint: '{}' is not an integer", key), where);
  return v.get<int>();
}

double Double(const nlohmann::json& j, const char* key, const std::string& where) {
  return ParseHexDouble(Key(j, key, where), where);
}

nlohmann::json Rigid3ToJson(const Rigid3& t) {
  return {{"rotation", Hex(t.rotation.data(), 9)}, {"translation", Hex(t.translation.data(), 3)}};
}

Rigid3 Rigid3FromJson(const nlohmann::json& j, const std::string& where) {
  Rigid3 t;
  const Eigen::Matrix<double, 9, 1> r = HexVector<9>(Key(j, "rotation", where), where);
  t.rotation = Eigen::Map<const Eigen::Matrix3d>(r.data());
  t.translation = HexVector<3>(Key(j, "translation", where), where);
  return t;
}

nlohmann::json StatisticsToJson(const TourStatistics& s) {
  return {{"steps", s.steps},
          {"first_step", s.first_step},
          {"last_step", s.last_step},
          {"entropy_first", HexDouble(s.entropy_first)},
          {"entropy_last", HexDouble(s.entropy_last)},
          {"entropy_min", HexDouble(s.entropy_min)},
          {"entropy_max", HexDouble(s.entropy_max)},
          {"entropy_sum", HexDouble(s.entropy_sum)},
          {"distance", HexDouble(s.distance)},
          {"max_phase_steps", s.max_phase_steps},
          {"min_phase_steps", s.min_phase_steps},
          {"phase_changes", s.phase_changes},
          {"flow_sum", HexDouble(s.flow_sum)},
          {"flow_max", HexDouble(s.flow_max)},
          {"obstacles_max", s.obstacles_max},
          {"nearest_obstacle_min", HexDouble(s.nearest_obstacle_min)},
          {"damped", s.damped},
          {"gradient_fallback", s.gradient_fallback},
          {"flow_clamped", s.flow_clamped},
          {"safety_clamped", s.safety_clamped},
          {"surface_seen", HexDouble(s.surface_seen)},
          {"surface_seen_voxels", s.surface_seen_voxels},
          {"last_phase", control::ToString(s.last_phase)}};
}

control::Phase PhaseFromJson(const nlohmann::json& j, const char* key, const std::string& where) {
  const nlohmann::json& v = Key(j, key, where);
  if (v.is_string()) {
    if (const std::optional<control::Phase> phase = control::ParsePhase(v.get<std::string>()))
      return *phase;
  }
  throw InputError(fmt::format("checkpoint: '{}' must be \"{}\"", key,
                               JoinNames(control::kPhaseNames, "\" or \"")),
                   where);
}

TourStatistics StatisticsFromJson(const nlohmann::json& j, const std::string& w) {
  TourStatistics s;
  s.steps = Int(j, "steps", w);
  s.first_step = Int(j, "first_step", w);
  s.last_step = Int(j, "last_step", w);
  s.entropy_first = Double(j, "entropy_first", w);
  s.entropy_last = Double(j, "entropy_last", w);
  s.entropy_min = Double(j, "entropy_min", w);
  s.entropy_max = Double(j, "entropy_max", w);
  s.entropy_sum = Double(j, "entropy_sum", w);
  s.distance = Double(j, "distance", w);
  s.max_phase_steps = Int(j, "max_phase_steps", w);
  s.min_phase_steps = Int(j, "min_phase_steps", w);
  s.phase_changes = Int(j, "phase_changes", w);
  s.flow_sum = Double(j, "flow_sum", w);
  s.flow_max = Double(j, "flow_max", w);
  const nlohmann::json& om = Key(j, "obstacles_max", w);
  if (!om.is_number_integer()) throw InputError("checkpoint: 'obstacles_max' is not an integer", w);
  s.obstacles_max = om.get<std::int64_t>();
  s.nearest_obstacle_min = Double(j, "nearest_obstacle_min", w);
  s.damped = Int(j, "damped", w);
  s.gradient_fallback = Int(j, "gradient_fallback", w);
  s.flow_clamped = Int(j, "flow_clamped", w);
  s.safety_clamped = Int(j, "safety_clamped", w);
  s.surface_seen = Double(j, "surface_seen", w);
  {
    const nlohmann::json& v = Key(j, "surface_seen_voxels", w);
    if (!v.is_number_integer())
      throw InputError("checkpoint: 'surface_seen_voxels' is not an integer", w);
    s.surface_seen_voxels = v.get<std::int64_t>();
  }
  s.last_phase = PhaseFromJson(j, "last_phase", w);
  return s;
}

}  // namespace

std::string HexDouble(double v) { return fmt::format("{:a}", v); }

double ParseHexDouble(const nlohmann::json& j, const std::string& where) {
  if (!j.is_string()) throw InputError("checkpoint: a number is not a hex-float string", where);
  const std::string& s = j.get_ref<const std::string&>();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size()) {
    throw InputError("checkpoint: '" + s + "' is not a number", where);
  }
  return v;
}

std::string OptionsHash(const nlohmann::json& options) {
  std::uint64_t h = 14695981039346656037ull;
  for (const unsigned char c : options.dump()) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return fmt::format("{:016x}", h);
}

nlohmann::json CheckpointToJson(const Checkpoint& c) {
  const control::ExplorerState& e = c.explorer;
  nlohmann::json entropies = nlohmann::json::array(), flows = nlohmann::json::array(),
                 eyes = nlohmann::json::array(), angles = nlohmann::json::array(),
                 recent = nlohmann::json::array(), switch_poses = nlohmann::json::array(),
                 landmarks = nlohmann::json::array(), actual_flows = nlohmann::json::array();
  for (double v : e.actual_flows) actual_flows.push_back(HexDouble(v));
  nlohmann::json phase_ranges = nlohmann::json::array();
  for (const Eigen::Vector2d& v : e.phase_ranges) phase_ranges.push_back(Hex(v.data(), 2));
  for (double v : e.entropies) entropies.push_back(HexDouble(v));
  for (double v : e.flows) flows.push_back(HexDouble(v));
  for (const Eigen::Vector3d& v : e.eyes) eyes.push_back(Hex(v.data(), 3));
  for (const Eigen::Vector2d& v : e.angles) angles.push_back(Hex(v.data(), 2));
  for (const Pose5& p : e.switch_poses) {
    const Vector5d v = p.ToVector();
    switch_poses.push_back(Hex(v.data(), 5));
  }
  for (const Eigen::Vector3d& v : e.landmarks) landmarks.push_back(Hex(v.data(), 3));
  for (const RecentPose& p : c.recent) {
    recent.push_back({{"step", p.step}, {"cam_from_world", Rigid3ToJson(p.cam_from_world)}});
  }
  const Vector5d q = e.pose.ToVector();
  const Vector5d previous = e.previous_pose.ToVector();
  const Vector5d goal = e.goal.ToVector();
  return {{"format", "autotour tour checkpoint"},
          {"version", 3},
          {"next_step", e.next_step},
          {"explorer",
           {{"pose", Hex(q.data(), 5)},
            {"stalls_in_a_row", e.stalls_in_a_row},
            {"recovering_steps", e.recovering_steps},
            {"phase", control::ToString(e.phase)},
            {"phase_switches", e.phase_switches},
            {"in_phase", e.in_phase},
            {"max_seen", HexDouble(e.max_seen)},
            {"left_at", HexDouble(e.left_at)},
            {"entropies", entropies},
            {"flows", flows},
            {"eyes", eyes},
            {"angles", angles},
            {"switch_poses", switch_poses},
            {"landmarks", landmarks},
            {"landmarks_total", e.landmarks_total},
            {"velocity", Hex(e.velocity.data(), 5)},
            {"filtered_target", Hex(e.filtered_target.data(), 5)},
            {"last_direction", Hex(e.last_direction.data(), 5)},
            {"has_previous", e.has_previous},
            {"settling", e.settling},
            {"escape_floor", HexDouble(e.escape_floor)},
            {"coverage_bits", e.coverage_bits},
            {"phase_entropy_range", Hex(e.phase_entropy_range.data(), 2)},
            {"phase_ranges", phase_ranges},
            {"actual_flows", actual_flows},
            {"previous_pose", Hex(previous.data(), 5)},
            {"start_eye", Hex(e.start_eye.data(), 3)},
            {"has_goal", e.has_goal},
            {"goal", Hex(goal.data(), 5)},
            {"goals", e.goals},
            {"goals_reached", e.goals_reached},
            {"explored_mark_step", e.explored_mark_step},
            {"explored_mark_seen", e.explored_mark_seen}}},
          {"statistics", StatisticsToJson(c.statistics)},
          {"recent_poses", recent},
          {"control_seconds", HexDouble(c.control_seconds)},
          {"record_seconds", HexDouble(c.record_seconds)},
          {"sessions", c.sessions},
          {"options_hash", c.options_hash},
          {"scene", c.scene}};
}

Checkpoint CheckpointFromJson(const nlohmann::json& j, const std::string& w) {
  if (!j.is_object() || j.value("format", "") != "autotour tour checkpoint") {
    throw InputError("not an autotour checkpoint", w);
  }
  if (Int(j, "version", w) != 3) {
    throw InputError("unsupported checkpoint version (a tour started by another autotour version)",
                     w);
  }
  Checkpoint c;
  control::ExplorerState& e = c.explorer;
  e.next_step = Int(j, "next_step", w);
  const nlohmann::json& x = Key(j, "explorer", w);
  e.pose = Pose5::FromVector(HexVector<5>(Key(x, "pose", w), w));
  e.stalls_in_a_row = Int(x, "stalls_in_a_row", w);
  e.recovering_steps = Int(x, "recovering_steps", w);
  e.phase = PhaseFromJson(x, "phase", w);
  e.phase_switches = Int(x, "phase_switches", w);
  e.in_phase = Int(x, "in_phase", w);
  e.max_seen = Double(x, "max_seen", w);
  e.left_at = Double(x, "left_at", w);
  for (const auto& v : Key(x, "entropies", w)) e.entropies.push_back(ParseHexDouble(v, w));
  for (const auto& v : Key(x, "flows", w)) e.flows.push_back(ParseHexDouble(v, w));
  for (const auto& v : Key(x, "eyes", w)) e.eyes.push_back(HexVector<3>(v, w));
  for (const auto& v : Key(x, "angles", w)) e.angles.push_back(HexVector<2>(v, w));
  for (const auto& v : Key(x, "switch_poses", w))
    e.switch_poses.push_back(Pose5::FromVector(HexVector<5>(v, w)));
  for (const auto& v : Key(x, "landmarks", w)) e.landmarks.push_back(HexVector<3>(v, w));
  e.landmarks_total = Int(x, "landmarks_total", w);
  e.velocity = HexVector<5>(Key(x, "velocity", w), w);
  e.filtered_target = HexVector<5>(Key(x, "filtered_target", w), w);
  e.last_direction = HexVector<5>(Key(x, "last_direction", w), w);
  const nlohmann::json& has_previous = Key(x, "has_previous", w);
  if (!has_previous.is_boolean())
    throw InputError("checkpoint: 'has_previous' is not a boolean", w);
  e.has_previous = has_previous.get<bool>();
  e.settling = Int(x, "settling", w);
  e.escape_floor = Double(x, "escape_floor", w);
  {
    const nlohmann::json& bits = Key(x, "coverage_bits", w);
    if (!bits.is_string()) throw InputError("checkpoint: 'coverage_bits' is not a string", w);
    e.coverage_bits = bits.get<std::string>();
  }
  e.phase_entropy_range = HexVector<2>(Key(x, "phase_entropy_range", w), w);
  for (const auto& v : Key(x, "phase_ranges", w)) e.phase_ranges.push_back(HexVector<2>(v, w));
  for (const auto& v : Key(x, "actual_flows", w)) e.actual_flows.push_back(ParseHexDouble(v, w));
  e.previous_pose = Pose5::FromVector(HexVector<5>(Key(x, "previous_pose", w), w));
  e.start_eye = HexVector<3>(Key(x, "start_eye", w), w);
  const nlohmann::json& has_goal = Key(x, "has_goal", w);
  if (!has_goal.is_boolean()) throw InputError("checkpoint: 'has_goal' is not a boolean", w);
  e.has_goal = has_goal.get<bool>();
  e.goal = Pose5::FromVector(HexVector<5>(Key(x, "goal", w), w));
  e.goals = Int(x, "goals", w);
  e.goals_reached = Int(x, "goals_reached", w);
  e.explored_mark_step = Int(x, "explored_mark_step", w);
  e.explored_mark_seen = Int(x, "explored_mark_seen", w);
  c.statistics = StatisticsFromJson(Key(j, "statistics", w), w);
  for (const auto& p : Key(j, "recent_poses", w)) {
    c.recent.push_back({Int(p, "step", w), Rigid3FromJson(Key(p, "cam_from_world", w), w)});
  }
  c.control_seconds = Double(j, "control_seconds", w);
  c.record_seconds = Double(j, "record_seconds", w);
  c.sessions = Int(j, "sessions", w);
  const nlohmann::json& hash = Key(j, "options_hash", w);
  if (!hash.is_string()) throw InputError("checkpoint: 'options_hash' is not a string", w);
  c.options_hash = hash.get<std::string>();
  c.scene = Key(j, "scene", w);
  if (e.next_step < 0 || c.statistics.steps != e.next_step) {
    throw InputError("checkpoint: the step count and the statistics disagree", w);
  }
  return c;
}

Checkpoint ReadCheckpoint(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw InputError("cannot open the checkpoint (was the tour started by this version?)", path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw InputError("the checkpoint is not valid JSON", path);
  return CheckpointFromJson(j, path);
}

}  // namespace autotour::tour
