#include "autotour/tour/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "autotour/tour/svg_plot.h"

namespace autotour::tour {
namespace {

// Colours: the maximisation phase blue, the minimisation phase orange (lines and bands).
constexpr const char* kMaxColor = "#1f77b4";
constexpr const char* kMinColor = "#e8710a";
constexpr const char* kMinBand = "#fbe3cf";

// A JSON value as short text (numbers with 6 significant digits).
std::string Text(const nlohmann::json& v) {
  if (v.is_null()) return "–";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number_float()) return fmt::format("{:.6g}", v.get<double>());
  if (v.is_array()) {
    std::string s = "(";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Text(v[i]);
    return s + ")";
  }
  return v.dump();
}

// A number with 4 significant digits (the headline cards).
std::string Short(const nlohmann::json& v) {
  return v.is_number_float() ? fmt::format("{:.4g}", v.get<double>()) : Text(v);
}

// value of summary[a][b]... or null.
nlohmann::json Get(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* p = &j;
  for (const char* key : path) {
    if (!p->is_object() || !p->contains(key)) return nullptr;
    p = &(*p)[key];
  }
  return *p;
}

// Flattens nested objects into (dotted key, value) rows.
void Flatten(const nlohmann::json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>* rows) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      Flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), rows);
    }
  } else {
    rows->emplace_back(prefix, Text(j));
  }
}

std::string Row(const std::string& key, const std::string& value) {
  return fmt::format("<tr><th>{}</th><td>{}</td></tr>\n", HtmlEscape(key), HtmlEscape(value));
}

// What the "min" phase is: with --mode alternate and the frontier leave (docs/control.md,
// "Coverage") it heads for unseen surface; else it minimises the entropy (the paper).
bool FrontierLeave(const nlohmann::json& summary) {
  const nlohmann::json* o = summary.contains("options") ? &summary["options"] : nullptr;
  return o != nullptr && o->is_object() && o->value("mode", std::string()) == "alternate" &&
         o->value("leave", std::string()) == "frontier";
}

// The shaded minimisation phases: one band per run of consecutive kMin steps.
std::vector<PlotBand> MinPhaseBands(std::span<const control::StepRecord> records) {
  std::vector<PlotBand> bands;
  for (std::size_t i = 0; i < records.size(); ++i) {
    if (records[i].phase != control::Phase::kMin) continue;
    std::size_t j = i;
    while (j + 1 < records.size() && records[j + 1].phase == control::Phase::kMin) ++j;
    bands.push_back({records[i].step - 0.5, records[j].step + 0.5, kMinBand});
    i = j;
  }
  return bands;
}

// One series of a StepRecord field over the steps.
template <typename F>
PlotSeries Series(std::span<const control::StepRecord> records, F field, const char* color,
                  const std::string& label = {}) {
  PlotSeries s;
  s.color = color;
  s.label = label;
  s.x.reserve(records.size());
  s.y.reserve(records.size());
  for (const control::StepRecord& r : records) {
    s.x.push_back(r.step);
    s.y.push_back(static_cast<double>(field(r)));
  }
  return s;
}

constexpr const char* kStyle = R"css(
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0;
       background: #f4f5f7; color: #222; }
