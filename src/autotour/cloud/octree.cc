#include "autotour/cloud/octree.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <utility>

#include "autotour/core/error.h"
#include "autotour/core/parallel.h"

namespace autotour {

bool OctreeOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (leaf_points < 1) return fail("octree leaf_points must be >= 1");
  if (max_level < 0 || max_level > 30) return fail("octree max_level must be in [0, 30]");
  if (threads < 0) return fail("octree threads must be >= 0");
  return true;
}

namespace {

constexpr std::uint8_t kKept = 8;  // tag of a point kept by the node being split
constexpr std::size_t kGridBits = static_cast<std::size_t>(kGridCells) * kGridCells * kGridCells;

// A node while building: children are references (tree << 32 | index) into the trees of the
// build (tree 0 = the top levels, built serially; tree t > 0 = the subtree of task t).
struct BuildNode {
  float lo[3];
  float side;
  std::uint64_t first;
  std::uint32_t count;
  std::uint8_t level;
  std::int64_t child[8];
};

struct ThreadState {
  std::vector<std::uint64_t> bits = std::vector<std::uint64_t>(kGridBits / 64, 0);
  std::vector<std::uint32_t> kept_cells;
};

struct Task {
  std::int64_t ref;  // the placeholder in tree 0 is replaced by tree `index + 1`, node 0
  float lo[3];
  float side;
  std::uint64_t begin, end;
  std::uint8_t level;
};

class Builder {
 public:
  Builder(std::span<Point> points, const OctreeOptions& options)
      : pts_(points), options_(options), tags_(points.size()) {}

  // Splits node [b, e) once: tags, then the 9-way in-place permutation (kept points first, then
  // octants 0..7). Returns false if the node is a leaf. counts[8] = kept, counts[c] = octant c.
  bool Split(std::uint64_t b, std::uint64_t e, const float lo[3], float side, int level,
             ThreadState* ts, std::uint64_t counts[9]) {
    const std::uint64_t n = e - b;
    if (n <= options_.leaf_points || level >= options_.max_level) return false;
    std::fill(counts, counts + 9, 0);
    const float scale = static_cast<float>(kGridCells) / side;
    constexpr int kMax = kGridCells - 1;
    std::uint64_t* bits = ts->bits.data();
    ts->kept_cells.clear();
    Point* p = pts_.data();
    std::uint8_t* tag = tags_.data();
    for (std::uint64_t i = b; i < e; ++i) {
      const int cx = std::clamp(static_cast<int>((p[i].x - lo[0]) * scale), 0, kMax);
      const int cy = std::clamp(static_cast<int>((p[i].y - lo[1]) * scale), 0, kMax);
      const int cz = std::clamp(static_cast<int>((p[i].z - lo[2]) * scale), 0, kMax);
      const auto cell = static_cast<std::uint32_t>((cx << 14) | (cy << 7) | cz);
      const std::uint64_t bit = std::uint64_t{1} << (cell & 63u);
      if ((bits[cell >> 6] & bit) == 0) {
        bits[cell >> 6] |= bit;
        ts->kept_cells.push_back(cell);
        tag[i] = kKept;
        p[i].spacing_code = 0;  // inner-node points render with the span's spacing
      } else {
        tag[i] = static_cast<std::uint8_t>((cx >> 6) | ((cy >> 6) << 1) | ((cz >> 6) << 2));
      }
      ++counts[tag[i]];
    }
    for (const std::uint32_t cell : ts->kept_cells) bits[cell >> 6] = 0;
    // Bucket order: kept (8), then 0..7.
    std::uint64_t next[9], end[9];
    next[kKept] = b;
    end[kKept] = b + counts[kKept];
    std::uint64_t at = end[kKept];
    for (int c = 0; c < 8; ++c) {
      next[c] = at;
      at += counts[c];
      end[c] = at;
    }
    constexpr int kOrder[9] = {kKept, 0, 1, 2, 3, 4, 5, 6, 7};
    for (const int k : kOrder) {
      while (next[k] < end[k]) {
        const std::uint64_t i = next[k];
        const std::uint8_t t = tag[i];
        if (t == k) {
          ++next[k];
          continue;
        }
        const std::uint64_t j = next[t]++;
        std::swap(p[i], p[j]);
        std::swap(tag[i], tag[j]);
      }
    }
    return true;
  }

