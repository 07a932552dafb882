#include "autotour/features/coverage.h"

#include <algorithm>
#include <cmath>
#include <deque>

#include "autotour/cloud/cell_hash.h"
#include "autotour/core/error.h"

namespace autotour::features {

bool CoverageOptions::Check(std::string* why) const {
  if (!(voxel >= 0) || !(reach >= 0) || stride < 1) {
    if (why != nullptr) *why = "coverage: voxel and reach must be >= 0 and stride >= 1";
    return false;
  }
  return true;
}

namespace {
constexpr std::uint64_t kAxis = kCellAxisMask;  // 21 bits a coordinate (cloud/cell_hash.h)
}  // namespace

void SurfaceVoxels::Init(const BoundingBox& box, const CoverageOptions& o) {
  const double diagonal = std::max(box.Extent().norm(), 1e-9);
  voxel_ = o.voxel > 0 ? o.voxel : diagonal / 100.0;
  // Never more than 2^21 voxels along an axis.
  voxel_ = std::max(voxel_, box.Extent().maxCoeff() / static_cast<double>(kAxis - 2));
  reach_ = o.reach > 0 ? o.reach : 0.45 * diagonal;
  stride_ = o.stride;
  lo_ = box.IsEmpty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(box.min.array() - voxel_);
}

std::uint64_t SurfaceVoxels::Key(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d g = (x - lo_) / voxel_;
  if (!(g.array() >= 0).all() || !(g.array() < static_cast<double>(kAxis)).all()) return ~0ull;
  return PackCellKey(static_cast<std::uint64_t>(g.x()), static_cast<std::uint64_t>(g.y()),
                     static_cast<std::uint64_t>(g.z()));
}

void SurfaceVoxels::Finish(std::vector<std::uint64_t> keys) {
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  if (!keys.empty() && keys.back() == ~0ull) keys.pop_back();
  keys_ = std::move(keys);
}

SurfaceVoxels::SurfaceVoxels(const PointCloud& cloud, const CoverageOptions& o) {
  Init(ComputeBoundingBox(cloud), o);
  std::vector<std::uint64_t> keys;
  keys.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) keys.push_back(Key(cloud.WorldPosition(i)));
  Finish(std::move(keys));
}

SurfaceVoxels::SurfaceVoxels(const Octree& lod, const CoverageOptions& o) {
  Init(lod.box(), o);
  std::vector<std::uint64_t> keys;
  if (!lod.empty()) {
    // The nodes whose ancestors do not yet cover their cube at half a voxel: their points
    // together occupy every voxel the full scan occupies (up to the subsampling's half-voxel).
    std::deque<std::size_t> queue = {0};
    const std::span<const OctreeNode> nodes = lod.nodes();
    const std::span<const Point> points = lod.points();
    while (!queue.empty()) {
      const OctreeNode& n = nodes[queue.front()];
      // Nodes decoded on demand (Octree::residency) are resident while read.
      NodePins pin;
      pin.Acquire(lod.residency(), static_cast<std::uint32_t>(queue.front()), /*force=*/true);
      queue.pop_front();
      for (std::uint64_t i = n.first; i < n.first + n.count; ++i) {
        const Point& p = points[i];
        keys.push_back(Key(lod.origin() + Eigen::Vector3d(p.x, p.y, p.z)));
      }
      if (n.is_leaf() || n.spacing <= 0.5 * voxel_) continue;
      for (int c = 0; c < n.child_count(); ++c) queue.push_back(n.first_child + c);
    }
  }
  Finish(std::move(keys));
}

std::int64_t SurfaceVoxels::Find(const Eigen::Vector3d& x) const {
  const std::uint64_t k = Key(x);
  const auto it = std::lower_bound(keys_.begin(), keys_.end(), k);
  return it != keys_.end() && *it == k ? static_cast<std::int64_t>(it - keys_.begin()) : -1;
}

