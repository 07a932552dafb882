#pragma once

// Small SVG line plots for the report (report.h): axes with "nice" ticks, polylines, shaded
// x-ranges (the entropy phases) and horizontal reference lines (the optical-flow target). The
// output is a self-contained <svg> element: no scripts, no external fonts or styles.

#include <optional>
#include <string>
#include <vector>

namespace autotour::tour {

// One polyline. Non-finite y values break the line.
struct PlotSeries {
  std::vector<double> x, y;
  std::string color = "#1f77b4";
  std::string label;  // legend entry ("" = none)
  double stroke_width = 1.5;
};

// A shaded x-range, [x0, x1] in data units.
struct PlotBand {
  double x0 = 0.0, x1 = 0.0;
  std::string color = "#dde7f3";
};

// A horizontal reference line at y (data units), dashed.
struct PlotLine {
  double y = 0.0;
  std::string color = "#d62728";
  std::string label;
};

// What to draw. Sizes in CSS pixels.
struct PlotSpec {
  std::string title;
  std::string x_label, y_label;
  int width = 1000, height = 220;
  std::vector<PlotSeries> series;
  std::vector<PlotBand> bands;
  std::vector<PlotLine> lines;
  std::vector<std::pair<std::string, std::string>> band_legend;  // (colour, label) entries
  std::optional<double> y_min, y_max;  // fixed y range (default: from the data, with 0 if near)
  // Series with more points than this are reduced to the minimum and maximum per bucket (the
  // envelope is kept, so no spike disappears).
  int max_points = 2000;
};

// "Nice" tick positions (1, 2, 5 x 10^k steps) covering [lo, hi] with about `target` ticks.
std::vector<double> NiceTicks(double lo, double hi, int target);

// Formats a tick label compactly (no trailing zeros; exponent form for very large/small values).
std::string FormatTick(double value);

// Min/max decimation of (x, y) to at most ~2 * buckets points, in order (see PlotSpec).
void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out);

// The <svg> element of a line plot.
std::string RenderLinePlot(const PlotSpec& spec);

// Escapes &, <, >, " and ' for HTML/SVG text and attributes.
std::string HtmlEscape(const std::string& text);

}  // namespace autotour::tour
