#include "autotour/io/cloud_builder.h"

#include <algorithm>
#include <array>

namespace autotour::io {

void ColorizeFromIntensity(const std::vector<float>& intensity, PointCloud* cloud) {
  AT_CHECK(intensity.size() == cloud->size());
  if (intensity.empty()) return;
  // Robust range: 1st and 99th percentiles, so a few hot returns do not darken everything.
  std::vector<float> sorted = intensity;
  const std::size_t lo_i = sorted.size() / 100;
  const std::size_t hi_i = sorted.size() - 1 - sorted.size() / 100;
  std::nth_element(sorted.begin(), sorted.begin() + lo_i, sorted.end());
  const float lo = sorted[lo_i];
  std::nth_element(sorted.begin(), sorted.begin() + hi_i, sorted.end());
  const float hi = sorted[hi_i];
  const float scale = hi > lo ? 255.0f / (hi - lo) : 0.0f;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const float v = hi > lo ? (intensity[i] - lo) * scale : 128.0f;
    const auto g = static_cast<std::uint8_t>(std::clamp(v, 0.0f, 255.0f) + 0.5f > 255.0f
                                                 ? 255.0f
                                                 : std::clamp(v, 0.0f, 255.0f) + 0.5f);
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
  const float inv = hi > lo ? 1.0f / (hi - lo) : 0.0f;
  for (Point& p : cloud->points) {
    const float t = (p.z - lo) * inv * (kViridis.size() - 1);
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
