#pragma once

// Level-of-detail octree in the manner of Potree 2 (Schuetz et al. 2020, "Fast out-of-core
// octree generation for massive point clouds"): each point is stored exactly once, and every node
// is one contiguous span of a single point array.
//
//  * The root is the bounding cube of the scan. A node at level L has the cube side
//    side_L = side_0 / 2^L and the level spacing s_L = side_L / kGridCells (kGridCells = 128).
//  * An inner node holds a spacing-based subsample of the points of its cube that no ancestor
//    took: at most one point per cell of its 128^3 grid (the first point met in the array order,
//    which is deterministic). Together with its ancestors it thus covers its cube at spacing ~s_L.
//  * A node with at most `leaf_points` points left (or at `max_level`) is a leaf and keeps them
//    all: the scan at full resolution.
//  * The point array is in pre-order (a node's points, then its children's subtrees in octant
//    order), so a subtree is contiguous as well. The node table is breadth-first: the children of
//    a node are consecutive entries, child c at first_child + popcount(child_mask & ((1 << c) -
//    1)).
//
// Inner-node points get spacing_code 0 (the renderer then uses the span's spacing); leaf points
// keep the code they came with (cloud/local_spacing.h), so a leaf renders like the full cloud.
//
// Build: the points are partitioned in place, top-down, one pass per level (a selection pass that
// tags each point with "kept here" or its octant, then an in-place 9-way permutation). Only a tag
// byte per point and a 256 KiB bit set per thread are allocated besides the array, so the array
// can be the memory-mapped cache file itself (cloud/octree_cache.h): the build then needs no
// anonymous memory for the points. Subtrees below the top levels are built in parallel. Last,
// the points of each node are put in Morton order of a 16^3 grid of its cube (spatially coherent
// splatting; the subsampling itself does not depend on it).

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/point_cloud.h"

