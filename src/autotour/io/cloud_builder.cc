#include "autotour/io/cloud_builder.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <vector>

namespace autotour::io {

namespace {

// A key of a finite float whose unsigned order is the floats' order (-0 just below +0).
std::uint32_t OrderedKey(float v) {
  const auto b = std::bit_cast<std::uint32_t>(v);
  return (b & 0x80000000u) != 0 ? ~b : b | 0x80000000u;
}
float FromOrderedKey(std::uint32_t k) {
  return std::bit_cast<float>((k & 0x80000000u) != 0 ? k & 0x7fffffffu : ~k);
}

// The elements of rank ranks[0] and ranks[1] (0-based, ascending) among the finite values: what
// nth_element on a copy of the finite values would put there (a zero may come out with the other
// sign, which no use below can tell). Two passes over the values, each with 2^16-bin histograms:
// the high 16 bits of the key, then the low 16 within the bin found.
std::array<float, 2> SelectFinite(std::span<const float> values,
                                  const std::array<std::uint64_t, 2>& ranks) {
  constexpr std::size_t kBins = std::size_t{1} << 16;
  if (values.size() <= kBins) {
    // Small inputs: nth_element on a copy costs less than clearing the histograms (1.5 MB; the
    // fuzzers' many tiny scans ran 20 times slower with them).
    std::vector<float> finite;
    finite.reserve(values.size());
    for (const float v : values) {
      if (std::isfinite(v)) finite.push_back(v);
    }
    std::array<float, 2> out{};
    for (int r = 0; r < 2; ++r) {
      std::nth_element(finite.begin(), finite.begin() + static_cast<std::ptrdiff_t>(ranks[r]),
                       finite.end());
      out[r] = finite[ranks[r]];
    }
    return out;
  }
  std::vector<std::uint64_t> high(kBins, 0);
  for (const float v : values) {
    if (std::isfinite(v)) ++high[OrderedKey(v) >> 16];
  }
  std::array<std::uint32_t, 2> bin{};
  std::array<std::uint64_t, 2> rest{};
  for (int r = 0; r < 2; ++r) {
    std::uint64_t below = 0;
    std::uint32_t b = 0;
    while (below + high[b] <= ranks[r]) below += high[b++];
    bin[r] = b;
    rest[r] = ranks[r] - below;
  }
  std::vector<std::uint64_t> low0(kBins, 0), low1(kBins, 0);
  for (const float v : values) {
    if (!std::isfinite(v)) continue;
    const std::uint32_t k = OrderedKey(v);
    if ((k >> 16) == bin[0]) ++low0[k & 0xffffu];
    if ((k >> 16) == bin[1]) ++low1[k & 0xffffu];
  }
  std::array<float, 2> out{};
  for (int r = 0; r < 2; ++r) {
    const std::vector<std::uint64_t>& low = r == 0 ? low0 : low1;
    std::uint64_t below = 0;
    std::uint32_t b = 0;
    while (below + low[b] <= rest[r]) below += low[b++];
    out[r] = FromOrderedKey((bin[r] << 16) | b);
  }
  return out;
}

}  // namespace

std::array<double, 2> IntensityRange(std::span<const float> intensity) {
  // Robust range: 1st and 99th percentiles of the finite values, so a few hot returns do not
  // darken everything (NaN has no rank; +-Inf would make the range Inf).
  std::uint64_t finite = 0;
  for (const float v : intensity) finite += std::isfinite(v) ? 1 : 0;
  if (finite == 0) return {0.0, 0.0};
  const std::array<float, 2> r = SelectFinite(intensity, {finite / 100, finite - 1 - finite / 100});
  return {r[0], r[1]};
}

std::uint8_t IntensityGrey(float x, double lo, double hi) {
  // In double, hi - lo of two finite floats is finite; +-Inf values clamp to 255 / 0, NaN is 0.
  // Multiplied before dividing, the midpoint is exactly 127.5 (and rounds to 128).
  const double v = std::isnan(x) ? 0.0 : hi > lo ? (x - lo) * 255.0 / (hi - lo) : 128.0;
  return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0) + 0.5);
}

void ColorizeFromIntensity(std::span<const float> intensity, PointCloud* cloud) {
  AT_CHECK(intensity.size() == cloud->size());
  if (intensity.empty()) return;
  const auto [lo, hi] = IntensityRange(intensity);
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const std::uint8_t g = IntensityGrey(intensity[i], lo, hi);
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

void HeightRampColor(float z, float lo, float hi, Point* p) {
  // In double: the z range of finite floats is finite and its inverse too (a float range of a
  // few ulps near 0 is denormal and its float inverse infinite, which made t NaN).
  const double range = static_cast<double>(hi) - lo;
  const double to_t = range > 0 ? (kViridis.size() - 1) / range : 0.0;
  const auto t = static_cast<float>((static_cast<double>(z) - lo) * to_t);  // in [0, 7]
  const int i = std::clamp(static_cast<int>(t), 0, static_cast<int>(kViridis.size()) - 2);
  const float w = std::clamp(t - static_cast<float>(i), 0.0f, 1.0f);
  auto mix = [&](int c) {
    return static_cast<std::uint8_t>(kViridis[i][c] * (1 - w) + kViridis[i + 1][c] * w + 0.5f);
  };
  p->r = mix(0);
  p->g = mix(1);
  p->b = mix(2);
}

void ColorizeByHeight(PointCloud* cloud) {
  if (cloud->empty()) return;
  float lo = cloud->points[0].z, hi = lo;
  for (const Point& p : cloud->points) {
    lo = std::min(lo, p.z);
    hi = std::max(hi, p.z);
  }
  for (Point& p : cloud->points) HeightRampColor(p.z, lo, hi, &p);
}

void FinishScan(CloudBuilder* builder, const IntensityVector& intensity) {
  Scan& scan = builder->scan();
  scan.info.points = scan.cloud.size();
  if (scan.cloud.empty()) {
    throw InputError(scan.info.dropped > 0
                         ? "no finite points (" + std::to_string(scan.info.dropped) +
                               " non-finite points dropped)"
                         : std::string("no points"),
                     scan.info.path);
  }
  // PCD drops its missing returns silently; E57 warns itself (its drops are invalid states).
  if (scan.info.dropped > 0 && !builder->options().drop_invalid &&
      scan.info.format.rfind("pcd", 0) != 0 && scan.info.format.rfind("e57", 0) != 0) {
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
