#pragma once

// report.html: one self-contained, offline HTML page about a tour (no scripts, no network, no
// external assets): the summary table, inline SVG plots drawn here (svg_plot.h) of the entropy
// over the steps with the phases shaded, the mean optical flow against its target, the obstacle
// count and cost, the step length; a top-down view of the trajectory over the scan's density
// map; a strip of frames; and every resolved option. Images are base64 PNG data URIs.

#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/control/explorer.h"
#include "autotour/tour/report_images.h"

namespace autotour::tour {

// What the report shows.
struct ReportInput {
  std::span<const control::StepRecord> records;       // the steps, in order
  nlohmann::json summary = nlohmann::json::object();  // summary.json's object
  std::vector<Thumbnail> thumbnails;                  // the frame strip, in step order
  const TopDownMap* map = nullptr;                    // optional background of the top-down plot
  const CoverageOverlay* coverage = nullptr;          // optional: the surface seen / not seen
  CameraFrame frame;                                  // world up (top-down axes, headings)
  double flow_target = 0.0;  // optical-flow target C, pixels (<= 0: none drawn)
  double fps = 25.0;         // for times in the captions
};

// The whole HTML page.
std::string RenderReportHtml(const ReportInput& input);

// The top-down plot alone (an <svg> element): the map, the path coloured by phase, headings,
// start and end.
std::string RenderTopDownSvg(const ReportInput& input, int width = 1000, int height = 680);

}  // namespace autotour::tour