  // Builds the subtree of [b, e) into `tree`, returning its index there. With `tasks` non-null
  // (the top levels), nodes of at most task_points points become tasks instead.
  std::int64_t Build(std::vector<BuildNode>* tree, std::uint64_t b, std::uint64_t e,
                     const float lo[3], float side, int level, ThreadState* ts,
                     std::vector<Task>* tasks, std::uint64_t task_points) {
    const auto index = static_cast<std::int64_t>(tree->size());
    BuildNode node{};
    std::copy(lo, lo + 3, node.lo);
    node.side = side;
    node.level = static_cast<std::uint8_t>(level);
    node.first = b;
    node.count = static_cast<std::uint32_t>(e - b);
    std::fill(node.child, node.child + 8, -1);
    tree->push_back(node);
    if (tasks != nullptr && e - b <= task_points && e - b > options_.leaf_points) {
      tasks->push_back(
          Task{index, {lo[0], lo[1], lo[2]}, side, b, e, static_cast<std::uint8_t>(level)});
      return index;
    }
    std::uint64_t counts[9];
    if (!Split(b, e, lo, side, level, ts, counts)) {
      AT_CHECK_MSG(e - b <= 0xffffffffull, "an octree leaf holds more than 2^32 points");
      return index;
    }
    (*tree)[index].count = static_cast<std::uint32_t>(counts[kKept]);
    std::uint64_t at = b + counts[kKept];
    const float half = 0.5f * side;
    for (int c = 0; c < 8; ++c) {
      if (counts[c] == 0) continue;
      const float child_lo[3] = {lo[0] + ((c & 1) ? half : 0.0f), lo[1] + ((c & 2) ? half : 0.0f),
                                 lo[2] + ((c & 4) ? half : 0.0f)};
      const std::int64_t ci =
          Build(tree, at, at + counts[c], child_lo, half, level + 1, ts, tasks, task_points);
      (*tree)[index].child[c] = ci;  // tree 0 or the same task tree: index within `tree`
      at += counts[c];
    }
    return index;
  }

 private:
  std::span<Point> pts_;
  OctreeOptions options_;
  std::vector<std::uint8_t> tags_;
};

}  // namespace

void Octree::RootCube(std::span<const Point> points, Eigen::Vector3f* lo, float* side) {
  Eigen::Array3f mn = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Array3f mx = -mn;
  for (const Point& p : points) {
    const Eigen::Array3f x(p.x, p.y, p.z);
    mn = mn.min(x);
    mx = mx.max(x);
  }
  if (points.empty()) {
    *lo = Eigen::Vector3f::Zero();
    *side = 1.0f;
    return;
  }
  const float extent = (mx - mn).maxCoeff();
  const float magnitude = std::max(mn.abs().maxCoeff(), mx.abs().maxCoeff());
  *lo = mn.matrix();
  *side =
      extent > 0 ? extent * (1.0f + 1e-5f) + magnitude * 1e-6f : std::max(1.0f, magnitude * 1e-6f);
}

