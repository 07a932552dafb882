#pragma once

// View-dependent selection of LOD octree nodes (cloud/octree.h), then splatting of the selected
// spans: the cost of a frame follows the image, not the scan.
//
// Traversal (as Potree's): nodes are visited in decreasing order of their projected spacing
//     px(node) = s_L * f / max(distance from the eye to the node's tight box, near)
// (f = fx for the pinhole camera, width / 2 pi for the equirectangular one) from a priority queue.
// A node whose subtree's tight box is outside the view frustum (all eight corners beyond one of
// the four side planes, widened by half the largest splat, or behind the near plane) or beyond
// `far` is skipped with its subtree. A visited node is drawn as its octant runs (its points are
// Morton-ordered, octree.cc), each culled on its own; its children are queued while
// px > min_spacing_px. The traversal stops when the next node's visible runs would exceed the
// point budget.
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
  std::size_t point_budget = 1'500'000;  // most points drawn per frame
  double min_spacing_px = 1.0;           // refine a node while its spacing projects wider (pixels)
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
  std::vector<std::int32_t> state_;  // per node: span index + 1 when drawn, 0 otherwise
  std::vector<std::uint32_t> pending_;  // per drawn node: children queued but not drawn
  std::vector<std::uint8_t> refined_;   // per drawn node: children were queued
  std::vector<std::uint32_t> drawn_;    // node indices drawn (to reset state_)
  std::vector<float> own_;              // per drawn node: its splat spacing
};

// Traversal + SplatRenderer: renders an octree as the explorer sees it.
class LodRenderer {
 public:
  LodRenderer(const RenderOptions& render = {}, const LodOptions& lod = {});
  void Render(const Octree& octree, const Rigid3& cam_from_world, const Intrinsics& intrinsics, Frame* frame);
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
