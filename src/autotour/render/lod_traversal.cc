#include "autotour/render/lod_traversal.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <span>

#include "autotour/core/error.h"

namespace autotour::render {

bool LodOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(std::isfinite(min_spacing_px) && min_spacing_px > 0)) {
    return fail("the LOD min_spacing_px must be positive and finite");
  }
  return true;
}

namespace {

struct Frustum {
  bool pinhole = true;
  Eigen::Matrix3d r;    // cam_from_cloud rotation
  Eigen::Vector3d t;    // cam_from_cloud translation
  Eigen::Vector3d eye;  // in cloud coordinates
  double fx = 0, fy = 0, cx = 0, cy = 0, w = 0, h = 0, margin = 0, near = 0, far = 0;

  // False if the node's tight box is certainly outside the view.
  bool Visible(const OctreeNode& n, double* distance) const {
    return Visible(Eigen::Vector3d(n.box_min[0], n.box_min[1], n.box_min[2]),
                   Eigen::Vector3d(n.box_max[0], n.box_max[1], n.box_max[2]), distance);
  }
  bool Visible(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double* distance) const {
    return Classify(lo, hi, distance) != kOutside;
  }
  // kOutside: certainly outside the view; kInside: wholly inside (every corner within the four
  // widened side planes and in front of the near plane, the farthest corner nearer than `far`);
  // kPartial otherwise.
  enum Class { kOutside, kPartial, kInside };
  Class Classify(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double* distance) const {
    if (!(lo.array() <= hi.array()).all()) return kOutside;  // no point below
    const Eigen::Vector3d d = (lo - eye).cwiseMax(eye - hi).cwiseMax(0.0);
    *distance = d.norm();
    if (*distance > far) return kOutside;
    const bool within_far =
        std::isinf(far) || ((lo - eye).cwiseAbs().cwiseMax((hi - eye).cwiseAbs())).norm() < far;
    if (!pinhole) return within_far ? kInside : kPartial;
    // Out-codes of the eight corners against near, left, right, top, bottom.
    unsigned all = 0x1f, any = 0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d x((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                              (c & 4) ? hi.z() : lo.z());
      const Eigen::Vector3d p = r * x + t;
      unsigned code = 0;
      if (p.z() < near) code |= 1;
      if (fx * p.x() + (cx + 0.5 + margin) * p.z() < 0) code |= 2;
      if (-fx * p.x() + (w - 0.5 + margin - cx) * p.z() < 0) code |= 4;
      if (fy * p.y() + (cy + 0.5 + margin) * p.z() < 0) code |= 8;
      if (-fy * p.y() + (h - 0.5 + margin - cy) * p.z() < 0) code |= 16;
      all &= code;
      any |= code;
      if (all == 0 && any != 0) return kPartial;
    }
    if (all != 0) return kOutside;
    return within_far ? kInside : kPartial;
  }
};

}  // namespace

