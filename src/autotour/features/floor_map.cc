#include "autotour/features/floor_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace autotour::features {

FloorMap::FloorMap(const SurfaceVoxels& voxels, const CameraFrame& frame, int cell_voxels)
    : frame_(frame), cell_(std::max(cell_voxels, 1) * voxels.voxel()) {
  const double half = 0.5 * voxels.voxel();
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    const Eigen::Vector3d x = voxels.Center(i);
    const double h = x.dot(frame.up);
    const auto [a, b] = Cell(x);
    auto [it, inserted] = range_.try_emplace(Key(a, b), h - half, h + half);
    if (!inserted) {
      it->second.first = std::min(it->second.first, h - half);
      it->second.second = std::max(it->second.second, h + half);
    }
  }
  // The main floor: the mode of the columns' lowest heights, in bins of one voxel (the lowest bin
  // among equals), then the mean of the lowest heights in that bin.
  std::unordered_map<std::int64_t, std::pair<int, double>> bins;
  for (const auto& [key, range] : range_) {
    const double bin = std::floor(range.first / voxels.voxel());
    auto& b =
        bins[std::isfinite(bin) ? static_cast<std::int64_t>(std::clamp(bin, -0x1p62, 0x1p62)) : 0];
    ++b.first;
    b.second += range.first;
  }
  std::int64_t best = 0;
  int count = 0;
  for (const auto& [bin, b] : bins) {
    if (b.first > count || (b.first == count && bin < best)) {
      best = bin;
      count = b.first;
    }
  }
  if (count > 0) main_floor_ = bins[best].second / count;
}

double FloorMap::Floor(const Eigen::Vector3d& x, double max_step, int search) const {
  const auto c = Column(x, search);
  if (!c) return std::numeric_limits<double>::quiet_NaN();
  return c->first <= main_floor_ + max_step ? c->first : main_floor_;
}

std::pair<std::int64_t, std::int64_t> FloorMap::Cell(const Eigen::Vector3d& x) const {
  // Clamped before the conversion (a degenerate scan's cells are tiny; a NaN goes to 0).
  const auto index = [this](double v) {
    const double c = std::floor(v / cell_);
    return std::isfinite(c) ? static_cast<std::int64_t>(std::clamp(c, -0x1p62, 0x1p62)) : 0;
  };
  return {index(x.dot(frame_.f0)), index(x.dot(frame_.l0))};
}

std::optional<std::pair<double, double>> FloorMap::Column(const Eigen::Vector3d& x,
                                                          int search) const {
  const auto [a, b] = Cell(x);
  // Rings of cells around the eye's, nearest first; in a ring, the first occupied cell in a fixed
  // order (deterministic).
  for (int r = 0; r <= search; ++r) {
    for (int da = -r; da <= r; ++da) {
      for (int db = -r; db <= r; ++db) {
        if (std::max(std::abs(da), std::abs(db)) != r) continue;
        const auto it = range_.find(Key(a + da, b + db));
        if (it != range_.end()) return it->second;
      }
    }
  }
  return std::nullopt;
}

}  // namespace autotour::features