namespace autotour {

inline constexpr int kGridCells = 128;  // subsampling grid of a node, cells per axis (Potree 2)

// One node of the octree (64 bytes, stored as is in the cache file).
struct OctreeNode {
  float lo[3];                // cube's low corner, cloud coordinates (relative to origin)
  float side;                 // cube side, scene units
  float box_min[3];           // tight bounds of the subtree's points (culling, queries); for an
  float box_max[3];           // empty subtree box_min > box_max
  std::uint64_t first;        // first point of this node's own span
  std::uint32_t count;        // points held by this node
  std::uint32_t first_child;  // index of the first child in the node table (0 for a leaf)
  std::uint8_t child_mask;    // bit c set: octant c has a child
  std::uint8_t level;         // 0 = root
  std::uint16_t reserved;
  float spacing;  // level spacing s_L = side / kGridCells
  bool is_leaf() const { return child_mask == 0; }
  int child_count() const { return __builtin_popcount(child_mask); }
};
static_assert(sizeof(OctreeNode) == 64);

// Within a node of at least kMortonSortedPoints points, the points are in Morton order of a
// 16^3 grid of its cube (smaller nodes are not sorted), so the points of each cell of its
// 2^level grid (level 1: octants, ..., 4: the 16^3 grid) are one contiguous run, the runs in the
// Morton order of the cells. MortonCell is the index of p's cell at `level` (0 .. 8^level - 1;
// the digits of the coarser levels are its high bits), with the sort's arithmetic.
inline constexpr std::uint32_t kMortonSortedPoints = 64;
inline std::uint32_t MortonCell(const OctreeNode& n, const Point& p, int level) {
  const float scale = 16.0f / n.side;
  auto spread = [](std::uint32_t v) {  // 4 bits -> every third bit
    return (v & 1u) | ((v & 2u) << 2) | ((v & 4u) << 4) | ((v & 8u) << 6);
  };
  auto c = [&](float x, float low) {
    return static_cast<std::uint32_t>(std::clamp(static_cast<int>((x - low) * scale), 0, 15));
  };
  const std::uint32_t key =
      spread(c(p.x, n.lo[0])) | (spread(c(p.y, n.lo[1])) << 1) | (spread(c(p.z, n.lo[2])) << 2);
  return key >> (3 * (4 - level));
}
// The runs of the 4096 cells of a sorted node's 16^3 grid, one pass over its points: runs[k] ..
// runs[k + 1] (offsets from n.first) holds cell k; runs[4096] = n.count. Cell c of level L is
// runs[c << 3 (4 - L)] .. runs[(c + 1) << 3 (4 - L)].
void MortonLeafRuns(const OctreeNode& n, std::span<const Point> points, std::uint32_t runs[4097]);
// Splits [lo, hi), the run of cell `parent` of the 2^(level - 1) grid, at the boundaries of its
// eight cells at `level` (binary search): bounds[k] .. bounds[k + 1] holds cell 8 parent + k.
void SplitMortonCell(const OctreeNode& n, std::span<const Point> points, int level,
                     std::uint32_t parent, std::uint64_t lo, std::uint64_t hi,
                     std::uint64_t bounds[9]);
// The runs of the 64 cells of a sorted node's 4^3 grid: bounds[k] .. bounds[k + 1] holds cell k
// (absolute indices into the point array; bounds[0] = n.first, bounds[64] = n.first + n.count).
void MortonGridRuns(const OctreeNode& n, std::span<const Point> points, std::uint64_t bounds[65]);
// The low corner of cell `cell` of the node's 2^level grid (its side is n.side / 2^level).
Eigen::Vector3d MortonCellCorner(const OctreeNode& n, int level, std::uint32_t cell);

struct OctreeOptions {
  std::uint32_t leaf_points = 10000;  // a node with at most this many points left is a leaf
  int max_level = 20;                 // deeper nodes are leaves whatever their size (duplicates)
  int threads = 0;                    // 0 = all hardware threads
  bool Check(std::string* why) const;
};

struct OctreeStats {
  int levels = 0;  // deepest level + 1
  std::size_t nodes = 0, leaves = 0;
  std::vector<std::size_t> points_per_level;  // points held by the nodes of each level
  std::vector<std::size_t> nodes_per_level;
};

// Points decoded on demand (a COPC file read through a bounded node cache, pipeline/copc_octree.h,
// docs/lod.md "Nodes on demand"): the point array keeps its layout, but a node's span holds its
// points only while the node is resident. A consumer acquires a node before it reads the node's
// span and releases it when done; a node is never evicted while acquired. Thread-safe.
class NodeResidency {
 public:
  virtual ~NodeResidency() = default;
  // Makes node i resident (decoding it if needed) and pins it. With `force` false the request may
  // be refused (false) when the pinned nodes fill the cache's bound: the caller then does without
  // the node (the renderer draws its parent's points there). With `force` the node is always made
  // resident (the bound is exceeded until it is released). Throws InputError on a corrupt chunk.
  virtual bool Acquire(std::uint32_t node, bool force) = 0;
  virtual void Release(std::uint32_t node) = 0;
};

// Acquired nodes of one tree, released together (at Clear or destruction).
class NodePins {
 public:
  NodePins() = default;
  NodePins(const NodePins&) = delete;
  NodePins& operator=(const NodePins&) = delete;
  ~NodePins() { Clear(); }
  // Acquires node i of `residency` (null: every node is always resident, nothing to do).
  bool Acquire(NodeResidency* residency, std::uint32_t node, bool force) {
    if (residency == nullptr) return true;
    if (residency_ != nullptr && residency_ != residency) Clear();
    residency_ = residency;
    if (!residency->Acquire(node, force)) return false;
    nodes_.push_back(node);
    return true;
  }
  void Clear() {
    if (residency_ != nullptr) {
      for (const std::uint32_t n : nodes_) residency_->Release(n);
    }
    nodes_.clear();
  }

 private:
  NodeResidency* residency_ = nullptr;
  std::vector<std::uint32_t> nodes_;
};

// An octree over a point array it owns or maps (cloud/octree_cache.h). Immutable after build,
// except the residency of its nodes' points when it has a NodeResidency.
class Octree {
 public:
  Octree() = default;