void LodTraversal::Select(const Octree& octree, const Rigid3& cam_from_world,
                          const Intrinsics& intrinsics, const RenderOptions& render,
                          const LodOptions& options, LodSelection* out) {
  out->spans.clear();
  out->points = 0;
  out->nodes = 0;
  out->budget_reached = false;
  pins_.Clear();
  if (octree.empty()) return;
  NodeResidency* residency = octree.residency();
  const std::size_t budget = options.BudgetFor(intrinsics);
  const auto nodes = octree.nodes();
  if (state_.size() != nodes.size()) state_.assign(nodes.size(), 0);
  if (cells_tree_ != octree.uid()) {
    cells_.assign(65 * nodes.size(), kUnknownCells);
    cells_tree_ = octree.uid();
  }
  Frustum f;
  f.pinhole = render.projection == Projection::kPinhole;
  f.r = cam_from_world.rotation;
  f.t = cam_from_world.rotation * octree.origin() + cam_from_world.translation;
  f.eye = -f.r.transpose() * f.t;
  f.fx = intrinsics.fx;
  f.fy = intrinsics.fy;
  f.cx = intrinsics.cx;
  f.cy = intrinsics.cy;
  f.w = intrinsics.width;
  f.h = intrinsics.height;
  f.margin = 0.5 * render.max_splat_px;
  f.near = std::max(render.near, 1e-9);
  f.far = render.far;
  const double focal = f.pinhole ? std::max(intrinsics.fx, intrinsics.fy)
                                 : intrinsics.width / (2.0 * std::numbers::pi);
  // Projected spacing at the nearest point of the node's box (inside it: as if at the near
  // distance).
  auto projected = [&](const OctreeNode& n, double distance) {
    return static_cast<double>(n.spacing) * focal / std::max(distance, f.near);
  };
  struct Item {
    double px;
    std::uint32_t node, parent_slot;  // parent_slot: index in drawn_ of the parent + 1 (0: root)
    bool operator<(const Item& o) const { return px != o.px ? px < o.px : node > o.node; }
  };
  std::priority_queue<Item> queue;
  drawn_.clear();
  pending_.clear();
  refined_.clear();
  double root_distance = 0;
  if (f.Visible(nodes[0], &root_distance)) queue.push({projected(nodes[0], root_distance), 0, 0});
  // Per drawn node, its runs in view: the points of its octants, and of the 4^3 grid's cells in
  // an octant the frustum cuts (pinhole: each cell's cube clipped to the node's tight box). Octants
  // and cells wholly outside are skipped, so the budget pays for points in view.
  struct Run {
    std::uint64_t begin, end;
    std::uint8_t octant;
  };
  thread_local std::vector<Run> runs;                  // of all drawn nodes, node after node
  thread_local std::vector<std::uint32_t> runs_first;  // per drawn node: its first run; + 1 end
  thread_local std::vector<Run> node_runs;
  runs.clear();
  runs_first.assign(1, 0);
  const auto points = octree.points();
  while (!queue.empty()) {
    const Item item = queue.top();
    const OctreeNode& n = nodes[item.node];
    if (!pins_.Acquire(residency, item.node, /*force=*/false)) {
      queue.pop();  // not drawn: the parent's points stand for it (its pending_ stays counted)
      continue;
    }
    node_runs.clear();
    std::uint64_t count = 0;
    if (n.count < kMortonSortedPoints) {  // not sorted (cloud/octree.h): one run
      node_runs.push_back({n.first, n.first + n.count, 0});
      count = n.count;
    } else {
      const Eigen::Vector3d box_lo(n.box_min[0], n.box_min[1], n.box_min[2]);
      const Eigen::Vector3d box_hi(n.box_max[0], n.box_max[1], n.box_max[2]);
      // Widened a little: the sort's cell arithmetic may put a boundary point in a neighbour.
      const Eigen::Vector3d pad = Eigen::Vector3d::Constant(1e-5 * n.side);
      auto classify = [&](int level, std::uint32_t morton) {
        const double side = n.side / static_cast<double>(1 << level);
        const Eigen::Vector3d lo = MortonCellCorner(n, level, morton);
        const Eigen::Vector3d hi = (lo.array() + side).matrix().cwiseMin(box_hi);
        double unused = 0;
        return f.Classify(lo.cwiseMax(box_lo) - pad, hi + pad, &unused);
      };
      std::uint32_t* cells = &cells_[65 * static_cast<std::size_t>(item.node)];
      if (cells[0] == kUnknownCells) {
        std::uint64_t runs_of_cells[65];
        MortonGridRuns(n, points, runs_of_cells);
        for (int k = 0; k <= 64; ++k)
          cells[k] = static_cast<std::uint32_t>(runs_of_cells[k] - n.first);
      }
      std::uint64_t ob[9];
      for (std::uint32_t c = 0; c <= 8; ++c) ob[c] = n.first + cells[8 * c];
      for (std::uint32_t c = 0; c < 8; ++c) {
        if (ob[c + 1] == ob[c]) continue;
        const auto octant_class = f.pinhole ? classify(1, c) : Frustum::kInside;
        if (octant_class == Frustum::kOutside) continue;
        if (octant_class == Frustum::kInside) {
          node_runs.push_back({ob[c], ob[c + 1], static_cast<std::uint8_t>(c)});
          count += ob[c + 1] - ob[c];
          continue;
        }
        std::uint64_t cb[9];
        for (std::uint32_t k = 0; k <= 8; ++k) cb[k] = n.first + cells[8 * c + k];
        for (std::uint32_t k = 0; k < 8; ++k) {
          if (cb[k + 1] == cb[k] || classify(2, 8 * c + k) == Frustum::kOutside) continue;
          if (!node_runs.empty() && node_runs.back().end == cb[k] && node_runs.back().octant == c) {
            node_runs.back().end = cb[k + 1];  // adjacent cells of one octant: one run
          } else {
            node_runs.push_back({cb[k], cb[k + 1], static_cast<std::uint8_t>(c)});
          }
          count += cb[k + 1] - cb[k];
        }
      }
    }
    if (!drawn_.empty() && out->points + count > budget) {
      out->budget_reached = true;
      break;
    }
    queue.pop();
    runs.insert(runs.end(), node_runs.begin(), node_runs.end());
    runs_first.push_back(static_cast<std::uint32_t>(runs.size()));
    drawn_.push_back(item.node);
    pending_.push_back(0);
    refined_.push_back(0);
    const auto slot = static_cast<std::uint32_t>(drawn_.size());  // slot of this node + 1
    state_[item.node] = static_cast<std::int32_t>(slot);
    if (item.parent_slot != 0) --pending_[item.parent_slot - 1];
    out->points += count;
    if (n.is_leaf() || item.px <= options.min_spacing_px) continue;
    refined_[slot - 1] = 1;
    for (int k = 0; k < n.child_count(); ++k) {
      const std::uint32_t c = n.first_child + static_cast<std::uint32_t>(k);
      double distance = 0;
      if (!f.Visible(nodes[c], &distance)) continue;
      queue.push({projected(nodes[c], distance), c, slot});
      ++pending_[slot - 1];
    }
  }
  // Splat spacing, bottom-up (children were drawn after their parents): see the top of the
  // header.
  const auto scan_spacing = static_cast<float>(octree.spacing());
  own_.assign(drawn_.size(), 0.0f);
  for (std::size_t i = drawn_.size(); i-- > 0;) {
    const OctreeNode& n = nodes[drawn_[i]];
    float spacing = std::max(n.spacing, scan_spacing);
    if (n.is_leaf()) {
      spacing = scan_spacing;
    } else if (refined_[i] != 0 && pending_[i] == 0) {
      float finest = std::numeric_limits<float>::infinity();
      for (int k = 0; k < n.child_count(); ++k) {
        const std::int32_t slot = state_[n.first_child + static_cast<std::uint32_t>(k)];
        if (slot != 0) finest = std::min(finest, own_[static_cast<std::size_t>(slot - 1)]);
      }
      if (std::isfinite(finest)) spacing = finest;
    }
    own_[i] = spacing;
  }
  // Spans: the runs in view; in a refined node, a run of octant c takes the spacing of child c
  // when that child was drawn (its region's finest), else the node's level spacing.
  out->spans.reserve(runs.size());
  for (std::size_t i = 0; i < drawn_.size(); ++i) {
    const OctreeNode& n = nodes[drawn_[i]];
    const bool refined = !n.is_leaf() && refined_[i] != 0;
    for (std::uint32_t r = runs_first[i]; r < runs_first[i + 1]; ++r) {
      const Run& run = runs[r];
      const int c = run.octant;
      float spacing = own_[i];
      if (refined) {
        spacing = std::max(n.spacing, scan_spacing);
        if (n.child_mask & (1u << c)) {
          const std::uint32_t child =
              n.first_child +
              static_cast<std::uint32_t>(__builtin_popcount(n.child_mask & ((1u << c) - 1u)));
          const std::int32_t slot = state_[child];
          if (slot != 0) spacing = own_[static_cast<std::size_t>(slot - 1)];
        }
      }
      PointSpan span{run.begin, run.end - run.begin, spacing};
      if (!out->spans.empty() && out->spans.back().begin + out->spans.back().count == span.begin &&
          out->spans.back().spacing == span.spacing) {
        out->spans.back().count += span.count;  // merge adjacent runs of one spacing
      } else {
        out->spans.push_back(span);
      }
    }
  }
  for (const std::uint32_t node : drawn_) state_[node] = 0;
  out->nodes = drawn_.size();
  std::sort(out->spans.begin(), out->spans.end(),
            [](const PointSpan& a, const PointSpan& b) { return a.begin < b.begin; });
}

LodRenderer::LodRenderer(const RenderOptions& render, const LodOptions& lod)
    : renderer_(render), lod_(lod) {
  std::string why;
  if (!lod_.Check(&why)) throw InputError("invalid LOD options: " + why);
}

void LodRenderer::Render(const Octree& octree, const Rigid3& cam_from_world,
                         const Intrinsics& intrinsics, Frame* frame) {
  const auto t0 = std::chrono::steady_clock::now();
  traversal_.Select(octree, cam_from_world, intrinsics, renderer_.options(), lod_, &selection_);
  select_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  renderer_.Render(octree.points(), selection_.spans, octree.origin(), cam_from_world, intrinsics,
                   frame);
}

}  // namespace autotour::render