std::vector<OctreeNode> Octree::BuildInPlace(std::span<Point> points,
                                             const Eigen::Vector3f& cube_lo, float cube_side,
                                             const OctreeOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "octree options");
  AT_CHECK(cube_side > 0);
  const int threads = options.threads > 0 ? options.threads : DefaultThreadCount();
  Builder builder(points, options);
  std::vector<std::vector<BuildNode>> trees(1);
  std::vector<Task> tasks;
  ThreadState top_state;
  const float lo[3] = {cube_lo.x(), cube_lo.y(), cube_lo.z()};
  // Top levels serially until the nodes are small enough to share out (16 tasks a thread).
  const std::uint64_t task_points =
      threads > 1 ? std::max<std::uint64_t>(options.leaf_points, points.size() / (16 * threads))
                  : 0;
  builder.Build(&trees[0], 0, points.size(), lo, cube_side, 0, &top_state,
                threads > 1 ? &tasks : nullptr, task_points);
  // Largest tasks first, taken dynamically.
  std::vector<std::size_t> order(tasks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto na = tasks[a].end - tasks[a].begin, nb = tasks[b].end - tasks[b].begin;
    return na != nb ? na > nb : a < b;
  });
  trees.resize(1 + tasks.size());
  std::atomic<std::size_t> next{0};
  ParallelChunks(static_cast<std::size_t>(threads), threads, [&](std::size_t, std::size_t, int) {
    ThreadState ts;
    for (std::size_t k = next++; k < order.size(); k = next++) {
      const Task& t = tasks[order[k]];
      builder.Build(&trees[1 + order[k]], t.begin, t.end, t.lo, t.side, t.level, &ts, nullptr, 0);
    }
  });
  // Task roots replace their placeholders in tree 0.
  auto ref = [](std::size_t tree, std::int64_t index) {
    return static_cast<std::int64_t>((static_cast<std::uint64_t>(tree) << 32) |
                                     static_cast<std::uint64_t>(index));
  };
  std::vector<std::int64_t> placeholder_task(trees[0].size(), -1);
  for (std::size_t t = 0; t < tasks.size(); ++t)
    placeholder_task[static_cast<std::size_t>(tasks[t].ref)] = static_cast<std::int64_t>(t);
  auto resolve = [&](std::size_t tree, std::int64_t index) -> std::int64_t {
    if (tree == 0 && placeholder_task[static_cast<std::size_t>(index)] >= 0) {
      return ref(1 + static_cast<std::size_t>(placeholder_task[static_cast<std::size_t>(index)]),
                 0);
    }
    return ref(tree, index);
  };
  auto get = [&](std::int64_t r) -> const BuildNode& {
    return trees[static_cast<std::size_t>(static_cast<std::uint64_t>(r) >> 32)]
                [static_cast<std::size_t>(r & 0xffffffff)];
  };
  // Breadth-first table.
  std::vector<OctreeNode> table;
  std::vector<std::int64_t> refs;
  std::size_t total = 0;
  for (const auto& t : trees) total += t.size();
  table.reserve(total);
  refs.reserve(total);
  auto convert = [](const BuildNode& b) {
    OctreeNode n{};
    std::copy(b.lo, b.lo + 3, n.lo);
    n.side = b.side;
    n.first = b.first;
    n.count = b.count;
    n.level = b.level;
    n.spacing = b.side / static_cast<float>(kGridCells);
    return n;
  };
  refs.push_back(resolve(0, 0));
  table.push_back(convert(get(refs[0])));
  for (std::size_t i = 0; i < table.size(); ++i) {
    const std::int64_t r = refs[i];
    const std::size_t tree = static_cast<std::size_t>(static_cast<std::uint64_t>(r) >> 32);
    const BuildNode b = get(r);
    std::uint8_t mask = 0;
    const auto first_child = static_cast<std::uint32_t>(table.size());
    for (int c = 0; c < 8; ++c) {
      if (b.child[c] < 0) continue;
      mask |= static_cast<std::uint8_t>(1u << c);
      const std::int64_t cr = resolve(tree, b.child[c]);
      refs.push_back(cr);
      table.push_back(convert(get(cr)));
    }
    table[i].child_mask = mask;
    table[i].first_child = mask != 0 ? first_child : 0;
  }
  SortAndBoundNodes(points, &table, threads);
  return table;
}

