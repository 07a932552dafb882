#pragma once

// The coverage map (issue 14, beyond the paper): which part of the scan's surface a tour has seen.
// The surface is the set of occupied voxels of a grid of side `voxel` over the scan (built once,
// from every point, or from the LOD octree's nodes down to a spacing of half a voxel). A voxel is
// seen when a pixel of a rendered view shows a splatted point in it, within `reach` of the eye:
// the rendered depth is the visible surface, so what is seen is seen unoccluded. The fraction of
// the surface seen so far is the tour's coverage (metrics.csv, summary.json, the report).

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/se3.h"
#include "autotour/cloud/octree.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/render/frame.h"

namespace autotour::features {

struct CoverageOptions {
  // Voxel side, scene units; 0 = 1/100 of the scan's diagonal.
  double voxel = 0.0;
  // A surface voxel counts as seen from at most this far, scene units; 0 = 45 % of the diagonal.
  double reach = 0.0;
  int stride = 2;  // every stride-th pixel of a view in each direction
  bool Check(std::string* why) const;
};

// The scan's surface voxels (sorted keys, immutable) and their resolved sizes.
class SurfaceVoxels {
 public:
  SurfaceVoxels(const PointCloud& cloud, const CoverageOptions& options);
  SurfaceVoxels(const Octree& lod, const CoverageOptions& options);
  std::size_t size() const { return keys_.size(); }
  double voxel() const { return voxel_; }
  double reach() const { return reach_; }
  int stride() const { return stride_; }
  // Index of the voxel holding a world point, or -1 when it holds no scan point.
  std::int64_t Find(const Eigen::Vector3d& x_in_world) const;
  // The centre of voxel i (world frame).
  Eigen::Vector3d Center(std::size_t i) const;

 private:
  void Init(const BoundingBox& box, const CoverageOptions& options);
  std::uint64_t Key(const Eigen::Vector3d& x_in_world) const;
  void Finish(std::vector<std::uint64_t> keys);
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero();
  double voxel_ = 1.0, reach_ = 0.0;
  int stride_ = 2;
  std::vector<std::uint64_t> keys_;
};

// What a tour has seen: one bit per surface voxel.
class CoverageMap {
 public:
  explicit CoverageMap(const SurfaceVoxels* voxels);
  // Marks the voxels that `view` (rendered at cam_from_world) shows within reach; returns how many
  // were new.
  std::int64_t Update(const render::Frame& view, const Intrinsics& intrinsics,
                      const Rigid3& cam_from_world);
  // The voxels that `view` shows within reach and that are not seen yet, appended to *unseen
  // (indices, with repeats: one per sampled pixel; every `stride`-th pixel, 1 = all): what a
  // viewpoint would add (the frontier search of the explorer scores candidate views with it).
  void Unseen(const render::Frame& view, const Intrinsics& intrinsics, const Rigid3& cam_from_world,
              int stride, std::vector<std::int64_t>* unseen) const;
  std::int64_t seen() const { return seen_; }
  const SurfaceVoxels& voxels() const { return *voxels_; }
  // The surface voxels whose centre lies within `radius` of `center`: how many, and how many seen.
  std::pair<std::int64_t, std::int64_t> Within(const Eigen::Vector3d& center, double radius) const;
  std::size_t total() const { return voxels_->size(); }
  double fraction() const { return total() > 0 ? static_cast<double>(seen_) / total() : 0.0; }
  bool IsSeen(std::size_t i) const { return (bits_[i >> 6] >> (i & 63)) & 1u; }
  // The bits as hexadecimal text (the checkpoint) and back; FromHex returns false when the text
  // does not fit this map.
  std::string ToHex() const;
  bool FromHex(const std::string& hex);

 private:
  // Calls fn(voxel index) for every `stride`-th pixel of `view` showing a splatted point in a
  // surface voxel within the reach (defined in coverage.cc, used by Update and Unseen).
  template <typename Fn>
  void ForEachShown(const render::Frame& view, const Intrinsics& intrinsics,
                    const Rigid3& cam_from_world, int stride, Fn&& fn) const;
  const SurfaceVoxels* voxels_;
  std::vector<std::uint64_t> bits_;
  std::int64_t seen_ = 0;
};

}  // namespace autotour::features
