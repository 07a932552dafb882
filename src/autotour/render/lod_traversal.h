#pragma once

// View-dependent selection of LOD octree nodes (cloud/octree.h), then splatting of the selected
// spans: the cost of a frame follows the image, not the scan.
//
// Traversal (as Potree's): nodes are visited in decreasing order of their projected spacing
//     px(node) = s_L * f / max(distance from the eye to the node's tight box, near)
// (f = fx for the pinhole camera, width / 2 pi for the equirectangular one) from a priority queue.
// A node whose subtree's tight box is outside the view frustum (all eight corners beyond one of
// the four side planes, widened by half the largest splat, or behind the near plane) or beyond
// `far` is skipped with its subtree. A visited node is drawn as the runs of its points in view
// (its points are Morton-ordered, octree.cc, so each octant, and each cell of its 4^3 grid, is a
// contiguous run): an octant wholly in view as one run, an octant the frustum cuts as its cells
// that may be in view, an octant or cell wholly outside not at all (the run bounds are found
// by binary search once per node and kept). Its children are queued while px > min_spacing_px.
// The traversal stops when the next node's runs in view would exceed the point budget (by
// default 16 points per pixel: LodOptions::kPointsPerPixel).
//
// Nodes decoded on demand (Octree::residency, docs/lod.md "Nodes on demand"): a node is acquired
// (decoded if absent, synchronously, so that a frame depends on the poses only) before its runs
// are read; if the cache refuses it (its pinned nodes fill the bound) the node is not drawn and
// its parent's points stand for it there, at the parent's level spacing.
//
// Splat spacing. Every level's own points cover every occupied cell of its grid (a node keeps one
// point per cell among the points its ancestors left), so the deepest drawn node of a region
// closes the surface there on its own; a point should be drawn with the spacing of the deepest
// drawn node where it lies, since splats of one size let the nearest centre win each pixel
// (splat_renderer.h) while a larger splat beats smaller ones around it. Hence, per octant run:
//   * a leaf holds the scan at full resolution: the scan's spacing (or the points' own codes);
//   * a node not refined (children not queued): its level spacing s_L (never below the scan's);
//   * in a refined node, the run of octant c: the region spacing of child c if that child was
//     drawn, else s_L; the region spacing of a node is the scan's for a leaf, s_L if it was not
//     refined or a queued child was not drawn, else the finest region spacing of its drawn
//     children.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/se3.h"
#include "autotour/cloud/octree.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::render {

struct LodOptions {
  // Most points drawn per frame; 0: kPointsPerPixel per pixel of the image (1,228,800 at 320x240),
  // so that the cost of a frame follows its size.
  std::size_t point_budget = 0;
  double min_spacing_px = 1.0;  // refine a node while its spacing projects wider (pixels)
  // The automatic budget: the smallest whole number of points per pixel at which the LOD views of
  // the real 7-Scenes kitchen (50 poses, bench/RESULTS.md) are those of a 1.5 M budget; at 1.1 M
  // (14.3 per pixel) a pose falls below 30 dB against the full render.
  static constexpr std::size_t kPointsPerPixel = 16;
  std::size_t BudgetFor(const Intrinsics& intrinsics) const {
    return point_budget != 0 ? point_budget
                             : kPointsPerPixel * static_cast<std::size_t>(intrinsics.width) *
                                   static_cast<std::size_t>(intrinsics.height);
  }
  bool Check(std::string* why) const;
};

struct LodSelection {
  std::vector<PointSpan> spans;  // into octree.points(), one per drawn node, by position
  std::size_t points = 0;        // points drawn
  std::size_t nodes = 0;         // nodes drawn
  bool budget_reached = false;   // the budget stopped the refinement somewhere
};

// Selects the nodes to draw (see the top of the file).
class LodTraversal {
 public:
  void Select(const Octree& octree, const Rigid3& cam_from_world, const Intrinsics& intrinsics,
              const RenderOptions& render, const LodOptions& options, LodSelection* out);

 private:
  std::vector<std::int32_t> state_;     // per node: span index + 1 when drawn, 0 otherwise
  std::vector<std::uint32_t> pending_;  // per drawn node: children queued but not drawn
  std::vector<std::uint8_t> refined_;   // per drawn node: children were queued
  std::vector<std::uint32_t> drawn_;    // node indices drawn (to reset state_)
  std::vector<float> own_;              // per drawn node: its splat spacing
  // Per node, computed when first drawn: the offsets (from its first point) of the runs of the 64
  // cells of its 4^3 grid, cells_[65 i + k] .. cells_[65 i + k + 1] for cell k (Morton order);
  // kUnknownCells until then. Of the tree with uid cells_tree_.
  static constexpr std::uint32_t kUnknownCells = 0xffffffffu;
  std::uint64_t cells_tree_ = 0;
  std::vector<std::uint32_t> cells_;
  // Nodes decoded on demand (Octree::residency) that the last selection draws: pinned until the
  // next Select (or the traversal's end), so that the splatting reads them.
  NodePins pins_;
};

// Traversal + SplatRenderer: renders an octree as the explorer sees it.
class LodRenderer {
 public:
  LodRenderer(const RenderOptions& render = {}, const LodOptions& lod = {});
  void Render(const Octree& octree, const Rigid3& cam_from_world, const Intrinsics& intrinsics,
              Frame* frame);
  const LodSelection& selection() const { return selection_; }
  const SplatRenderer& renderer() const { return renderer_; }
  const LodOptions& lod_options() const { return lod_; }
  double select_ms() const { return select_ms_; }

 private:
  SplatRenderer renderer_;
  LodOptions lod_;
  LodTraversal traversal_;
  LodSelection selection_;
  double select_ms_ = 0.0;
};

}  // namespace autotour::render