void Octree::SortAndBoundNodes(std::span<Point> points, std::vector<OctreeNode>* table,
                               int threads) {
  std::vector<OctreeNode>& nodes = *table;
  // Within each node, the points in Morton order of a 16^3 grid of its cube (counting sort): the
  // splatting of a node then writes the z-buffer coherently instead of at random (the selection
  // passes leave the points of a node scattered). The tree itself does not change.
  {
    std::atomic<std::size_t> next_node{0};
    ParallelChunks(static_cast<std::size_t>(threads), threads, [&](std::size_t, std::size_t, int) {
      std::vector<Point> tmp;
      std::vector<std::uint32_t> start(4097);
      std::vector<std::uint16_t> key;
      for (std::size_t i = next_node++; i < nodes.size(); i = next_node++) {
        const OctreeNode& n = nodes[i];
        if (n.count < kMortonSortedPoints) continue;
        Point* p = points.data() + n.first;
        key.resize(n.count);
        std::fill(start.begin(), start.end(), 0u);
        for (std::uint32_t k = 0; k < n.count; ++k) {
          key[k] = static_cast<std::uint16_t>(MortonCell(n, p[k], 4));
          ++start[key[k] + 1u];
        }
        for (std::size_t b = 1; b < start.size(); ++b) start[b] += start[b - 1];
        tmp.resize(n.count);
        for (std::uint32_t k = 0; k < n.count; ++k) tmp[start[key[k]]++] = p[k];
        std::copy(tmp.begin(), tmp.end(), p);
      }
    });
  }
  // Tight boxes: each node's own points (in parallel), then bottom-up (children follow parents).
  ParallelChunks(nodes.size(), threads, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      OctreeNode& n = nodes[i];
      float mn[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                     std::numeric_limits<float>::infinity()};
      float mx[3] = {-mn[0], -mn[1], -mn[2]};
      for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
        const Point& p = points[k];
        mn[0] = std::min(mn[0], p.x), mx[0] = std::max(mx[0], p.x);
        mn[1] = std::min(mn[1], p.y), mx[1] = std::max(mx[1], p.y);
        mn[2] = std::min(mn[2], p.z), mx[2] = std::max(mx[2], p.z);
      }
      std::copy(mn, mn + 3, n.box_min);
      std::copy(mx, mx + 3, n.box_max);
    }
  });
  for (std::size_t i = nodes.size(); i-- > 0;) {
    OctreeNode& n = nodes[i];
    for (int k = 0; k < n.child_count(); ++k) {
      const OctreeNode& c = nodes[n.first_child + static_cast<std::size_t>(k)];
      for (int a = 0; a < 3; ++a) {
        n.box_min[a] = std::min(n.box_min[a], c.box_min[a]);
        n.box_max[a] = std::max(n.box_max[a], c.box_max[a]);
      }
    }
  }
}

void SplitMortonCell(const OctreeNode& n, std::span<const Point> points, int level,
                     std::uint32_t parent, std::uint64_t lo, std::uint64_t hi,
                     std::uint64_t bounds[9]) {
  bounds[0] = lo;
  bounds[8] = hi;
  for (std::uint32_t k = 1; k < 8; ++k) {
    std::uint64_t a = bounds[k - 1], b = hi;
    while (a < b) {
      const std::uint64_t mid = a + (b - a) / 2;
      if (MortonCell(n, points[mid], level) < 8 * parent + k)
        a = mid + 1;
      else
        b = mid;
    }
    bounds[k] = a;
  }
}

void MortonLeafRuns(const OctreeNode& n, std::span<const Point> points, std::uint32_t runs[4097]) {
  std::uint32_t at = 0;
  for (std::uint32_t k = 0; k <= 4096; ++k) {  // every cell is < 4096: runs[4096] = n.count
    while (at < n.count && MortonCell(n, points[n.first + at], 4) < k) ++at;
    runs[k] = at;
  }
}

void MortonGridRuns(const OctreeNode& n, std::span<const Point> points, std::uint64_t bounds[65]) {
  std::uint64_t octants[9], cells[9];
  SplitMortonCell(n, points, 1, 0, n.first, n.first + n.count, octants);
  for (std::uint32_t c = 0; c < 8; ++c) {
    SplitMortonCell(n, points, 2, c, octants[c], octants[c + 1], cells);
    for (std::uint32_t k = 0; k < 8; ++k) bounds[8 * c + k] = cells[k];
  }
  bounds[64] = n.first + n.count;
}

Eigen::Vector3d MortonCellCorner(const OctreeNode& n, int level, std::uint32_t cell) {
  Eigen::Vector3d lo(n.lo[0], n.lo[1], n.lo[2]);
  for (int bit = 0; bit < level; ++bit) {  // Morton digits, coarsest first
    const std::uint32_t digit = (cell >> (3 * (level - 1 - bit))) & 7u;
    const double step = n.side / static_cast<double>(2 << bit);
    lo += Eigen::Vector3d((digit & 1) ? step : 0.0, (digit & 2) ? step : 0.0,
                          (digit & 4) ? step : 0.0);
  }
  return lo;
}