  // Builds from a copy of the cloud's points (the cloud is not changed). `spacing` is the scan's
  // median nearest-neighbour spacing (EstimateSpacing): the splat spacing of leaf points.
  static Octree Build(const PointCloud& cloud, double spacing, const OctreeOptions& options = {});
  // Same, taking the points (no copy).
  static Octree Build(PointCloud&& cloud, double spacing, const OctreeOptions& options = {});

  // Reorders `points` in place into node order and returns the node table (breadth-first).
  // `cube_lo` and `cube_side` give the root cube, which must contain every point.
  static std::vector<OctreeNode> BuildInPlace(std::span<Point> points,
                                              const Eigen::Vector3f& cube_lo, float cube_side,
                                              const OctreeOptions& options);
  // The last steps of BuildInPlace, for node tables made elsewhere (pipeline/copc_octree.h): the
  // points of each node of at least kMortonSortedPoints in Morton order of its 16^3 grid, and the
  // tight boxes (box_min, box_max) of every subtree. `table` must be breadth-first with valid
  // spans and cubes; threads >= 1.
  static void SortAndBoundNodes(std::span<Point> points, std::vector<OctreeNode>* table,
                                int threads);
  // Takes points already in node order and their node table (from BuildInPlace or
  // SortAndBoundNodes); computes the world bounding box.
  static Octree FromParts(PointVector&& points, std::vector<OctreeNode>&& nodes,
                          const Eigen::Vector3d& origin, double spacing);
  // The root cube of a set of points: the bounding box's low corner and its longest side (a
  // little enlarged so that no point lies on the high faces).
  static void RootCube(std::span<const Point> points, Eigen::Vector3f* lo, float* side);

  // Wraps storage built elsewhere (the cache): `keep_alive` owns the memory of both spans.
  // `box` is the points' bounding box (world), stored with them so that loading reads no point.
  static Octree FromStorage(std::span<const Point> points, std::span<const OctreeNode> nodes,
                            const Eigen::Vector3d& origin, double spacing, const BoundingBox& box,
                            std::shared_ptr<const void> keep_alive);

  // Decodes nodes on demand (null: every point is present). Set by the COPC node cache.
  NodeResidency* residency() const { return residency_.get(); }
  void set_residency(std::shared_ptr<NodeResidency> r) { residency_ = std::move(r); }
  std::span<const Point> points() const { return points_; }
  std::span<const OctreeNode> nodes() const { return nodes_; }
  const OctreeNode& root() const { return nodes_[0]; }
  const OctreeNode& child(const OctreeNode& node, int octant) const {
    return nodes_[node.first_child + __builtin_popcount(node.child_mask & ((1u << octant) - 1u))];
  }
  const Eigen::Vector3d& origin() const { return origin_; }
  double spacing() const { return spacing_; }  // the scan's median spacing (leaf splats)
  std::size_t size() const { return points_.size(); }
  bool empty() const { return points_.empty(); }
  // Points of the subtree of node i (its own and all its descendants').
  std::uint64_t SubtreeCount(std::size_t i) const { return subtree_[i]; }
  // Bounding box of the points in world coordinates.
  const BoundingBox& box() const { return box_; }
  // Distinct for every tree built or loaded in this process (copies share it): a key for caches
  // of data derived from the tree (render/lod_traversal.h).
  std::uint64_t uid() const { return uid_; }
  OctreeStats Stats() const;

  // The points of the nodes up to `max_points` in breadth-first order (a coarse copy of the scan,
  // e.g. for the report's density map); nodes decoded on demand are acquired while copied.
  PointCloud CoarseCloud(std::size_t max_points) const;

 private:
  void ComputeSubtreeCounts();
  std::span<const Point> points_;
  std::span<const OctreeNode> nodes_;
  std::vector<std::uint64_t> subtree_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double spacing_ = 0.0;
  BoundingBox box_;
  std::uint64_t uid_ = 0;
  std::shared_ptr<const void> storage_;
  std::shared_ptr<NodeResidency> residency_;
};

}  // namespace autotour
