#include "autotour/tour/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "autotour/core/enum_names.h"
#include "autotour/core/error.h"

namespace autotour::tour {
namespace {

using nlohmann::json;

[[noreturn]] void WrongType(const std::string& key, const char* what, const json& value,
                            const std::string& where) {
  throw InputError(fmt::format("option '{}' must be {}, not {}", key, what, value.dump()), where);
}

// The option types. `access` is a generic lambda returning a reference to the field of a
// (const or mutable) TourConfig, e.g. [](auto& c) -> auto& { return c.explorer.steps; }.
template <typename Access>
ConfigOption Real(std::string key, std::string unit, std::string help, Access access) {
  ConfigOption o{key, std::move(unit), std::move(help), nullptr, nullptr};
  o.get = [access](const TourConfig& c) {
    const double v = access(c);
    return std::isinf(v) ? json(v > 0 ? "inf" : "-inf") : json(v);
  };
  o.set = [access, key](const json& v, TourConfig* c, const std::string& where) {
    if (v.is_string() && (v == "inf" || v == "-inf")) {
      access(*c) = (v == "inf" ? 1 : -1) * std::numeric_limits<double>::infinity();
    } else if (v.is_number()) {
      access(*c) = v.get<double>();
    } else {
      WrongType(key, "a number", v, where);
    }
  };
  return o;
}

template <typename Access>
ConfigOption Integer(std::string key, std::string unit, std::string help, Access access) {
  using T = std::remove_cvref_t<decltype(access(std::declval<TourConfig&>()))>;
  ConfigOption o{key, std::move(unit), std::move(help), nullptr, nullptr};
  o.get = [access](const TourConfig& c) { return json(access(c)); };
  o.set = [access, key](const json& v, TourConfig* c, const std::string& where) {
    if (!v.is_number_integer()) WrongType(key, "an integer", v, where);
    if constexpr (std::is_unsigned_v<T>) {
      if (v.is_number_unsigned()) {
        access(*c) = v.get<T>();
      } else {
        WrongType(key, "an integer >= 0", v, where);
      }
    } else {
      const std::int64_t x = v.get<std::int64_t>();
      if (x < std::numeric_limits<T>::min() || x > std::numeric_limits<T>::max()) {
        WrongType(key, "an integer in range", v, where);
      }
      access(*c) = static_cast<T>(x);
    }
  };
  return o;
}

template <typename Access>
ConfigOption Boolean(std::string key, std::string help, Access access) {
  ConfigOption o{key, "true|false", std::move(help), nullptr, nullptr};
  o.get = [access](const TourConfig& c) { return json(static_cast<bool>(access(c))); };
  o.set = [access, key](const json& v, TourConfig* c, const std::string& where) {
    if (!v.is_boolean()) WrongType(key, "true or false", v, where);
    access(*c) = v.get<bool>();
  };
  return o;
}

// An enum with the table of its names (the module's own, next to the enum: core/enum_names.h).
template <typename E, std::size_t N, typename Access>
ConfigOption Choice(std::string key, std::string help, const EnumName<E> (&names)[N],
                    Access access) {
  const std::string unit = JoinNames(names);
  ConfigOption o{key, unit, std::move(help), nullptr, nullptr};
  o.get = [access, &names](const TourConfig& c) {
    const char* name = NameOf(names, static_cast<E>(access(c)), nullptr);
    return name != nullptr ? json(name) : json(nullptr);
  };
  o.set = [access, key, &names, unit](const json& v, TourConfig* c, const std::string& where) {
    if (v.is_string()) {
      if (const std::optional<E> value = ValueOf(names, v.get<std::string>())) {
        access(*c) = *value;
        return;
      }
    }
    WrongType(key, ("one of " + unit).c_str(), v, where);
  };
  return o;
}

std::vector<ConfigOption> MakeOptions() {
  using control::Mode;
  using features::GradientFilter;
  using features::HessianTerms;
  using features::SplineOrder;
  std::vector<ConfigOption> o;
  // control::ExplorerOptions.
  o.push_back(Choice<Mode>(
      "mode", "entropy task: maximise, minimise, or alternate the two phases (Sec. 3.4)",
      control::kModeNames, [](auto& c) -> auto& { return c.explorer.mode; }));
  o.push_back(Integer(
      "steps", "steps", "control steps to run (--steps)",
      [](auto& c) -> auto& { return c.explorer.steps; }));
  o.push_back(Integer(
      "window", "steps", "convergence window of a maximisation phase",
      [](auto& c) -> auto& { return c.explorer.window; }));
  o.push_back(Real(
      "converge_bits", "bits",
      "entropy gain over the window below which a maximisation phase has converged",
      [](auto& c) -> auto& { return c.explorer.converge_bits; }));
  o.push_back(Integer(
      "settle_steps", "steps",
      "a converged maximisation phase first brings the camera to rest (flow below C/3 over the "
      "window, C/10 at the last step), for at most this many steps; 0 = switch at once",
      [](auto& c) -> auto& { return c.explorer.settle_steps; }));
  o.push_back(Integer(
      "patience", "windows",
      "a maximisation phase still moving at full speed converges only after this many windows",
      [](auto& c) -> auto& { return c.explorer.patience; }));
  o.push_back(Real(
      "leave_bits", "bits",
      "a minimisation phase ends when the entropy fell this far below the maximum it left",
      [](auto& c) -> auto& { return c.explorer.leave_bits; }));
  o.push_back(Integer(
      "max_min_steps", "steps", "longest minimisation phase",
      [](auto& c) -> auto& { return c.explorer.max_min_steps; }));
  o.push_back(Integer(
      "stall_window", "steps", "window of the stall test",
      [](auto& c) -> auto& { return c.explorer.stall_window; }));
  o.push_back(Real(
      "stall_distance", "scene units",
      "the eye moved less than this over the stall window: stalled",
      [](auto& c) -> auto& { return c.explorer.stall_distance; }));
  o.push_back(Real(
      "min_coverage", "fraction",
      "a minimisation phase ends when the scene covers less of the view",
      [](auto& c) -> auto& { return c.explorer.min_coverage; }));
  o.push_back(Real(
      "box_margin", "x diagonal", "the eye stays inside the scan's bounding box grown by this",
      [](auto& c) -> auto& { return c.explorer.box_margin; }));
  o.push_back(Real(
      "revisit_radius", "scene units",
      "alternate mode: converged maxima repel later maximisations within this radius, 0 = 15 % of "
      "the scan's diagonal",
      [](auto& c) -> auto& { return c.explorer.revisit_radius; }));
  o.push_back(Real(
      "revisit_weight", "bits per unit of V",
      "weight of the revisit repulsion in the obstacle row of Eq. 17, 0 = off (the paper)",
      [](auto& c) -> auto& { return c.explorer.revisit_weight; }));
  o.push_back(Integer(
      "revisit_memory", "maxima", "how many converged maxima the revisit repulsion remembers",
      [](auto& c) -> auto& { return c.explorer.revisit_memory; }));
  o.push_back(Choice<control::Style>(
      "style",
      "how the camera moves: fly (anywhere in free space, the paper) or walk (the eye within "
      "walk.low..walk.high above the floor beneath it) (--style)",
      control::kStyleNames, [](auto& c) -> auto& { return c.explorer.style; }));
  o.push_back(Real(
      "walk.low", "scene units", "walk style: the eye at least this far above the floor beneath it",
      [](auto& c) -> auto& { return c.explorer.walk.low; }));
  o.push_back(Real(
      "walk.high", "scene units", "walk style: the eye at most this far above the floor beneath it",
      [](auto& c) -> auto& { return c.explorer.walk.high; }));
  o.push_back(Real(
      "walk.step", "scene units",
      "walk style: a column's lowest surface at most this far above the main floor is the floor "
      "there",
      [](auto& c) -> auto& { return c.explorer.walk.step; }));
  o.push_back(Choice<control::Leave>(
      "leave",
      "alternate mode: how the leave phase (\"min\") leaves a converged maximum: heading for "
      "the free viewpoint that shows the most unseen surface, or minimising the entropy (the "
      "paper)",
      control::kLeaveNames, [](auto& c) -> auto& { return c.explorer.leave; }));
  o.push_back(Integer(
      "frontier.candidates", "eyes", "candidate viewpoints the frontier search scores (cube maps)",
      [](auto& c) -> auto& { return c.explorer.frontier.candidates; }));
  o.push_back(Real(
      "frontier.travel", "scene units",
      "farthest frontier goal from the eye, 0 = the coverage reach",
      [](auto& c) -> auto& { return c.explorer.frontier.travel; }));
  o.push_back(Integer(
      "frontier.face", "px", "side of a cube-map face the candidates are scored with",
      [](auto& c) -> auto& { return c.explorer.frontier.face; }));
  o.push_back(Real(
      "frontier.min_gain", "fraction",
      "a goal shows at least this fraction of the surface voxels unseen; none does: explored",
      [](auto& c) -> auto& { return c.explorer.frontier.min_gain; }));
  o.push_back(Real(
      "frontier.clearance", "x safety distance", "a goal eye keeps this far from every point",
      [](auto& c) -> auto& { return c.explorer.frontier.clearance; }));
  o.push_back(Real(
      "frontier.max_tilt_deg", "degrees", "a goal looks at most this far above or below level",
      [](auto& c) -> auto& { return c.explorer.frontier.max_tilt_deg; }));
  o.push_back(Integer(
      "frontier.max_steps", "steps", "longest leave phase heading for a goal",
      [](auto& c) -> auto& { return c.explorer.frontier.max_steps; }));
  o.push_back(Real(
      "frontier.overhead_steps", "steps",
      "what a goal costs besides the way there (a goal's score: unseen voxels per step)",
      [](auto& c) -> auto& { return c.explorer.frontier.overhead_steps; }));
  o.push_back(Integer(
      "explored_window", "steps",
      "alternate mode, frontier leave: the tour ends (explored) when the coverage gained less than "
      "explored_gain over a block of this many steps, 0 = never",
      [](auto& c) -> auto& { return c.explorer.explored_window; }));
  o.push_back(Real(
      "explored_gain", "fraction", "see explored_window (a fraction of the surface voxels)",
      [](auto& c) -> auto& { return c.explorer.explored_gain; }));
  o.push_back(Integer(
      "threads", "threads", "rendering threads, 0 = all (--threads)",
      [](auto& c) -> auto& { return c.explorer.threads; }));
  // control::ControllerOptions.
  o.push_back(Real(
      "controller.flow", "px/step", "mean optical flow C of step 2 (--flow)",
      [](auto& c) -> auto& { return c.explorer.controller.flow; }));
  o.push_back(Boolean(
      "controller.flow_off",
      "disable step 2 and the camera dynamics: raw step-1 steps bounded by max_step (--flow off)",
      [](auto& c) -> auto& { return c.explorer.controller.flow_off; }));
  o.push_back(Real(
      "controller.max_step", "scene units",
      "largest translation of one step (0 = bounded by the flow only)",
      [](auto& c) -> auto& { return c.explorer.controller.max_step; }));
  o.push_back(Real(
      "controller.max_turn", "rad", "largest rotation of one step",
      [](auto& c) -> auto& { return c.explorer.controller.max_turn; }));
  o.push_back(Real(
      "controller.obstacle_weight", "bits per unit of O", "weight of the obstacle row in Eq. 17",
      [](auto& c) -> auto& { return c.explorer.controller.obstacle_weight; }));
  o.push_back(Boolean(
      "controller.convexify",
      "shift an indefinite entropy Hessian until positive definite before Eq. 17 (modified Newton)",
      [](auto& c) -> auto& { return c.explorer.controller.convexify; }));
  o.push_back(Real(
      "controller.svd_threshold", "", "relative singular-value threshold of the pseudo-inverse",
      [](auto& c) -> auto& { return c.explorer.controller.svd_threshold; }));
  o.push_back(Real(
      "controller.safety_distance", "scene units",
      "the eye stays at least this far from every point",
      [](auto& c) -> auto& { return c.explorer.controller.safety_distance; }));
  o.push_back(Boolean(
      "controller.dynamics",
      "camera dynamics: each step moves the velocity towards the control law's step with bounded "
      "acceleration and turning (false: the paper's Eq. 24, every step as it comes)",
      [](auto& c) -> auto& { return c.explorer.controller.dynamics; }));
  o.push_back(Real(
      "controller.max_accel", "px/step^2",
      "largest change of the velocity from one step to the next, in image motion (RMS flow): "
      "bounds the change of speed and the turn of the direction",
      [](auto& c) -> auto& { return c.explorer.controller.max_accel; }));
  o.push_back(Real(
      "controller.smoothing", "fraction/step",
      "share of the gap between the velocity and the control law's step closed per step (0, 1]",
      [](auto& c) -> auto& { return c.explorer.controller.smoothing; }));
  // features::CoverageOptions.
  o.push_back(Real(
      "coverage.voxel", "scene units",
      "voxel side of the coverage map of the scan's surface, 0 = 1/100 of the scan's diagonal",
      [](auto& c) -> auto& { return c.explorer.coverage.voxel; }));
  o.push_back(Real(
      "coverage.reach", "scene units",
      "a surface voxel counts as seen from at most this far, 0 = 45 % of the scan's diagonal",
      [](auto& c) -> auto& { return c.explorer.coverage.reach; }));
  // features::EntropyOptions.
  o.push_back(Integer(
      "entropy.bins", "bins", "histogram bins Nc over 0..255 (Eq. 2)",
      [](auto& c) -> auto& { return c.explorer.entropy.bins; }));
  o.push_back(Choice<SplineOrder>(
      "entropy.spline", "B-spline kernel of the histogram", features::kSplineOrderNames,
      [](auto& c) -> auto& { return c.explorer.entropy.spline; }));
  o.push_back(Real(
      "entropy.blur_sigma", "px", "Gaussian pre-blur of the luminance (0 = none)",
      [](auto& c) -> auto& { return c.explorer.entropy.blur_sigma; }));
  o.push_back(Choice<GradientFilter>(
      "entropy.filter", "image derivative stencil", features::kGradientFilterNames,
      [](auto& c) -> auto& { return c.explorer.entropy.filter; }));
  o.push_back(Choice<HessianTerms>(
      "entropy.hessian", "terms of Eq. 11-12 kept in the Hessian", features::kHessianTermsNames,
      [](auto& c) -> auto& { return c.explorer.entropy.hessian; }));
  o.push_back(Integer(
      "entropy.border", "px", "pixels left out at each image side (-1 = the blur radius)",
      [](auto& c) -> auto& { return c.explorer.entropy.border; }));
  o.push_back(Integer(
      "entropy.occluder_radius", "px",
      "L_u uses the nearest depth within this radius (-1 = 2 blur_sigma)",
      [](auto& c) -> auto& { return c.explorer.entropy.occluder_radius; }));
  // render::RenderOptions (threads: see "threads"; the explorer renders pinhole views).
  o.push_back(Real(
      "render.splat_scale", "x spacing", "splat side as a multiple of the point spacing",
      [](auto& c) -> auto& { return c.explorer.render.splat_scale; }));
  o.push_back(Integer(
      "render.max_splat_px", "px", "cap on the splat side",
      [](auto& c) -> auto& { return c.explorer.render.max_splat_px; }));
  o.push_back(Real(
      "render.depth_band", "x depth", "relative depth offset at a splat's rim",
      [](auto& c) -> auto& { return c.explorer.render.depth_band; }));
  o.push_back(Real(
      "render.see_through_band", "x depth", "see-through removal threshold (0 = off)",
      [](auto& c) -> auto& { return c.explorer.render.see_through_band; }));
  o.push_back(Integer(
      "render.fill_levels", "levels", "pull-push hole-filling levels (0 = off)",
      [](auto& c) -> auto& { return c.explorer.render.fill_levels; }));
  o.push_back(Real(
      "render.near", "scene units", "points closer than this are not drawn",
      [](auto& c) -> auto& { return c.explorer.render.near; }));
  o.push_back(Real(
      "render.far", "scene units", "nor farther than this (\"inf\" = no limit)",
      [](auto& c) -> auto& { return c.explorer.render.far; }));
  // render::LodOptions (the LOD octree; --no-lod renders every point instead).
  o.push_back(Integer(
      "lod.point_budget", "points",
      "most points drawn per frame from the LOD octree (0: 16 per image pixel)",
      [](auto& c) -> auto& { return c.explorer.lod.point_budget; }));
  o.push_back(Real(
      "lod.min_spacing_px", "px",
      "refine an octree node while its spacing projects wider than this",
      [](auto& c) -> auto& { return c.explorer.lod.min_spacing_px; }));
  // features::ObstacleOptions.
  o.push_back(Real(
      "obstacles.radius", "scene units", "points closer than this to the eye are obstacles",
      [](auto& c) -> auto& { return c.obstacles.radius; }));
  o.push_back(Real(
      "obstacles.voxel", "scene units",
      "voxel size obstacles are grouped into (0 = every point counts)",
      [](auto& c) -> auto& { return c.obstacles.voxel; }));
  // SpacingOptions.
  o.push_back(Integer(
      "spacing.queries", "points", "query points of the spacing estimate",
      [](auto& c) -> auto& { return c.spacing.queries; }));
  o.push_back(Integer(
      "spacing.seed", "", "seed of the spacing estimate's sample (--seed)",
      [](auto& c) -> auto& { return c.spacing.seed; }));
  // tour::RecordingOptions.
  o.push_back(Real(
      "tour.fps", "frames/s", "trajectory time t = step / fps, and the video's frame rate",
      [](auto& c) -> auto& { return c.recording.fps; }));
  o.push_back(Boolean(
      "tour.frames", "write frames/NNNNNN.png (--frames)",
      [](auto& c) -> auto& { return c.recording.frames; }));
  o.push_back(Boolean(
      "tour.video", "encode tour.mp4 with ffmpeg (--video)",
      [](auto& c) -> auto& { return c.recording.video; }));
  o.push_back(Boolean(
      "tour.report", "write report.html (--report)",
      [](auto& c) -> auto& { return c.recording.report; }));
  o.push_back(Integer(
      "tour.summary_every", "steps", "steps between rewrites of summary.json",
      [](auto& c) -> auto& { return c.recording.summary_every; }));
  o.push_back(Integer(
      "tour.thumbnails", "frames", "frames in the report's strip",
      [](auto& c) -> auto& { return c.recording.thumbnails; }));
  o.push_back(Integer(
      "tour.video_crf", "", "x264 constant rate factor (0 lossless .. 51)",
      [](auto& c) -> auto& { return c.recording.video_crf; }));
  return o;
}

const ConfigOption* FindOption(const std::string& key) {
  for (const ConfigOption& o : ConfigOptions()) {
    if (o.key == key) return &o;
  }
  return nullptr;
}

bool IsSection(const std::string& key) {
  for (const ConfigOption& o : ConfigOptions()) {
    if (o.key.size() > key.size() && o.key.compare(0, key.size(), key) == 0 &&
        o.key[key.size()] == '.') {
      return true;
    }
  }
  return false;
}

void Apply(const json& j, const std::string& prefix, TourConfig* config, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (const ConfigOption* o = FindOption(key)) {
      o->set(it.value(), config, where);
    } else if (IsSection(key) && it.value().is_object()) {
      Apply(it.value(), key, config, where);
    } else if (IsSection(key)) {
      throw InputError(fmt::format("option section '{}' must be an object", key), where);
    } else {
      throw InputError(fmt::format("unknown option '{}'", key), where);
    }
  }
}

}  // namespace

