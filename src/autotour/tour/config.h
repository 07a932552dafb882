#pragma once

// Every option of an exploration run in one struct, TourConfig, and its JSON form: the config
// file of `autotour explore --config FILE`, the "options" of summary.json and --print-config.
//
// The JSON mirrors the option structs, one object per struct, keys = the field names:
//   { "mode": "alternate", "steps": 500, ...                      control::ExplorerOptions
//     "controller": { "flow": 3, ... },                            control::ControllerOptions
//     "entropy":    { "bins": 32, "spline": "cubic", ... },        features::EntropyOptions
//     "render":     { "splat_scale": 1.5, ... },                   render::RenderOptions
//     "obstacles":  { "radius": 1, "voxel": 0.05 },                features::ObstacleOptions
//     "spacing":    { "queries": 2000, "seed": 1 },                SpacingOptions (--seed)
//     "tour":       { "fps": 25, "frames": false, ... } }          tour::RecordingOptions
// Dotted keys ("controller.flow": 2) are accepted too. Unknown keys and values of the wrong type
// are InputErrors naming the key. Units are those of the library: scene units, radians, pixels,
// bits (degrees appear only on the command line). Comments (// and /* */) are allowed in files.

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/cloud/spacing.h"
#include "autotour/control/explorer.h"
#include "autotour/features/obstacle.h"
#include "autotour/tour/recorder.h"

namespace autotour::tour {

// Every option of a run.
struct TourConfig {
  // With controller, entropy and render inside; the tool's default of steps is a cap of 3000 (an
  // alternate tour ends by itself once the scan is explored).
  control::ExplorerOptions explorer = [] {
    control::ExplorerOptions o;
    o.steps = 3000;
    return o;
  }();
  features::ObstacleOptions obstacles;
  SpacingOptions spacing;      // the point-spacing estimate (splat size, LOD)
  RecordingOptions recording;  // what the recorder writes
  // True when every part's Check passes; otherwise false with "<section>: <reason>" in *why.
  bool Check(std::string* why) const;
};

// One option of TourConfig: its dotted key, unit, meaning, and how to read and write it.
struct ConfigOption {
  std::string key;   // e.g. "controller.flow"
  std::string unit;  // e.g. "px/step", "" when dimensionless, "max|min|alternate" for choices
  std::string help;
  std::function<nlohmann::json(const TourConfig&)> get;
  // Sets the option from a JSON value; InputError("option '<key>' must be ...", where) when the
  // type is wrong. Ranges are left to TourConfig::Check.
  std::function<void(const nlohmann::json&, TourConfig*, const std::string& where)> set;
};

// The table of every option, in print order.
const std::vector<ConfigOption>& ConfigOptions();

// The nested JSON object of a config (see the top of this file).
nlohmann::json ConfigToJson(const TourConfig& config);

// Applies the options present in `json` (an object, nested or dotted keys) to *config. Throws
// InputError("unknown option '<key>'", where) for a key that is no option.
void ApplyConfigJson(const nlohmann::json& json, TourConfig* config, const std::string& where);

// Parses the text of a JSON config (comments allowed); `where` names it in errors. Throws
// InputError(what, where) when it is not JSON or not a JSON object. Used by ReadConfigJson and by
// the fuzz target fuzz/config_fuzz.cc.
nlohmann::json ParseConfigJson(std::string_view text, const std::string& where);

// Reads a JSON config file (comments allowed). Throws InputError(what, path) when the file is
// unreadable or not a JSON object.
nlohmann::json ReadConfigJson(const std::string& path);

// Reads a JSON config file (comments allowed) and applies it to *config. Throws InputError(what,
// path) when the file is unreadable, not JSON, or has an unknown or mistyped option.
void ReadConfigFile(const std::string& path, TourConfig* config);

// The config as commented JSON (valid input for ReadConfigFile): each option's value, then a
// comment with its default, unit and meaning.
std::string FormatConfigWithComments(const TourConfig& config);

}  // namespace autotour::tour
