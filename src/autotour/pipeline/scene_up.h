#pragma once

// The up axis of a scan when none is given (`--up auto`, issue 19): the formats that fix it say
// so (LAS, LAZ, COPC and E57 are +Z by their specifications); for the others (PLY, PCD, text) it
// is estimated from the scan's planes (cloud/up_axis.h) on the LOD's top levels.

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "autotour/cloud/up_axis.h"
#include "autotour/control/auto_start.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/pipeline/open_scan.h"

namespace autotour::pipeline {

struct UpChoice {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // "convention (<format>)", "planes", "depth view" or "default" (+Z: no estimate was possible).
  std::string method;
  UpEstimate estimate;  // empty for a convention
  // summary.json's options.camera.up_auto and info's "up": method, up, angle to +Z, the modes.
  nlohmann::json Json() const;
  // One line for the log: "up (x, y, z) from <method>...".
  std::string Describe() const;
};

// The up axis of `scan` (its format's convention, or estimated from its points: every point
// without LOD, else the octree's top levels, at most kUpPoints).
inline constexpr std::size_t kUpPoints = 1'000'000;
// Below this UpEstimate::margin the choice is reported as uncertain.
inline constexpr double kUncertainUpMargin = 1.25;
UpChoice ChooseUp(const OpenedScan& scan, const UpOptions& options = {});

// What `autotour info` suggests: the up axis and the automatic start explore would choose with
// the default camera and options (the start is not found when no eye passes its tests: `why`).
struct TourSuggestion {
  UpChoice up;
  std::optional<control::StartChoice> start;
  std::string why;  // when there is no start
  nlohmann::json Json() const;
};
TourSuggestion SuggestTour(LoadedScene& scene);

}  // namespace autotour::pipeline
