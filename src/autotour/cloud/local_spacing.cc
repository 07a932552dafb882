#include "autotour/cloud/local_spacing.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "autotour/cloud/cell_hash.h"

namespace autotour {

std::uint8_t EncodeSpacing(double spacing) {
  if (!(spacing > 0)) return 0;
  const double code = std::round(8.0 * std::log2(spacing / kSpacingCodeBase));
  return static_cast<std::uint8_t>(std::clamp(code, 1.0, 255.0));
}

double DecodeSpacing(std::uint8_t code) {
  return code == 0 ? 0.0 : kSpacingCodeBase * std::exp2(code / 8.0);
}

void AssignLocalSpacing(double global_spacing, PointCloud* cloud,
                        const LocalSpacingOptions& options) {
  if (cloud->empty()) return;
  if (!(global_spacing > 0)) {
    for (Point& p : cloud->points) p.spacing_code = 0;
    return;
  }
  const float h = static_cast<float>(options.cells_per_spacing * global_spacing);
  const float inv_h = 1.0f / h;
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity());
  for (const Point& p : cloud->points) lo = lo.min(Eigen::Array3f(p.x, p.y, p.z));
  auto key_of = [&](const Point& p) {
    const auto i = static_cast<std::uint64_t>((p.x - lo.x()) * inv_h) & kCellAxisMask;
    const auto j = static_cast<std::uint64_t>((p.y - lo.y()) * inv_h) & kCellAxisMask;
    const auto k = static_cast<std::uint64_t>((p.z - lo.z()) * inv_h) & kCellAxisMask;
    return PackCellKey(i, j, k);
  };
  // Points per occupied cell (cloud/cell_hash.h).
  CellHashTable<std::uint32_t> counts(std::max<std::size_t>(1024, 2 * (cloud->size() / 32)));
  for (const Point& p : cloud->points) ++counts[key_of(p)];
  // Raw spacing per point h / sqrt(n); the median over points calibrates the scale.
  std::vector<float> raw(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    raw[i] = h / std::sqrt(static_cast<float>(*counts.Find(key_of(cloud->points[i]))));
  }
  std::vector<float> sample;
  const std::size_t stride = std::max<std::size_t>(1, raw.size() / 100000);
  for (std::size_t i = 0; i < raw.size(); i += stride) sample.push_back(raw[i]);
  std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
  const double scale = global_spacing / sample[sample.size() / 2];
  const double lo_s = global_spacing / options.max_ratio, hi_s = global_spacing * options.max_ratio;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    cloud->points[i].spacing_code = EncodeSpacing(std::clamp(raw[i] * scale, lo_s, hi_s));
  }
}

}  // namespace autotour
