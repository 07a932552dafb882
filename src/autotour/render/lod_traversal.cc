#include "autotour/render/lod_traversal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <array>
#include <queue>
#include <span>

#include "autotour/core/error.h"

namespace autotour::render {

bool LodOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (point_budget < 1) return fail("the LOD point budget must be >= 1");
  if (!(std::isfinite(min_spacing_px) && min_spacing_px > 0)) {
    return fail("the LOD min_spacing_px must be positive and finite");
  }
  return true;
}

namespace {

struct Frustum {
  bool pinhole = true;
  Eigen::Matrix3d r;     // cam_from_cloud rotation
  Eigen::Vector3d t;     // cam_from_cloud translation
  Eigen::Vector3d eye;   // in cloud coordinates
  double fx = 0, fy = 0, cx = 0, cy = 0, w = 0, h = 0, margin = 0, near = 0, far = 0;

  // False if the node's tight box is certainly outside the view.
  bool Visible(const OctreeNode& n, double* distance) const {
    return Visible(Eigen::Vector3d(n.box_min[0], n.box_min[1], n.box_min[2]),
                   Eigen::Vector3d(n.box_max[0], n.box_max[1], n.box_max[2]), distance);
  }
  bool Visible(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double* distance) const {
    if (!(lo.array() <= hi.array()).all()) return false;  // no point below
    const Eigen::Vector3d d = (lo - eye).cwiseMax(eye - hi).cwiseMax(0.0);
    *distance = d.norm();
    if (*distance > far) return false;
    if (!pinhole) return true;
    // Out-codes of the eight corners against near, left, right, top, bottom.
    unsigned all = 0x1f;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d x((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
      const Eigen::Vector3d p = r * x + t;
      unsigned code = 0;
      if (p.z() < near) code |= 1;
      if (fx * p.x() + (cx + 0.5 + margin) * p.z() < 0) code |= 2;
      if (-fx * p.x() + (w - 0.5 + margin - cx) * p.z() < 0) code |= 4;
      if (fy * p.y() + (cy + 0.5 + margin) * p.z() < 0) code |= 8;
      if (-fy * p.y() + (h - 0.5 + margin - cy) * p.z() < 0) code |= 16;
      all &= code;
      if (all == 0) return true;
    }
    return all == 0;
  }
};

// The points of a node are in Morton order of a 16^3 grid of its cube (octree.cc), so the points
// of each octant are a contiguous run: splits [first, first + count) at the octant boundaries
// (binary search with the same arithmetic as the sort). bounds[c]..bounds[c + 1] is octant c.
void OctantBounds(const OctreeNode& n, std::span<const Point> points, std::uint64_t bounds[9]) {
  const float scale = 16.0f / n.side;
  auto octant = [&](const Point& p) {
    auto c = [&](float x, float low) { return std::clamp(static_cast<int>((x - low) * scale), 0, 15) >> 3; };
    return c(p.x, n.lo[0]) | (c(p.y, n.lo[1]) << 1) | (c(p.z, n.lo[2]) << 2);
  };
  bounds[0] = n.first;
  bounds[8] = n.first + n.count;
  if (n.count < 64) {  // not sorted (octree.cc): one run, reported as octant 0
    for (int c = 1; c < 8; ++c) bounds[c] = bounds[8];
    return;
  }
  for (int c = 1; c < 8; ++c) {
    std::uint64_t lo = bounds[c - 1], hi = bounds[8];
    while (lo < hi) {
      const std::uint64_t mid = lo + (hi - lo) / 2;
      if (octant(points[mid]) < c) lo = mid + 1; else hi = mid;
    }
    bounds[c] = lo;
  }
}

}  // namespace

void LodTraversal::Select(const Octree& octree, const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                          const RenderOptions& render, const LodOptions& options, LodSelection* out) {
  out->spans.clear();
  out->points = 0;
  out->nodes = 0;
  out->budget_reached = false;
  if (octree.empty()) return;
  const auto nodes = octree.nodes();
  if (state_.size() != nodes.size()) state_.assign(nodes.size(), 0);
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
  // Projected spacing at the nearest point of the node's box (inside it: as if at the near distance).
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
  // Per drawn node: its octant runs, and which of them are in view (pinhole: the octant's cube
  // clipped to the tight box).
  thread_local std::vector<std::array<std::uint64_t, 9>> runs;
  thread_local std::vector<std::uint8_t> runs_visible;
  runs.clear();
  runs_visible.clear();
  const auto points = octree.points();
  while (!queue.empty()) {
    const Item item = queue.top();
    const OctreeNode& n = nodes[item.node];
    std::array<std::uint64_t, 9> b{};
    OctantBounds(n, points, b.data());
    std::uint8_t visible = 0xff;
    std::uint64_t count = 0;
    for (int c = 0; c < 8; ++c) {
      if (b[c + 1] == b[c]) continue;
      if (f.pinhole && n.count >= 64) {
        const double half = 0.5 * n.side;
        Eigen::Vector3d lo(n.lo[0] + ((c & 1) ? half : 0.0), n.lo[1] + ((c & 2) ? half : 0.0), n.lo[2] + ((c & 4) ? half : 0.0));
        Eigen::Vector3d hi = lo.array() + half;
        lo = lo.cwiseMax(Eigen::Vector3d(n.box_min[0], n.box_min[1], n.box_min[2]));
        hi = hi.cwiseMin(Eigen::Vector3d(n.box_max[0], n.box_max[1], n.box_max[2]));
        // Widened a little: the sort's cell arithmetic may put a boundary point in a neighbour.
        const Eigen::Vector3d pad = Eigen::Vector3d::Constant(1e-5 * n.side);
        double unused = 0;
        if (!f.Visible(lo - pad, hi + pad, &unused)) {
          visible &= static_cast<std::uint8_t>(~(1u << c));
          continue;
        }
      }
      count += b[c + 1] - b[c];
    }
    if (!drawn_.empty() && out->points + count > options.point_budget) {
      out->budget_reached = true;
      break;
    }
    queue.pop();
    runs.push_back(b);
    runs_visible.push_back(visible);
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
  // Spans: the visible octant runs; in a refined node, the run of octant c takes the spacing of
  // child c when that child was drawn (its region's finest), else the node's level spacing.
  out->spans.reserve(2 * drawn_.size());
  for (std::size_t i = 0; i < drawn_.size(); ++i) {
    const OctreeNode& n = nodes[drawn_[i]];
    const auto& b = runs[i];
    const bool refined = !n.is_leaf() && refined_[i] != 0;
    for (int c = 0; c < 8; ++c) {
      if (b[c + 1] == b[c] || !(runs_visible[i] & (1u << c))) continue;
      float spacing = own_[i];
      if (refined) {
        spacing = std::max(n.spacing, scan_spacing);
        if (n.child_mask & (1u << c)) {
          const std::uint32_t child = n.first_child + static_cast<std::uint32_t>(__builtin_popcount(n.child_mask & ((1u << c) - 1u)));
          const std::int32_t slot = state_[child];
          if (slot != 0) spacing = own_[static_cast<std::size_t>(slot - 1)];
        }
      }
      PointSpan span{b[c], b[c + 1] - b[c], spacing};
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

LodRenderer::LodRenderer(const RenderOptions& render, const LodOptions& lod) : renderer_(render), lod_(lod) {
  std::string why;
  if (!lod_.Check(&why)) throw InputError("invalid LOD options: " + why);
}

void LodRenderer::Render(const Octree& octree, const Rigid3& cam_from_world, const Intrinsics& intrinsics,
                         Frame* frame) {
  const auto t0 = std::chrono::steady_clock::now();
  traversal_.Select(octree, cam_from_world, intrinsics, renderer_.options(), lod_, &selection_);
  select_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  renderer_.Render(octree.points(), selection_.spans, octree.origin(), cam_from_world, intrinsics, frame);
}

}  // namespace autotour::render