bool TourConfig::Check(std::string* why) const {
  std::string reason;
  const auto fail = [&](const char* section) {
    if (why != nullptr) *why = std::string(section) + ": " + reason;
    return false;
  };
  if (!explorer.Check(&reason)) return fail("explorer");
  if (!obstacles.Check(&reason)) return fail("obstacles");
  if (spacing.queries < 1) {
    reason = "queries must be >= 1";
    return fail("spacing");
  }
  if (!recording.Check(&reason)) return fail("tour");
  return true;
}

const std::vector<ConfigOption>& ConfigOptions() {
  static const std::vector<ConfigOption> options = MakeOptions();
  return options;
}

nlohmann::json ConfigToJson(const TourConfig& config) {
  json j = json::object();
  for (const ConfigOption& o : ConfigOptions()) {
    std::string pointer(1, '/');
    pointer.append(o.key);
    std::replace(pointer.begin(), pointer.end(), '.', '/');
    j[json::json_pointer(pointer)] = o.get(config);
  }
  return j;
}

void ApplyConfigJson(const nlohmann::json& j, TourConfig* config, const std::string& where) {
  if (!j.is_object()) throw InputError("a config must be a JSON object", where);
  Apply(j, "", config, where);
}

nlohmann::json ParseConfigJson(std::string_view text, const std::string& where) {
  json j;
  try {
    j = json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    // parse_error, and also out_of_range for a number beyond double ("1e400"), found by
    // fuzz/config_fuzz: catching only parse_error let it escape as an unknown exception.
    std::string what = e.what();
    if (const std::size_t p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    throw InputError("config is not valid JSON: " + what, where);
  }
  if (!j.is_object()) throw InputError("a config must be a JSON object", where);
  return j;
}

nlohmann::json ReadConfigJson(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open the config file", path);
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError("cannot read the config file", path);
  return ParseConfigJson(text.str(), path);
}

void ReadConfigFile(const std::string& path, TourConfig* config) {
  ApplyConfigJson(ReadConfigJson(path), config, path);
}

std::string FormatConfigWithComments(const TourConfig& config) {
  const TourConfig defaults;
  std::ostringstream out;
  out << "// autotour explore options: value, then // default, unit: meaning.\n"
         "// Save as a file and pass it with --config FILE (comments are allowed; command-line\n"
         "// flags override it). Units: scene units of the file, radians, pixels, bits.\n{\n";
  const std::vector<ConfigOption>& options = ConfigOptions();
  std::string section;  // the object currently open ("" = top level)
  for (std::size_t i = 0; i < options.size(); ++i) {
    const ConfigOption& o = options[i];
    const std::size_t dot = o.key.find('.');
    const std::string s = dot == std::string::npos ? "" : o.key.substr(0, dot);
    const std::string name = dot == std::string::npos ? o.key : o.key.substr(dot + 1);
    if (s != section) {
      if (!section.empty()) out << "  },\n";
      if (!s.empty()) out << "  \"" << s << "\": {\n";
      section = s;
    }
    const std::string indent = section.empty() ? "  " : "    ";
    // Is this the last entry of its object? Then no comma.
    const bool last_in_object = i + 1 == options.size() || [&] {
      const std::string& next = options[i + 1].key;
      const std::size_t nd = next.find('.');
      return (nd == std::string::npos ? "" : next.substr(0, nd)) != section;
    }();
    const bool last_overall = i + 1 == options.size();
    std::string line = indent + json(name).dump() + ": " + o.get(config).dump();
    if (section.empty() ? !last_overall : !last_in_object) line += ",";
    const std::size_t pad = line.size() < 44 ? 44 - line.size() : 1;
    out << line << std::string(pad, ' ') << "// default " << o.get(defaults).dump();
    if (!o.unit.empty()) out << ", " << o.unit;
    out << ": " << o.help << "\n";
  }
  if (!section.empty()) out << "  }\n";
  out << "}\n";
  return out.str();
}

}  // namespace autotour::tour
