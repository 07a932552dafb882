#include "autotour/tour/svg_plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace autotour::tour {
namespace {

// Plot margins, CSS pixels: room for tick labels (left, bottom) and the title (top).
constexpr double kLeft = 64, kRight = 16, kTop = 28, kBottom = 38;

}  // namespace

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(std::isfinite(lo) && std::isfinite(hi)) || target < 1) return ticks;
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  const double raw = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double t = first; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
    if (ticks.size() > 100) break;
  }
  return ticks;
}

std::string FormatTick(double value) {
  if (value == 0.0) return "0";
  const double a = std::abs(value);
  if (a >= 1e6 || a < 1e-3) return fmt::format("{:.2g}", value);
  std::string s = fmt::format("{:.4f}", value);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

void DecimateMinMax(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                    std::vector<double>* x_out, std::vector<double>* y_out) {
  x_out->clear();
  y_out->clear();
  const std::size_t n = std::min(x.size(), y.size());
  if (buckets < 1 || n <= 2 * static_cast<std::size_t>(buckets)) {
    x_out->assign(x.begin(), x.begin() + n);
    y_out->assign(y.begin(), y.begin() + n);
    return;
  }
  for (int b = 0; b < buckets; ++b) {
    const std::size_t begin = n * b / buckets, end = n * (b + 1) / buckets;
    if (begin >= end) continue;
    std::size_t lo = begin, hi = begin;
    for (std::size_t i = begin; i < end; ++i) {
      if (!std::isfinite(y[i])) {  // keep gaps
        x_out->push_back(x[i]);
        y_out->push_back(y[i]);
        continue;
      }
      if (!std::isfinite(y[lo]) || y[i] < y[lo]) lo = i;
      if (!std::isfinite(y[hi]) || y[i] > y[hi]) hi = i;
    }
    for (std::size_t i : {std::min(lo, hi), std::max(lo, hi)}) {
      if (std::isfinite(y[i])) {
        x_out->push_back(x[i]);
        y_out->push_back(y[i]);
      }
      if (lo == hi) break;
    }
  }
}

std::string RenderLinePlot(const PlotSpec& spec) {
  const double w = spec.width, h = spec.height;
  const double pw = w - kLeft - kRight, ph = h - kTop - kBottom;
  // Data ranges.
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
  double y_lo = x_lo, y_hi = -x_lo;
  for (const PlotSeries& s : spec.series) {
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]);
      y_hi = std::max(y_hi, s.y[i]);
    }
  }
  for (const PlotLine& l : spec.lines) {
    y_lo = std::min(y_lo, l.y);
    y_hi = std::max(y_hi, l.y);
  }
  const bool empty = !std::isfinite(x_lo);
  if (empty) {
    x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  }
  if (x_hi == x_lo) x_hi = x_lo + 1;
  // Include 0 when the data is close to it (counts, costs, flows), else pad by 5 %.
  if (y_lo > 0 && y_lo < 0.3 * y_hi) y_lo = 0;
  if (spec.y_min) y_lo = *spec.y_min;
  if (spec.y_max) y_hi = *spec.y_max;
  if (y_hi <= y_lo) {
    const double pad = std::max(1e-9, std::abs(y_lo) * 0.05 + (y_hi == 0 ? 1 : 0));
    y_lo -= pad;
    y_hi += pad;
  } else if (!spec.y_min && !spec.y_max) {
    const double pad = 0.05 * (y_hi - y_lo);
    if (y_lo != 0) y_lo -= pad;
    y_hi += pad;
  }
  const auto sx = [&](double x) { return kLeft + (x - x_lo) / (x_hi - x_lo) * pw; };
  const auto sy = [&](double y) { return kTop + (y_hi - y) / (y_hi - y_lo) * ph; };

  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" width=\"{0}\" height=\"{1}\" "
      "viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" font-size=\"11\">\n",
      spec.width, spec.height);
  svg += fmt::format("<title>{}</title>\n", HtmlEscape(spec.title));
  svg += fmt::format(
      "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
      "fill=\"#fff\" stroke=\"#999\"/>\n",
      kLeft, kTop, pw, ph);
  // Bands (clipped to the plot).
  for (const PlotBand& b : spec.bands) {
    const double x0 = std::clamp(sx(b.x0), kLeft, kLeft + pw),
                 x1 = std::clamp(sx(b.x1), kLeft, kLeft + pw);
    if (x1 <= x0) continue;
    svg += fmt::format(
        "<rect class=\"band\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" "
        "height=\"{:.1f}\" fill=\"{}\"/>\n",
        x0, kTop, x1 - x0, ph, b.color);
  }
  // Grid and ticks.
  for (double t : NiceTicks(y_lo, y_hi, 5)) {
    const double y = sy(t);
    svg += fmt::format(
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" "
        "stroke=\"#e3e3e3\"/>",
        kLeft, y, kLeft + pw, y);
    svg +=
        fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\" fill=\"#444\">{}</text>\n",
                    kLeft - 5, y + 4, FormatTick(t));
  }
  for (double t : NiceTicks(x_lo, x_hi, 10)) {
    const double x = sx(t);
    svg += fmt::format(
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#999\"/>", x,
        kTop + ph, x, kTop + ph + 4);
    svg += fmt::format(
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" fill=\"#444\">{}</text>\n", x,
        kTop + ph + 16, FormatTick(t));
  }
  // Reference lines.
  for (const PlotLine& l : spec.lines) {
    const double y = sy(l.y);
    svg += fmt::format(
        "<line class=\"ref\" x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" "
        "stroke=\"{}\" stroke-dasharray=\"6 4\" stroke-width=\"1.2\"/>\n",
        kLeft, y, kLeft + pw, y, l.color);
  }
  // Series.
  std::vector<double> xs, ys;
  for (const PlotSeries& s : spec.series) {
    DecimateMinMax(s.x, s.y, spec.max_points / 2, &xs, &ys);
    std::string points;
    auto flush = [&] {
      if (points.empty()) return;
      svg += fmt::format(
          "<polyline class=\"series\" fill=\"none\" stroke=\"{}\" "
          "stroke-width=\"{}\" stroke-linejoin=\"round\" points=\"{}\"/>\n",
          s.color, s.stroke_width, points);
      points.clear();
    };
    for (std::size_t i = 0; i < xs.size(); ++i) {
      if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) {
        flush();
        continue;
      }
      points += fmt::format("{:.1f},{:.1f} ", sx(xs[i]), sy(std::clamp(ys[i], y_lo, y_hi)));
    }
    flush();
    if (xs.size() == 1 && std::isfinite(ys[0])) {
      svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\" fill=\"{}\"/>\n", sx(xs[0]),
                         sy(ys[0]), s.color);
    }
  }
  if (empty) {
    svg += fmt::format(
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" fill=\"#888\">no "
        "data</text>\n",
        kLeft + pw / 2, kTop + ph / 2);
  }
  // Title, axis labels, legend.
  svg += fmt::format(
      "<text x=\"{:.1f}\" y=\"17\" font-size=\"13\" font-weight=\"bold\" "
      "fill=\"#222\">{}</text>\n",
      kLeft, HtmlEscape(spec.title));
  if (!spec.x_label.empty()) {
    svg += fmt::format(
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" fill=\"#444\">{}</text>\n",
        kLeft + pw / 2, h - 4, HtmlEscape(spec.x_label));
  }
  if (!spec.y_label.empty()) {
    svg += fmt::format(
        "<text transform=\"translate(13,{:.1f}) rotate(-90)\" text-anchor=\"middle\" "
        "fill=\"#444\">{}</text>\n",
        kTop + ph / 2, HtmlEscape(spec.y_label));
  }
  double lx = kLeft + pw;  // legend entries right-aligned along the title line
  std::string legend;
  auto add_legend = [&](const std::string& color, const std::string& label, bool swatch) {
    const double text_w = 6.5 * label.size();
    lx -= text_w + 30;
    if (swatch) {
      legend += fmt::format(
          "<rect x=\"{:.1f}\" y=\"8\" width=\"16\" height=\"11\" fill=\"{}\" "
          "stroke=\"#bbb\"/>",
          lx, color);
    } else {
      legend += fmt::format(
          "<line x1=\"{:.1f}\" y1=\"13\" x2=\"{:.1f}\" y2=\"13\" stroke=\"{}\" "
          "stroke-width=\"2\"/>",
          lx, lx + 16, color);
    }
    legend += fmt::format("<text x=\"{:.1f}\" y=\"17\" fill=\"#333\">{}</text>\n", lx + 20,
                          HtmlEscape(label));
  };
  for (auto it = spec.band_legend.rbegin(); it != spec.band_legend.rend(); ++it) {
    add_legend(it->first, it->second, true);
  }
  for (auto it = spec.lines.rbegin(); it != spec.lines.rend(); ++it) {
    if (!it->label.empty()) add_legend(it->color, it->label, false);
  }
  for (auto it = spec.series.rbegin(); it != spec.series.rend(); ++it) {
    if (!it->label.empty()) add_legend(it->color, it->label, false);
  }
  svg += legend;
  svg += "</svg>\n";
  return svg;
}

}  // namespace autotour::tour
