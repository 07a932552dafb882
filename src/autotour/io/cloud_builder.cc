#include "autotour/io/cloud_builder.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace autotour::io {

void ColorizeFromIntensity(const std::vector<float>& intensity, PointCloud* cloud) {
  AT_CHECK(intensity.size() == cloud->size());
  if (intensity.empty()) return;
  // Robust range: 1st and 99th percentiles of the finite values, so a few hot returns do not
  // darken everything (NaN would break nth_element's ordering; +-Inf would make the range Inf).
  std::vector<float> sorted;
  sorted.reserve(intensity.size());
  for (const float v : intensity) {
    if (std::isfinite(v)) sorted.push_back(v);
  }
  double lo = 0, hi = 0;
  if (!sorted.empty()) {
    const std::size_t lo_i = sorted.size() / 100;
    const std::size_t hi_i = sorted.size() - 1 - sorted.size() / 100;
    std::nth_element(sorted.begin(), sorted.begin() + lo_i, sorted.end());
    lo = sorted[lo_i];
    std::nth_element(sorted.begin(), sorted.begin() + hi_i, sorted.end());
    hi = sorted[hi_i];
  }
  // In double, hi - lo of two finite floats is finite; +-Inf values clamp to 255 / 0, NaN is 0.
  // Multiplied before dividing, the midpoint is exactly 127.5 (and rounds to 128).
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const float x = intensity[i];
    const double v = std::isnan(x) ? 0.0 : hi > lo ? (x - lo) * 255.0 / (hi - lo) : 128.0;
    const auto g = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0) + 0.5);
    Point& p = cloud->points[i];
    p.r = p.g = p.b = g;
  }
}

namespace {
// Eight control points of matplotlib's viridis, interpolated linearly.
constexpr std::array<std::array<float, 3>, 8> kViridis = {{{68, 1, 84},
                                                           {70, 50, 127},
                                                           {54, 92, 141},
                                                           {39, 127, 142},
                                                           {31, 161, 135},
                                                           {74, 194, 109},
                                                           {159, 218, 58},
                                                           {253, 231, 37}}};
}  // namespace

void ColorizeByHeight(PointCloud* cloud) {
  if (cloud->empty()) return;
  float lo = cloud->points[0].z, hi = lo;
  for (const Point& p : cloud->points) {
    lo = std::min(lo, p.z);
    hi = std::max(hi, p.z);
  }
  // In double: the z range of finite floats is finite and its inverse too (a float range of a
  // few ulps near 0 is denormal and its float inverse infinite, which made t NaN).
  const double range = static_cast<double>(hi) - lo;
  const double to_t = range > 0 ? (kViridis.size() - 1) / range : 0.0;
  for (Point& p : cloud->points) {
    const auto t = static_cast<float>((static_cast<double>(p.z) - lo) * to_t);  // in [0, 7]
    const int i = std::clamp(static_cast<int>(t), 0, static_cast<int>(kViridis.size()) - 2);
    const float w = std::clamp(t - static_cast<float>(i), 0.0f, 1.0f);
    auto mix = [&](int c) {
      return static_cast<std::uint8_t>(kViridis[i][c] * (1 - w) + kViridis[i + 1][c] * w + 0.5f);
    };
    p.r = mix(0);
    p.g = mix(1);
    p.b = mix(2);
  }
}

void FinishScan(CloudBuilder* builder, const std::vector<float>& intensity) {
  Scan& scan = builder->scan();
  scan.info.points = scan.cloud.size();
  if (scan.cloud.empty()) {
    throw InputError(scan.info.dropped > 0
                         ? "no finite points (" + std::to_string(scan.info.dropped) +
                               " non-finite points dropped)"
                         : std::string("no points"),
                     scan.info.path);
  }
  if (scan.info.dropped > 0 && !builder->options().drop_invalid &&
      scan.info.format.rfind("pcd", 0) != 0) {
    builder->Warn(std::to_string(scan.info.dropped) + " non-finite points dropped");
  }
  if (!scan.info.has_color) {
    if (!intensity.empty()) {
      ColorizeFromIntensity(intensity, &scan.cloud);
      scan.info.color_source = ColorSource::kIntensity;
      builder->Warn("no colour in the file: intensity used as grey");
    } else {
      ColorizeByHeight(&scan.cloud);
      scan.info.color_source = ColorSource::kHeightRamp;
      builder->Warn("no colour and no intensity in the file: colours from a height ramp over z");
    }
  }
}

}  // namespace autotour::io