main { max-width: 1060px; margin: 0 auto; padding: 18px 24px 40px; }
h1 { font-size: 22px; margin: 8px 0 2px; }
h2 { font-size: 16px; margin: 26px 0 8px; border-bottom: 1px solid #ccd; padding-bottom: 3px; }
.sub { color: #555; font-size: 13px; margin-bottom: 10px; word-break: break-all; }
.badge { display: inline-block; padding: 2px 9px; border-radius: 10px; font-size: 12px;
         font-weight: bold; color: #fff; vertical-align: middle; margin-left: 8px; }
.ok { background: #2e7d32; } .warn { background: #d9822b; } .run { background: #777; }
.cards { display: flex; flex-wrap: wrap; gap: 10px; }
.card { background: #fff; border: 1px solid #dde; border-radius: 6px; padding: 8px 12px;
        min-width: 120px; }
.card .v { font-size: 19px; font-weight: bold; } .card .k { font-size: 11px; color: #666; }
table { border-collapse: collapse; background: #fff; font-size: 12.5px; }
th, td { text-align: left; padding: 3px 10px; border-bottom: 1px solid #eee; vertical-align: top; }
th { color: #444; font-weight: 600; white-space: nowrap; }
.tables { display: flex; gap: 18px; flex-wrap: wrap; align-items: flex-start; }
svg.plot { background: #fff; border: 1px solid #dde; border-radius: 4px; display: block;
           margin-bottom: 10px; }
.strip { display: flex; flex-wrap: wrap; gap: 8px; }
figure { margin: 0; background: #fff; border: 1px solid #dde; padding: 4px; border-radius: 4px; }
figure img { display: block; width: 160px; height: auto; image-rendering: auto; }
figcaption { font-size: 11px; color: #555; text-align: center; margin-top: 2px; }
details { margin-top: 8px; } summary { cursor: pointer; color: #246; }
.note { font-size: 12px; color: #555; }
)css";

}  // namespace

std::string RenderTopDownSvg(const ReportInput& input, int width, int height) {
  const std::span<const control::StepRecord> records = input.records;
  const Eigen::Vector3d f0 = input.frame.f0, l0 = input.frame.l0;
  double a_lo = std::numeric_limits<double>::infinity(), a_hi = -a_lo, b_lo = a_lo, b_hi = -a_lo;
  const auto include = [&](double a, double b) {
    a_lo = std::min(a_lo, a), a_hi = std::max(a_hi, a), b_lo = std::min(b_lo, b),
    b_hi = std::max(b_hi, b);
  };
  const bool has_map = input.map != nullptr && input.map->width > 0;
  if (has_map) {
    include(input.map->a_min, input.map->b_min);
    include(input.map->a_max(), input.map->b_max());
  }
  for (const control::StepRecord& r : records) include(r.pose.eye.dot(f0), r.pose.eye.dot(l0));
  if (!std::isfinite(a_lo)) a_lo = b_lo = 0, a_hi = b_hi = 1;
  const double pad = 0.04 * std::max({a_hi - a_lo, b_hi - b_lo, 1e-6});
  a_lo -= pad, a_hi += pad, b_lo -= pad, b_hi += pad;
  constexpr double kLeft = 56, kBottom = 36, kTop = 46, kRight = 12;
  const double pw = width - kLeft - kRight, ph = height - kTop - kBottom;
  const double scale = std::min(pw / (a_hi - a_lo), ph / (b_hi - b_lo));
  const double ox = kLeft + 0.5 * (pw - scale * (a_hi - a_lo));
  const double oy = kTop + 0.5 * (ph - scale * (b_hi - b_lo));
  const auto sx = [&](double a) { return ox + (a - a_lo) * scale; };
  const auto sy = [&](double b) { return oy + (b_hi - b) * scale; };

  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"topdown\" class=\"plot\" width=\"{0}\" "
      "height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" font-size=\"11\">\n"
      "<title>Trajectory seen from above</title>\n",
      width, height);
  svg += fmt::format(
      "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
      "fill=\"#fff\" stroke=\"#999\"/>\n",
      sx(a_lo), sy(b_hi), scale * (a_hi - a_lo), scale * (b_hi - b_lo));
  // A raster on the (a, b) plane, from (a_min, b_min) to (a_max, b_max), stretched over the plot.
  const auto grid_image = [&](const char* cls, const char* style, double a_min, double b_min,
                              double a_max, double b_max, const std::string& uri) {
    svg += fmt::format(
        "<image class=\"{}\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
        "preserveAspectRatio=\"none\"{} href=\"{}\"/>\n",
        cls, sx(a_min), sy(b_max), scale * (a_max - a_min), scale * (b_max - b_min), style, uri);
  };
  if (has_map) {
    const TopDownMap& m = *input.map;
    grid_image("density", "", m.a_min, m.b_min, m.a_max(), m.b_max(),
               PngDataUri(m.width, m.height, 1, m.grey.data()));
  }
  if (input.coverage != nullptr && input.coverage->width > 0) {
    const CoverageOverlay& c = *input.coverage;
    grid_image("coverage", " style=\"image-rendering:pixelated\"", c.a_min, c.b_min, c.a_max(),
               c.b_max(), PngDataUri(c.width, c.height, 4, c.rgba.data()));
  }
  // Ticks on both axes, in scene units.
  for (double t : NiceTicks(a_lo, a_hi, 8)) {
    svg += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#999\"/>"
        "<text x=\"{0:.1f}\" y=\"{3:.1f}\" text-anchor=\"middle\" fill=\"#444\">{4}</text>\n",
        sx(t), sy(b_lo), sy(b_lo) + 4, sy(b_lo) + 16, FormatTick(t));
  }
  for (double t : NiceTicks(b_lo, b_hi, 8)) {
    svg += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#999\"/>"
        "<text x=\"{3:.1f}\" y=\"{4:.1f}\" text-anchor=\"end\" fill=\"#444\">{5}</text>\n",
        sx(a_lo) - 4, sy(t), sx(a_lo), sx(a_lo) - 6, sy(t) + 4, FormatTick(t));
  }
  const auto axis_name = [](const Eigen::Vector3d& v) -> std::string {
    for (int i = 0; i < 3; ++i) {
      if (std::abs(std::abs(v[i]) - 1.0) < 1e-9)
        return std::string(v[i] > 0 ? "+" : "-") + "XYZ"[i];
    }
    return fmt::format("({:.3g}, {:.3g}, {:.3g})", v.x(), v.y(), v.z());
  };
  svg += fmt::format(
      "<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\" fill=\"#444\">world {} "
      "(scene units)</text>\n",
      kLeft + pw / 2, height - 4, axis_name(f0));
  svg += fmt::format(
      "<text transform=\"translate(13,{:.1f}) rotate(-90)\" text-anchor=\"middle\" "
      "fill=\"#444\">world {}</text>\n",
      kTop + ph / 2, axis_name(l0));
  svg += fmt::format(
      "<text x=\"{}\" y=\"17\" font-size=\"13\" font-weight=\"bold\" fill=\"#222\">"
      "Trajectory from above (looking along {}{})</text>\n",
      kLeft, "-up = ", axis_name(-input.frame.up));
  // The path, one polyline per run of one phase (consecutive runs share their end point).
  for (std::size_t i = 0; i < records.size();) {
    std::size_t j = i;
    while (j + 1 < records.size() && records[j + 1].phase == records[i].phase) ++j;
    std::string points;
    for (std::size_t k = i; k <= std::min(j + 1, records.size() - 1); ++k) {
      points += fmt::format("{:.1f},{:.1f} ", sx(records[k].pose.eye.dot(f0)),
                            sy(records[k].pose.eye.dot(l0)));
    }
    svg += fmt::format(
        "<polyline class=\"path\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\" "
        "stroke-linejoin=\"round\" points=\"{}\"/>\n",
        records[i].phase == control::Phase::kMax ? kMaxColor : kMinColor, points);
    i = j + 1;
  }
  // Headings (the horizontal view direction), about 24 along the path.
  if (!records.empty()) {
    const std::size_t every = std::max<std::size_t>(1, records.size() / 24);
    const double len = 16.0;  // pixels
    for (std::size_t k = 0; k < records.size(); k += every) {
      const control::StepRecord& r = records[k];
      const double x = sx(r.pose.eye.dot(f0)), y = sy(r.pose.eye.dot(l0));
      svg += fmt::format(
          "<line class=\"heading\" x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" "
          "y2=\"{:.1f}\" stroke=\"#2a9d8f\" stroke-width=\"1.3\"/>\n",
          x, y, x + len * std::cos(r.pose.pan), y - len * std::sin(r.pose.pan));
    }
    const control::StepRecord& first = records.front();
    const control::StepRecord& last = records.back();
    svg += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"5\" fill=\"#2e7d32\" stroke=\"#fff\"/>\n",
        sx(first.pose.eye.dot(f0)), sy(first.pose.eye.dot(l0)));
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"9\" height=\"9\" fill=\"#c62828\" "
        "stroke=\"#fff\"/>\n",
        sx(last.pose.eye.dot(f0)) - 4.5, sy(last.pose.eye.dot(l0)) - 4.5);
  }
  // Legend, under the title.
  const double lx = kLeft;
  svg += fmt::format(
      "<g font-size=\"11\" fill=\"#333\"><line x1=\"{0:.0f}\" y1=\"32\" x2=\"{1:.0f}\" y2=\"32\" "
      "stroke=\"{2}\" stroke-width=\"2\"/><text x=\"{3:.0f}\" y=\"36\">maximisation</text>"
      "<line x1=\"{4:.0f}\" y1=\"32\" x2=\"{5:.0f}\" y2=\"32\" stroke=\"{6}\" stroke-width=\"2\"/>"
      "<text x=\"{7:.0f}\" y=\"36\">{15}</text><line x1=\"{8:.0f}\" y1=\"32\" "
      "x2=\"{9:.0f}\" "
      "y2=\"32\" stroke=\"#2a9d8f\"/><text x=\"{10:.0f}\" y=\"36\">heading (view direction)</text>"
      "<circle cx=\"{11:.0f}\" cy=\"32\" r=\"4\" fill=\"#2e7d32\"/><text x=\"{12:.0f}\" "
      "y=\"36\">start</text>"
      "<rect x=\"{13:.0f}\" y=\"28\" width=\"8\" height=\"8\" fill=\"#c62828\"/><text "
      "x=\"{14:.0f}\" "
      "y=\"36\">end</text></g>\n",
      lx, lx + 16, kMaxColor, lx + 20, lx + 100, lx + 116, kMinColor, lx + 120, lx + 200, lx + 216,
      lx + 220, lx + 370, lx + 377, lx + 420, lx + 432,
      FrontierLeave(input.summary) ? "leave" : "minimisation");
  svg += "</svg>\n";
  return svg;
}

std::string RenderReportHtml(const ReportInput& input) {
  const nlohmann::json& s = input.summary;
  const std::span<const control::StepRecord> records = input.records;
  const std::string termination = Text(Get(s, {"termination"}));
  const bool finished = Get(s, {"finished"}) == true;
  const bool interrupted = Get(s, {"interrupted"}) == true;
  const std::string scene_path = Text(Get(s, {"scene", "path"}));

  std::string html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  html += fmt::format("<title>autotour report — {}</title>\n", HtmlEscape(scene_path));
  html += fmt::format("<style>{}</style>\n</head>\n<body>\n<main>\n", kStyle);
  const char* badge_class = finished && !interrupted   ? "ok"
                            : termination == "running" ? "run"
                                                       : "warn";
  html +=
      fmt::format("<h1>autotour tour report<span class=\"badge {}\">{}</span></h1>\n", badge_class,
                  HtmlEscape(finished && !interrupted ? "finished: " + termination
                             : interrupted            ? "interrupted: " + termination
                                                      : termination));
  html += fmt::format("<div class=\"sub\">{} · started {} · updated {}</div>\n",
                      HtmlEscape(scene_path), HtmlEscape(Text(Get(s, {"started_at"}))),
                      HtmlEscape(Text(Get(s, {"updated_at"}))));

  // Headline numbers.
  const auto card = [](const std::string& value, const std::string& key) {
    return fmt::format(
        "<div class=\"card\"><div class=\"v\">{}</div><div class=\"k\">{}</div></div>\n",
        HtmlEscape(value), HtmlEscape(key));
  };
  html += "<section id=\"summary\"><div class=\"cards\">\n";
  html += card(fmt::format("{} / {}", Text(Get(s, {"steps"})), Text(Get(s, {"planned_steps"}))),
               "steps done / planned");
  html += card(Short(Get(s, {"steps_per_second"})), "steps per second (control loop)");
  html += card(Short(Get(s, {"load_seconds"})) + " s", "loading the scene");
  html += card(fmt::format("{} → {}", Short(Get(s, {"statistics", "entropy", "first"})),
                           Short(Get(s, {"statistics", "entropy", "last"}))),
               "entropy first → last, bits");
  html += card(Short(Get(s, {"statistics", "distance"})), "path length, scene units");
  html += card(Text(Get(s, {"phase_switches"})), "phase switches");
  {
    // Smoothness (docs/control.md, "Smooth motion"): turn-backs as percentages.
    const auto percent = [&](const char* key) {
      const nlohmann::json& v = Get(s, {"smoothness", key});
      return v.is_number() ? fmt::format("{:.1f} %", 100.0 * v.get<double>()) : std::string("-");
    };
    html += card(percent("eye_turn_back") + " / " + percent("view_turn_back"),
                 "moves turning back: eye / view direction");
    html += card(Short(Get(s, {"smoothness", "flow_cosine_median"})),
                 "successive flow fields, median cosine");
    const nlohmann::json& seen = Get(s, {"statistics", "surface_seen"});
    html += card(
        seen.is_number() ? fmt::format("{:.1f} %", 100.0 * seen.get<double>()) : std::string("-"),
        "of the scan's surface seen");
  }
  html += "</div>\n";

  // Tables: run and scene.
  html += "<h2>Summary</h2>\n<div class=\"tables\">\n<table>\n";
  html += Row("termination", termination);
  html += Row("interrupted", Text(Get(s, {"interrupted"})));
  for (const char* key : {"steps", "planned_steps", "steps_per_second", "control_seconds",
                          "record_seconds", "load_seconds", "phase_switches"}) {
    html += Row(key, Text(Get(s, {key})));
  }
  std::vector<std::pair<std::string, std::string>> stats;
  Flatten(Get(s, {"statistics"}), "", &stats);
  for (const auto& [k, v] : stats) html += Row(k, v);
  std::vector<std::pair<std::string, std::string>> smooth;
  Flatten(Get(s, {"smoothness"}), "smoothness", &smooth);
  for (const auto& [k, v] : smooth) html += Row(k, v);
  html += "</table>\n<table>\n";
  std::vector<std::pair<std::string, std::string>> scene;
  Flatten(Get(s, {"scene"}), "scene", &scene);
  for (const auto& [k, v] : scene) html += Row(k, v);
  std::vector<std::pair<std::string, std::string>> files;
  Flatten(Get(s, {"files"}), "files", &files);
  for (const auto& [k, v] : files) html += Row(k, v);
  html += "</table>\n</div>\n</section>\n";

  // Plots over the steps.
  const std::vector<PlotBand> bands = MinPhaseBands(records);
  const std::vector<std::pair<std::string, std::string>> band_legend = {
      {kMinBand,
       FrontierLeave(s) ? "leave phase (heading for unseen surface)" : "minimisation phase"}};
  html += "<h2>Over the tour</h2>\n<section id=\"plots\">\n";
  {
    PlotSpec p;
    p.title = "Photometric entropy of the view";
    p.y_label = "bits";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.entropy; }, kMaxColor, "entropy"));
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"entropy-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title = "Mean optical flow to the next view";
    p.y_label = "pixels";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.flow_mean; }, "#6a3d9a", "flow"));
    if (input.flow_target > 0) p.lines.push_back({input.flow_target, "#d62728", "target C"});
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"flow-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title =
        "Smoothness: cosine of successive optical-flow fields (1 = the image keeps moving the same "
        "way)";
    p.y_label = "cosine";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.flow_cosine; }, "#1f78b4", "flow-field cosine"));
    p.lines.push_back({0.0, "#999999", "0: the image moves back"});
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"smoothness-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title = "Coverage: the scan's surface seen so far (voxels within the reach)";
    p.y_label = "% of the surface";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return 100.0 * r.surface_seen; }, "#33a02c", "surface seen"));
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"coverage-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title = "Obstacles: scan points within the radius";
    p.y_label = "points";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.obstacles; }, "#8c564b", "points"));
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"obstacles-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title = "Obstacle cost O";
    p.y_label = "O";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.obstacle_cost; }, "#c62828", "cost"));
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"obstacle-cost-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  {
    PlotSpec p;
    p.title = "Step length and nearest obstacle";
    p.y_label = "scene units";
    p.x_label = "step";
    p.series.push_back(Series(
        records, [](const auto& r) { return r.step_length; }, "#2a9d8f", "step length"));
    p.series.push_back(Series(
        records, [](const auto& r) { return r.nearest_obstacle; }, "#999999", "nearest obstacle"));
    p.series.push_back(Series(
        records, [](const auto& r) { return r.above_floor; }, "#8e44ad", "eye above the floor"));
    p.bands = bands;
    p.band_legend = band_legend;
    html += "<div id=\"step-plot\">" + RenderLinePlot(p) + "</div>\n";
  }
  html += "</section>\n";

  html += "<h2>Path</h2>\n<section id=\"path\">\n" + RenderTopDownSvg(input) +
          (input.map != nullptr && input.map->width > 0
               ? "<div class=\"note\">Background: scan point density seen from above (darker = "
                 "more points, log scale).</div>\n"
               : "<div class=\"note\">No density map of the scan.</div>\n") +
          (input.coverage != nullptr && input.coverage->width > 0
               ? "<div class=\"note\">Tint: the scan's surface the tour saw (green) and did not "
                 "see (red), "
                 "per column of the coverage map's voxels seen from above.</div>\n"
               : std::string()) +
          "</section>\n";

  html += "<h2>Frames</h2>\n<section id=\"frames\" class=\"strip\">\n";
  for (const Thumbnail& t : input.thumbnails) {
    if (t.width <= 0) continue;
    html += fmt::format(
        "<figure><img alt=\"step {0}\" width=\"{1}\" height=\"{2}\" src=\"{3}\">"
        "<figcaption>step {0} · {4:.2f} s</figcaption></figure>\n",
        t.step, t.width, t.height, PngDataUri(t.width, t.height, 3, t.rgb.data()),
        t.step / input.fps);
  }
  if (input.thumbnails.empty()) html += "<div class=\"note\">No frames recorded.</div>\n";
  html += "</section>\n";

  html +=
      "<h2>Options</h2>\n<details id=\"options\"><summary>every resolved "
      "option</summary>\n<table>\n";
  std::vector<std::pair<std::string, std::string>> options;
  Flatten(Get(s, {"options"}), "", &options);
  for (const auto& [k, v] : options) html += Row(k, v);
  html += "</table>\n</details>\n";
  html += "<p class=\"note\">Written by autotour; files of this tour: docs/outputs.md.</p>\n";
  html += "</main>\n</body>\n</html>\n";
  return html;
}

}  // namespace autotour::tour
