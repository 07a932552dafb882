#pragma once

// Obstacle avoidance cost of the paper (Eq. 3) and its gradient (Eq. 14), over the scan points
// within a radius of the camera centre, from a spatial index of the cloud (no copy of the points).
// (Interface fixed here; see obstacle.cc for the implementation and its normalisation, and
// obstacle_octree.cc for the octree back end.)

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "autotour/camera/se3.h"
#include "autotour/cloud/octree.h"
#include "autotour/cloud/point_cloud.h"

namespace autotour::features {

struct ObstacleOptions {
  double radius =
      1.0;  // scene units: points closer than this to the eye are obstacles (paper: 1 m)
  // Normalisation for dense scans (documented in obstacle.cc / docs): size of the voxels that
  // obstacles are grouped into, scene units; 0 = every point counts (the paper's raw sum).
  double voxel = 0.05;
  bool Check(std::string* why) const;
};

struct ObstacleCost {
  double cost = 0.0;  // O (Eq. 3, normalised as documented)
  // dO/dxi for a camera twist xi = [v, w] in the camera frame (camera convention of
  // camera/se3.h); the rotational part is 0 (the camera is a point, paper Sec. 2.2).
  Eigen::Matrix<double, 6, 1> grad6 = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Vector3d grad_eye_in_world = Eigen::Vector3d::Zero();  // dO/d(eye position), world frame
  std::int64_t points = 0;  // scan points within the radius (the paper's obstacle count)
  std::int64_t voxels = 0;  // occupied voxels within the radius (what the cost sums over)
  double nearest = 0.0;     // distance to the nearest point within the radius (radius if none)
};

// Built once per scan; queries are thread-safe.
class ObstacleField {
 public:
  ObstacleField(const PointCloud& cloud, const ObstacleOptions& options);
  // From the LOD octree, at full resolution and without any index or copy of the points: each
  // query visits the nodes (every level: each point is stored once) whose tight box meets the
  // sphere of radius + voxel * sqrt(3) around the eye, and sums their points per voxel on the
  // lattice of the cloud constructor (aligned at the points' low corner); a node's voxel sums are
  // computed the first time a query reaches it and kept. A voxel whose centroid is within the
  // radius has all its points in that sphere, so the cost and its gradient equal the cloud
  // field's, and so does `nearest` (searched in the nearest nodes, descending the Morton cells of
  // their points nearest first, cloud/octree.cc). `points` is, when
  // voxelised, the number of points of the summed voxels (it differs from the raw count by the
  // points of the voxels that the sphere cuts); raw (voxel = 0) it is exact. The octree must
  // outlive the field.
  ObstacleField(const Octree& octree, const ObstacleOptions& options);
  ~ObstacleField();
  ObstacleField(ObstacleField&&) noexcept;
  ObstacleField& operator=(ObstacleField&&) noexcept;

  // Evaluates O, its gradient and the counts at the camera pose.
  ObstacleCost Evaluate(const Rigid3& cam_from_world) const;
  // Evaluate(cam_from_world).nearest alone, the same value without the cost, its gradient or the
  // counts: the distance to the nearest scan point within the radius (the radius if none). The
  // safety checks along a step (control/controller.cc) need only this.
  double Nearest(const Rigid3& cam_from_world) const;
  const ObstacleOptions& options() const { return options_; }

 private:
  ObstacleCost EvaluateOctree(const Octree& octree, const Eigen::Vector3d& eye,
                              const Eigen::Matrix3d& R, bool nearest_only = false) const;
  struct Impl;
  ObstacleOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace autotour::features