Octree Octree::Build(const PointCloud& cloud, double spacing, const OctreeOptions& options) {
  PointCloud copy;
  copy.origin = cloud.origin;
  copy.points = cloud.points;
  return Build(std::move(copy), spacing, options);
}

Octree Octree::Build(PointCloud&& cloud, double spacing, const OctreeOptions& options) {
  PointVector points = std::move(cloud.points);
  Eigen::Vector3f lo;
  float side = 0;
  RootCube(points, &lo, &side);
  std::vector<OctreeNode> nodes = BuildInPlace(points, lo, side, options);
  return FromParts(std::move(points), std::move(nodes), cloud.origin, spacing);
}

Octree Octree::FromParts(PointVector&& points, std::vector<OctreeNode>&& table,
                         const Eigen::Vector3d& origin, double spacing) {
  auto storage = std::make_shared<PointVector>(std::move(points));
  auto nodes = std::make_shared<std::vector<OctreeNode>>(std::move(table));
  BoundingBox box;
  for (const Point& p : *storage) {
    const Eigen::Vector3d x = origin + Eigen::Vector3d(p.x, p.y, p.z);
    box.min = box.min.cwiseMin(x);
    box.max = box.max.cwiseMax(x);
  }
  struct Both {
    std::shared_ptr<PointVector> points;
    std::shared_ptr<std::vector<OctreeNode>> nodes;
  };
  auto both = std::make_shared<Both>(Both{storage, nodes});
  return FromStorage(*storage, *nodes, origin, spacing, box, both);
}

Octree Octree::FromStorage(std::span<const Point> points, std::span<const OctreeNode> nodes,
                           const Eigen::Vector3d& origin, double spacing, const BoundingBox& box,
                           std::shared_ptr<const void> keep_alive) {
  Octree t;
  t.points_ = points;
  t.nodes_ = nodes;
  t.origin_ = origin;
  t.spacing_ = spacing;
  t.box_ = box;
  t.storage_ = std::move(keep_alive);
  static std::atomic<std::uint64_t> next_uid{1};
  t.uid_ = next_uid++;
  t.ComputeSubtreeCounts();
  return t;
}

void Octree::ComputeSubtreeCounts() {
  subtree_.assign(nodes_.size(), 0);
  // Breadth-first table: children come after their parent, so a reverse sweep sums bottom-up.
  for (std::size_t i = nodes_.size(); i-- > 0;) {
    const OctreeNode& n = nodes_[i];
    std::uint64_t s = n.count;
    for (int k = 0; k < n.child_count(); ++k)
      s += subtree_[n.first_child + static_cast<std::size_t>(k)];
    subtree_[i] = s;
  }
}

OctreeStats Octree::Stats() const {
  OctreeStats s;
  s.nodes = nodes_.size();
  for (const OctreeNode& n : nodes_) {
    const std::size_t level = n.level;
    if (s.points_per_level.size() <= level) {
      s.points_per_level.resize(level + 1, 0);
      s.nodes_per_level.resize(level + 1, 0);
    }
    s.points_per_level[level] += n.count;
    s.nodes_per_level[level] += 1;
    s.leaves += n.is_leaf();
  }
  s.levels = static_cast<int>(s.points_per_level.size());
  return s;
}

PointCloud Octree::CoarseCloud(std::size_t max_points) const {
  PointCloud c;
  c.origin = origin_;
  for (const OctreeNode& n : nodes_) {
    if (c.points.size() + n.count > max_points) break;
    NodePins pin;
    pin.Acquire(residency(), static_cast<std::uint32_t>(&n - nodes_.data()), /*force=*/true);
    c.points.insert(c.points.end(), points_.begin() + static_cast<std::ptrdiff_t>(n.first),
                    points_.begin() + static_cast<std::ptrdiff_t>(n.first + n.count));
  }
  return c;
}

}  // namespace autotour
