#include "autotour/pipeline/scene_up.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "autotour/tour/config.h"

namespace autotour::pipeline {
namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

double DegreesFromZ(const Eigen::Vector3d& up) {
  return RadToDeg(std::acos(std::clamp(up.normalized().z(), -1.0, 1.0)));
}

}  // namespace

nlohmann::json UpChoice::Json() const {
  nlohmann::json j = {{"method", method}, {"up", Vec(up)}, {"degrees_from_z", DegreesFromZ(up)}};
  if (!estimate.modes.empty() || estimate.samples > 0) {
    nlohmann::json modes = nlohmann::json::array();
    for (const UpMode& m : estimate.modes) {
      modes.push_back({{"axis", Vec(m.axis)},
                       {"support", m.support},
                       {"floor", m.low_plane},
                       {"opposite", m.high_plane},
                       {"score", m.score}});
    }
    j["samples"] = estimate.samples;
    j["planar"] = estimate.planar;
    j["depth_view"] = estimate.depth_view;
    j["snapped"] = estimate.snapped;
    if (std::isfinite(estimate.margin)) j["margin"] = estimate.margin;
    j["modes"] = modes;
  }
  return j;
}

std::string UpChoice::Describe() const {
  std::string s =
      fmt::format("up ({:.3f}, {:.3f}, {:.3f}) from {}", up.x(), up.y(), up.z(), method);
  if (method == "planes" && !estimate.modes.empty()) {
    const UpMode& m = estimate.modes.front();
    s += fmt::format(" ({:.0f} % of {} planar patches, {:.0f} % of them at the floor)",
                     100.0 * m.support, estimate.planar, 100.0 * m.low_plane);
    if (estimate.snapped) s += ", the nearest axis";
    if (estimate.margin < kUncertainUpMargin) s += ", uncertain";
  }
  return s;
}

UpChoice ChooseUp(const OpenedScan& scan, const UpOptions& options) {
  UpChoice c;
  const std::string& format = scan.info.format;
  for (const char* f : {"las", "laz", "copc", "e57"}) {
    if (format.rfind(f, 0) == 0) {
      c.method = fmt::format("convention ({})", f);
      return c;
    }
  }
  if (scan.cloud && scan.cloud->size() <= kUpPoints) {
    c.estimate = EstimateUp(*scan.cloud, options);
  } else if (scan.octree) {
    c.estimate = EstimateUp(scan.octree->CoarseCloud(kUpPoints), options);
  } else if (scan.cloud) {
    // Every point without LOD: an even stride down to kUpPoints.
    PointCloud sub;
    sub.origin = scan.cloud->origin;
    const std::size_t stride = (scan.cloud->size() + kUpPoints - 1) / kUpPoints;
    for (std::size_t i = 0; i < scan.cloud->size(); i += stride) {
      sub.points.push_back(scan.cloud->points[i]);
    }
    c.estimate = EstimateUp(sub, options);
  }
  if (c.estimate.found) {
    c.up = c.estimate.up;
    c.method = c.estimate.method;
  } else {
    c.method = "default";
  }
  return c;
}

nlohmann::json TourSuggestion::Json() const {
  nlohmann::json j = {{"up", up.Json()}, {"start", nullptr}};
  if (start) {
    j["start"] = {{"eye", Vec(start->pose.eye)},
                  {"pan_deg", RadToDeg(start->pose.pan)},
                  {"tilt_deg", RadToDeg(start->pose.tilt)},
                  {"entropy", start->entropy},
                  {"entropy_median", start->entropy_median},
                  {"coverage", start->coverage}};
  } else {
    j["start_missing"] = why;
  }
  return j;
}

TourSuggestion SuggestTour(LoadedScene& scene) {
  TourSuggestion s;
  s.up = ChooseUp(scene.scan());
  Camera camera;
  camera.frame = CameraFrame::FromUp(s.up.up);
  const tour::TourConfig config;
  const control::Explorer explorer(scene.View(camera, config.obstacles), config.explorer);
  const control::StartChoice c = explorer.ChooseStart(control::AutoStartOptions{});
  if (c.found) {
    s.start = c;
  } else {
    s.why = c.eyes == 0 ? "no eye drawn in the scan's box is clear of every point and inside it"
                        : "no free eye sees the scan over 5 % of a view";
  }
  return s;
}

}  // namespace autotour::pipeline