Eigen::Vector3d SurfaceVoxels::Center(std::size_t i) const {
  const std::uint64_t k = keys_[i];
  return lo_ + voxel_ * Eigen::Vector3d(static_cast<double>(k & kAxis) + 0.5,
                                        static_cast<double>((k >> 21) & kAxis) + 0.5,
                                        static_cast<double>((k >> 42) & kAxis) + 0.5);
}

CoverageMap::CoverageMap(const SurfaceVoxels* voxels)
    : voxels_(voxels), bits_((voxels->size() + 63) / 64, 0) {}

template <typename Fn>
void CoverageMap::ForEachShown(const render::Frame& view, const Intrinsics& K,
                               const Rigid3& cam_from_world, int stride, Fn&& fn) const {
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  const double reach = voxels_->reach();
  stride = std::max(stride, 1);
  for (int v = 0; v < view.height; v += stride) {
    for (int u = 0; u < view.width; u += stride) {
      const std::size_t i = static_cast<std::size_t>(v) * view.width + u;
      if (view.source[i] != render::PixelSource::kPoint) continue;  // a splatted point, not a fill
      const double z = view.depth[i];
      if (!std::isfinite(z)) continue;
      const Eigen::Vector3d x_in_cam((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
      if (x_in_cam.norm() > reach) continue;
      const std::int64_t idx = voxels_->Find(world_from_cam * x_in_cam);
      if (idx >= 0) fn(static_cast<std::size_t>(idx));
    }
  }
}

void CoverageMap::Unseen(const render::Frame& view, const Intrinsics& K,
                         const Rigid3& cam_from_world, int stride,
                         std::vector<std::int64_t>* unseen) const {
  ForEachShown(view, K, cam_from_world, stride, [&](std::size_t idx) {
    if (!IsSeen(idx)) unseen->push_back(static_cast<std::int64_t>(idx));
  });
}

std::int64_t CoverageMap::Update(const render::Frame& view, const Intrinsics& K,
                                 const Rigid3& cam_from_world) {
  std::int64_t added = 0;
  ForEachShown(view, K, cam_from_world, voxels_->stride(), [&](std::size_t idx) {
    std::uint64_t& word = bits_[idx >> 6];
    const std::uint64_t bit = 1ull << (idx & 63);
    if (!(word & bit)) {
      word |= bit;
      ++added;
    }
  });
  seen_ += added;
  return added;
}

std::pair<std::int64_t, std::int64_t> CoverageMap::Within(const Eigen::Vector3d& center,
                                                          double radius) const {
  std::int64_t total = 0, seen = 0;
  for (std::size_t i = 0; i < voxels_->size(); ++i) {
    if ((voxels_->Center(i) - center).norm() > radius) continue;
    ++total;
    seen += IsSeen(i);
  }
  return {total, seen};
}

std::string CoverageMap::ToHex() const {
  static const char* digits = "0123456789abcdef";
  std::string s;
  s.reserve(bits_.size() * 16);
  for (std::uint64_t w : bits_) {
    for (int b = 60; b >= 0; b -= 4) s.push_back(digits[(w >> b) & 15]);
  }
  return s;
}

bool CoverageMap::FromHex(const std::string& hex) {
  if (hex.size() != bits_.size() * 16) return false;
  std::vector<std::uint64_t> bits(bits_.size(), 0);
  std::int64_t seen = 0;
  for (std::size_t i = 0; i < hex.size(); ++i) {
    const char c = hex[i];
    int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (d < 0) return false;
    bits[i / 16] = (bits[i / 16] << 4) | static_cast<std::uint64_t>(d);
  }
  for (std::uint64_t w : bits) seen += __builtin_popcountll(w);
  if (voxels_->size() % 64 != 0 && !bits.empty() && (bits.back() >> (voxels_->size() % 64)) != 0)
    return false;
  bits_ = std::move(bits);
  seen_ = seen;
  return true;
}

}  // namespace autotour::features
