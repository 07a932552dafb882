// Tests of the COPC octree (copc_octree.h): the node table made from a hierarchy, the decode into
// node spans, and (with the real files of ../shared/data and the LAZ decoder) the same points as
// the files' uncompressed twins.

#include "autotour/pipeline/copc_octree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "autotour/features/coverage.h"
#include "autotour/features/obstacle.h"
#include "autotour/io/copc_test_file.h"
#include "autotour/io/image_io.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/pipeline/open_scan.h"
#include "autotour/pipeline/run_tour.h"
#include "tests/test_utils.h"

namespace autotour::pipeline {
namespace {

using io::CopcKey;
using io::testing::MakeTestCopc;
using io::testing::TestCopcNode;
using io::testing::TestCopcOptions;

std::string WriteBytes(const std::vector<std::uint8_t>& b, const std::string& name) {
  return testing::WriteTempFile(name, std::string(b.begin(), b.end()));
}

CopcChunkDecoder RawDecoder(std::size_t record) {
  return [record](std::span<const std::uint8_t> chunk, std::uint32_t count, std::uint8_t* out,
                  const std::string& where) {
    io::testing::RawChunkDecoder(chunk, count, out, where, record);
  };
}

// A two-level tree over the cube [0, 16)^3 (scale 0.001: integer 1000 = 1 unit): the root, three
// of its octants, and two children of octant 7 (a leaf at level 2 and an empty inner node).
std::vector<TestCopcNode> Tree() {
  std::vector<TestCopcNode> t;
  auto pts = [](int n, std::array<int, 3> lo, int side) {
    std::vector<std::array<std::int32_t, 3>> v;
    for (int i = 0; i < n; ++i) {
      v.push_back({lo[0] + (i * 37) % side, lo[1] + (i * 91) % side, lo[2] + (i * 53) % side});
    }
    return v;
  };
  auto rgb = [](int n, std::uint16_t base) {
    std::vector<std::array<std::uint16_t, 3>> v;
    for (int i = 0; i < n; ++i)
      v.push_back(
          {static_cast<std::uint16_t>(base + i % 50), 10, static_cast<std::uint16_t>(i % 7)});
    return v;
  };
  t.push_back({{0, 0, 0, 0}, pts(100, {0, 0, 0}, 16000), rgb(100, 100)});
  t.push_back({{1, 1, 0, 0}, pts(80, {8000, 0, 0}, 8000), rgb(80, 20)});
  t.push_back({{1, 0, 1, 0}, pts(3, {0, 8000, 0}, 8000), rgb(3, 30)});
  t.push_back({{1, 1, 1, 1}, pts(70, {8000, 8000, 8000}, 8000), rgb(70, 40)});
  t.push_back({{2, 3, 3, 3}, pts(200, {12000, 12000, 12000}, 4000), rgb(200, 50)});
  t.push_back({{2, 2, 2, 3}, {}, {}, 0});  // empty
  return t;
}

TEST(CopcNodeTable, MapsTheHierarchyOntoOurLayout) {
  const auto bytes = MakeTestCopc(Tree());
  const io::CopcFile copc = io::ParseCopc(io::InputBytes(bytes, "tree.copc.laz"));
  std::vector<std::size_t> index;
  const Eigen::Vector3d origin(1, 2, 3);
  const std::vector<OctreeNode> t = CopcNodeTable(copc, origin, &index);
  ASSERT_EQ(t.size(), 6u);
  ASSERT_EQ(index.size(), 6u);
  // Breadth-first, children in octant order: root; octants 1 (+x), 2 (+y), 7; then 7's children
  // 2-2-2-3 (octant 4: +z) and 2-3-3-3 (octant 7).
  const CopcKey expected[6] = {{0, 0, 0, 0}, {1, 1, 0, 0}, {1, 0, 1, 0},
                               {1, 1, 1, 1}, {2, 2, 2, 3}, {2, 3, 3, 3}};
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(copc.nodes[index[i]].key == expected[i]) << i;
  EXPECT_EQ(t[0].child_mask, 0b10000110);
  EXPECT_EQ(t[0].first_child, 1u);
  EXPECT_EQ(t[3].child_mask, 0b10010000);
  EXPECT_EQ(t[3].first_child, 4u);
  EXPECT_TRUE(t[1].is_leaf() && t[2].is_leaf() && t[4].is_leaf() && t[5].is_leaf());
  // Cubes from the keys (root = center +- halfsize), relative to the origin; spacing halves.
  EXPECT_FLOAT_EQ(t[0].side, 16.0f);
  EXPECT_FLOAT_EQ(t[0].lo[0], -1.0f);
  EXPECT_FLOAT_EQ(t[0].lo[2], -3.0f);
  EXPECT_FLOAT_EQ(t[5].side, 4.0f);
  EXPECT_FLOAT_EQ(t[5].lo[0], 12.0f - 1.0f);
  EXPECT_FLOAT_EQ(t[5].lo[1], 12.0f - 2.0f);
  EXPECT_FLOAT_EQ(t[4].lo[2], 12.0f - 3.0f);
  EXPECT_FLOAT_EQ(t[4].lo[0], 8.0f - 1.0f);
  EXPECT_FLOAT_EQ(t[0].spacing, 0.125f);
  EXPECT_FLOAT_EQ(t[4].spacing, 0.125f / 4);
  EXPECT_EQ(t[5].level, 2);
  // Pre-order spans: root, octant 1, octant 2, octant 7 then its children 4 and 7.
  EXPECT_EQ(t[0].first, 0u);
  EXPECT_EQ(t[1].first, 100u);
  EXPECT_EQ(t[2].first, 180u);
  EXPECT_EQ(t[3].first, 183u);
  EXPECT_EQ(t[4].first, 253u);
  EXPECT_EQ(t[4].count, 0u);
  EXPECT_EQ(t[5].first, 253u);
  EXPECT_EQ(t[5].count, 200u);
}

TEST(ReadCopcOctree, DecodesEveryNodeIntoItsSpan) {
  const std::vector<TestCopcNode> tree = Tree();
  const std::string path = WriteBytes(MakeTestCopc(tree), "tree.copc.laz");
  for (int threads : {1, 2}) {
    const CopcOctree c = ReadCopcOctree(path, {}, {}, threads, RawDecoder(36));
    const Octree& o = c.octree;
    ASSERT_EQ(o.size(), 453u);
    EXPECT_EQ(c.info.points, 453u);
    EXPECT_EQ(c.info.format, "copc (las 1.4 pdrf 7)");
    EXPECT_TRUE(c.info.has_color);
    EXPECT_EQ(c.info.color_source, ColorSource::kRgb8);  // every value <= 255
    const OctreeStats s = o.Stats();
    EXPECT_EQ(s.levels, 3);
    EXPECT_EQ(s.nodes, 6u);
    EXPECT_EQ(s.leaves, 4u);
    EXPECT_EQ(s.points_per_level, (std::vector<std::size_t>{100, 153, 200}));
    EXPECT_EQ(s.nodes_per_level, (std::vector<std::size_t>{1, 3, 2}));
    EXPECT_EQ(o.SubtreeCount(0), 453u);
    EXPECT_EQ(o.SubtreeCount(3), 270u);
    // Each node holds exactly the points of its entry (as a set: they are Morton-sorted), with
    // their colours, and they lie in its cube and its tight box.
    const std::size_t order[6] = {0, 1, 2, 3, 5, 4};  // table index -> Tree() index
    for (std::size_t i = 0; i < 6; ++i) {
      const OctreeNode& n = o.nodes()[i];
      const TestCopcNode& e = tree[order[i]];
      ASSERT_EQ(n.count, e.xyz.size()) << i;
      std::vector<std::array<long long, 4>> want, got;  // integer coordinates, red
      for (std::size_t k = 0; k < e.xyz.size(); ++k)
        want.push_back({e.xyz[k][0], e.xyz[k][1], e.xyz[k][2], e.rgb[k][0]});
      for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
        const Point& p = o.points()[k];
        const Eigen::Vector3d w = o.origin() + Eigen::Vector3d(p.x, p.y, p.z);
        got.push_back({std::llround(w.x() * 1000), std::llround(w.y() * 1000),
                       std::llround(w.z() * 1000), p.r});
        for (int a = 0; a < 3; ++a) {
          const float v = a == 0 ? p.x : a == 1 ? p.y : p.z;
          EXPECT_GE(v, n.lo[a]);
          EXPECT_LT(v, n.lo[a] + n.side);
          EXPECT_GE(v, n.box_min[a]);
          EXPECT_LE(v, n.box_max[a]);
        }
        EXPECT_EQ(p.g, 10);
      }
      std::sort(want.begin(), want.end());
      std::sort(got.begin(), got.end());
      EXPECT_EQ(got, want) << "node " << i;
    }
    // Morton order inside the nodes of >= kMortonSortedPoints points (what lod_traversal needs).
    for (const OctreeNode& n : o.nodes()) {
      if (n.count < kMortonSortedPoints) continue;
      for (std::uint64_t k = n.first + 1; k < n.first + n.count; ++k) {
        EXPECT_LE(MortonCell(n, o.points()[k - 1], 4), MortonCell(n, o.points()[k], 4));
      }
    }
    EXPECT_GT(c.spacing.median, 0.0);
    EXPECT_EQ(o.spacing(), c.spacing.median);
  }
}

TEST(ReadCopcOctree, SixteenBitColourBeyondTheRootShiftsEveryNode) {
  std::vector<TestCopcNode> tree = Tree();
  tree[4].rgb[0] = {40000, 10, 0};  // one 16-bit value in a level-2 leaf
  const std::string path = WriteBytes(MakeTestCopc(tree), "tree16.copc.laz");
  const CopcOctree c = ReadCopcOctree(path, {}, {}, 2, RawDecoder(36));
  EXPECT_EQ(c.info.color_source, ColorSource::kRgb16);
  const Octree& o = c.octree;
  // The root's red values 100..149 become 0 with the shift of 8; the 40000 becomes 156.
  for (std::uint64_t k = 0; k < o.nodes()[0].count; ++k) EXPECT_EQ(o.points()[k].r, 0);
  const OctreeNode& leaf = o.nodes()[5];
  int found = 0;
  for (std::uint64_t k = leaf.first; k < leaf.first + leaf.count; ++k)
    found += o.points()[k].r == 40000 >> 8;
  EXPECT_EQ(found, 1);
}

TEST(ReadCopcOctree, IntensityBecomesGreyLikeTheLasReader) {
  std::vector<TestCopcNode> tree = Tree();
  TestCopcOptions opt;
  opt.pdrf = 6;
  for (auto& n : tree)
    for (std::size_t i = 0; i < n.rgb.size(); ++i) n.rgb[i][0] = static_cast<std::uint16_t>(i);
  const std::string path = WriteBytes(MakeTestCopc(tree, opt), "tree6.copc.laz");
  const CopcOctree c = ReadCopcOctree(path, {}, {}, 2, RawDecoder(30));
  EXPECT_FALSE(c.info.has_color);
  EXPECT_EQ(c.info.color_source, ColorSource::kIntensity);
  EXPECT_EQ(c.info.format, "copc (las 1.4 pdrf 6)");
  int bright = 0, dark = 0;
  for (const Point& p : c.octree.points()) {
    EXPECT_EQ(p.r, p.g);
    bright += p.r == 255;
    dark += p.r == 0;
  }
  EXPECT_GT(bright, 0);
  EXPECT_GT(dark, 0);
}

TEST(ReadCopcOctree, DecoderErrorsNameTheNode) {
  const std::string path = WriteBytes(MakeTestCopc(Tree()), "bad.copc.laz");
  try {
    ReadCopcOctree(path, {}, {}, 2, RawDecoder(30));  // wrong record size: every chunk is "bad"
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("node 0-0-0-0"), std::string::npos) << e.where();
  }
}

// The points of a cloud as integer world coordinates (units of `scale`) and RGB, sorted: the set
// comparison of EXPECTATIONS.md (COPC reorders the points).
std::vector<std::array<long long, 6>> SortedPoints(std::span<const Point> points,
                                                   const Eigen::Vector3d& origin, double scale) {
  std::vector<std::array<long long, 6>> v;
  v.reserve(points.size());
  for (const Point& p : points) {
    const Eigen::Vector3d w = origin + Eigen::Vector3d(p.x, p.y, p.z);
    v.push_back({std::llround(w.x() / scale), std::llround(w.y() / scale),
                 std::llround(w.z() / scale), p.r, p.g, p.b});
  }
  std::sort(v.begin(), v.end());
  return v;
}

// Every point of every node lies in the node's cube (up to float rounding of the cube's corner).
void ExpectPointsInTheirCubes(const Octree& o) {
  std::size_t outside = 0;
  for (const OctreeNode& n : o.nodes()) {
    const float tol = n.side * 1e-5f;
    for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
      const Point& p = o.points()[k];
      const float v[3] = {p.x, p.y, p.z};
      for (int a = 0; a < 3; ++a) outside += v[a] < n.lo[a] - tol || v[a] > n.lo[a] + n.side + tol;
    }
  }
  EXPECT_EQ(outside, 0u);
}

TEST(ReadCopcOctree, ColorFileEqualsItsLasTwin) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/1.2-with-color.copc.laz");
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/las/1.2-with-color.las");
  const CopcOctree c = ReadCopcOctree(copc_path, {}, {});
  const io::Scan las = io::ReadScan(las_path);
  ASSERT_EQ(c.octree.size(), 1065u);
  EXPECT_EQ(c.info.color_source, las.info.color_source);
  // The octree's centre rounded to 1024 units (the twin's first point gives 636928).
  EXPECT_EQ(c.octree.origin(), Eigen::Vector3d(637952, 850944, 3072));
  const auto a = SortedPoints(c.octree.points(), c.octree.origin(), 0.01);
  const auto b = SortedPoints(las.cloud.points, las.cloud.origin, 0.01);
  EXPECT_TRUE(a == b) << "the COPC octree's points differ from the LAS twin's";
  const io::Scan flat = io::ReadScan(copc_path);  // --no-lod: the LAS reader on the LAZ 1.4 file
  EXPECT_TRUE(SortedPoints(flat.cloud.points, flat.cloud.origin, 0.01) == b);
  const OctreeStats s = c.octree.Stats();
  EXPECT_EQ(s.nodes_per_level, (std::vector<std::size_t>{1, 4, 12, 48}));
  EXPECT_EQ(s.points_per_level, (std::vector<std::size_t>{24, 66, 197, 778}));
  ExpectPointsInTheirCubes(c.octree);
}

TEST(ReadCopcOctree, LoneStarEqualsItsLazTwin) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/lone-star.copc.laz");
  AT_SHARED_DATA_OR_SKIP(laz_path, "peer_pdal/laz/lone-star.laz");
  const CopcOctree c = ReadCopcOctree(copc_path, {}, {});
  ASSERT_EQ(c.octree.size(), 518862u);
  EXPECT_EQ(c.info.color_source, ColorSource::kIntensity);
  const OctreeStats s = c.octree.Stats();
  EXPECT_EQ(s.nodes_per_level, (std::vector<std::size_t>{1, 4, 10}));
  EXPECT_EQ(s.points_per_level, (std::vector<std::size_t>{58393, 105600, 354869}));
  ExpectPointsInTheirCubes(c.octree);
  // The header's bounding box (EXPECTATIONS.md: x 515,368-515,401, y 4,918,340-4,918,381,
  // z 2,322-2,338).
  const BoundingBox& box = c.octree.box();
  EXPECT_GT(box.min.x(), 515368.0);
  EXPECT_LT(box.max.x(), 515402.0);
  EXPECT_GT(box.min.y(), 4918340.0);
  EXPECT_LT(box.max.y(), 4918382.0);
  EXPECT_GT(box.min.z(), 2322.0);
  EXPECT_LT(box.max.z(), 2339.0);
  // x, y, z and the grey the intensity becomes (the same percentiles over the same set) equal the
  // pointwise LAZ twin's; and the flat read of the COPC file (ReadScan, --no-lod: the LAS reader
  // on the LAZ 1.4 file it also is) gives the same set.
  const io::Scan laz = io::ReadScan(laz_path);
  const io::Scan flat = io::ReadScan(copc_path);
  EXPECT_EQ(laz.info.color_source, ColorSource::kIntensity);
  const auto a = SortedPoints(c.octree.points(), c.octree.origin(), 0.00025);
  const auto b = SortedPoints(laz.cloud.points, laz.cloud.origin, 0.00025);
  const auto f = SortedPoints(flat.cloud.points, flat.cloud.origin, 0.00025);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b) << "the COPC octree's points differ from the LAZ twin's";
  EXPECT_TRUE(f == b) << "the flat read of the COPC file differs from the LAZ twin";
  std::array<bool, 256> seen{};
  for (const auto& p : a) seen[static_cast<std::size_t>(p[3])] = true;
  const auto grey_levels = std::count(seen.begin(), seen.end(), true);
  EXPECT_GT(grey_levels, 100);  // the intensity really is compared, not a constant
}

// One-point nodes make chunks that are a raw record (the layered format's one-point chunk), so
// synthetic files decode with the real LAZ decoder. They are also the fuzz target's synthetic
// seeds: AUTOTOUR_WRITE_SEEDS=fuzz/seeds/copc pipeline_tests --gtest_filter='CopcSeeds.*' writes
// them.
TEST(CopcSeeds, OnePointNodesDecodeWithTheLazDecoder) {
  std::vector<TestCopcNode> tree;
  const CopcKey keys[6] = {{0, 0, 0, 0}, {1, 1, 0, 0}, {1, 0, 1, 0},
                           {1, 1, 1, 1}, {2, 3, 3, 3}, {2, 2, 2, 3}};
  for (const CopcKey& k : keys) {
    const std::int32_t side = 16000 >> k.level;
    tree.push_back({k,
                    {{k.x * side + side / 2, k.y * side + side / 3, k.z * side + side / 4}},
                    {{static_cast<std::uint16_t>(40 * k.level + k.x), 200, 7}}});
  }
  const char* out = std::getenv("AUTOTOUR_WRITE_SEEDS");
  for (const int pdrf : {6, 7}) {
    TestCopcOptions opt;
    opt.pdrf = pdrf;
    const std::vector<std::uint8_t> bytes = MakeTestCopc(tree, opt);
    const std::string name = "one_point_nodes_pdrf" + std::to_string(pdrf) + ".copc.laz";
    const CopcOctree c = ReadCopcOctree(WriteBytes(bytes, name), {}, {}, 1);
    EXPECT_EQ(c.octree.size(), 6u);
    EXPECT_EQ(c.octree.nodes().size(), 6u);
    EXPECT_EQ(c.octree.Stats().nodes_per_level, (std::vector<std::size_t>{1, 3, 2}));
    if (out != nullptr) {
      std::ofstream(std::string(out) + "/" + name, std::ios::binary)
          .write(reinterpret_cast<const char*>(bytes.data()),
                 static_cast<std::streamsize>(bytes.size()));
    }
  }
}

// Reading `bytes` as a COPC octree either succeeds or throws one InputError: one line, with the
// file as `where` (a node's name when a chunk is at fault). Returns the message ("" on success).
std::string ReadOrMessage(const std::string& bytes, const std::string& name) {
  const std::string path = testing::WriteTempFile(name, bytes);
  try {
    ReadCopcOctree(path, {}, {});
  } catch (const InputError& e) {
    EXPECT_EQ(e.message().find('\n'), std::string::npos) << e.message();
    EXPECT_FALSE(e.message().empty());
    EXPECT_EQ(e.where().rfind(path, 0), 0u) << e.where();
    return e.message() + " [" + e.where() + "]";
  }
  return "";
}

// The hierarchy entry of `key` in the root page of a real file (byte offset in the file).
std::size_t EntryOffset(const std::string& bytes, const io::CopcFile& c, const CopcKey& key) {
  for (std::uint64_t at = c.info.root_page_offset;
       at < c.info.root_page_offset + c.info.root_page_size; at += io::kCopcEntrySize) {
    std::int32_t k[4];
    std::memcpy(k, bytes.data() + at, sizeof(k));
    if (CopcKey{k[0], k[1], k[2], k[3]} == key) return static_cast<std::size_t>(at);
  }
  ADD_FAILURE() << "no entry";
  return 0;
}

// Truncated, corrupt and lying versions of a real COPC file: one clear line each, never a crash.
TEST(ReadCopcOctree, DamagedRealFilesGiveOneClearLine) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/1.2-with-color.copc.laz");
  const std::string good = testing::ReadFile(path);
  const io::CopcFile c = io::ParseCopc(io::InputBytes(
      std::span(reinterpret_cast<const std::uint8_t*>(good.data()), good.size()), path));
  ASSERT_EQ(c.pages, 1u);
  // Truncated anywhere: the header, the VLRs, the chunks or the hierarchy (at the end).
  for (const std::size_t n :
       {std::size_t{0}, std::size_t{100}, std::size_t{400}, std::size_t{c.offset_to_points + 10},
        good.size() / 2, good.size() - 300, good.size() - 1}) {
    const std::string m = ReadOrMessage(good.substr(0, n), "truncated.copc.laz");
    EXPECT_FALSE(m.empty()) << "truncated to " << n << " bytes";
    std::printf("truncated to %zu bytes: %s\n", n, m.c_str());
  }
  // A node's chunk overwritten with noise: a clear error naming the node, or (the arithmetic
  // coder cannot always tell) points that still decode; never a crash.
  const io::CopcNode& node = c.nodes[1];
  std::string noisy = good;
  std::uint32_t r = 12345;
  for (std::uint32_t i = node.byte_size / 4; i < node.byte_size; ++i) {
    r = r * 1103515245u + 12345u;
    noisy[node.offset + i] = static_cast<char>(r >> 24);
  }
  std::printf("noisy chunk: %s\n", ReadOrMessage(noisy, "noisy.copc.laz").c_str());
  // Entries that lie about their chunk: too many points (the header's count raised with it, so
  // the hierarchy itself adds up), a byte size cut short, an offset into the middle of another
  // chunk.
  const std::size_t e = EntryOffset(good, c, node.key);
  {
    std::string b = good;
    const std::int32_t count = static_cast<std::int32_t>(node.point_count) + 5;
    std::memcpy(b.data() + e + 28, &count, 4);
    const std::uint64_t total = c.point_count + 5;
    std::memcpy(b.data() + 247, &total, 8);
    const std::string m = ReadOrMessage(b, "count.copc.laz");
    EXPECT_NE(m.find("node 1-"), std::string::npos) << m;
    EXPECT_NE(m.find("the COPC hierarchy says"), std::string::npos) << m;  // before any decode
    std::printf("entry with 5 points too many: %s\n", m.c_str());
  }
  {
    std::string b = good;
    const std::int32_t size = static_cast<std::int32_t>(node.byte_size / 3);
    std::memcpy(b.data() + e + 24, &size, 4);
    const std::string m = ReadOrMessage(b, "size.copc.laz");
    EXPECT_NE(m.find("node 1-"), std::string::npos) << m;
    std::printf("entry with a third of its bytes: %s\n", m.c_str());
  }
  {
    std::string b = good;
    const std::uint64_t offset = c.nodes[2].offset + 7;
    std::memcpy(b.data() + e + 16, &offset, 8);
    std::printf("entry pointing into another chunk: %s\n",
                ReadOrMessage(b, "offset.copc.laz").c_str());
  }
}

// The start pose `autotour explore` chooses on lone-star (auto start, seed 1): in the scan, looking
// at its richest view.
Pose5 LoneStarPose() {
  return Pose5{Eigen::Vector3d(515376.705244, 4918357.428823, 2326.371292), 15.0713 * M_PI / 180,
               -10.0 * M_PI / 180};
}

double Psnr(const render::Frame& a, const render::Frame& b) {
  EXPECT_EQ(a.rgb.size(), b.rgb.size());
  double se = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = static_cast<double>(a.rgb[i]) - b.rgb[i];
    se += d * d;
  }
  const double mse = se / static_cast<double>(a.rgb.size());
  return mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

TEST(OpenScan, CopcIsExploredThroughItsOwnOctree) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  ScanSource source;
  source.path = path;
  source.cache_dir = testing::MakeTempDir();
  const OpenedScan scan = OpenScan(source);
  ASSERT_TRUE(scan.octree.has_value());
  EXPECT_EQ(scan.size(), 518862u);
  EXPECT_TRUE(scan.cache_path.empty());  // nothing written
  EXPECT_TRUE(std::filesystem::is_empty(source.cache_dir));
  EXPECT_EQ(scan.build_seconds, 0.0);
  const nlohmann::json j = ScanJson(scan);
  EXPECT_EQ(j["format"], "copc (las 1.4 pdrf 6)");
  EXPECT_EQ(j["lod"]["levels"], 3);
  EXPECT_EQ(j["lod"]["nodes"], 15);
  EXPECT_EQ(j["lod"]["nodes_per_level"], nlohmann::json({1, 4, 10}));
  EXPECT_EQ(j["lod"]["points_per_level"], nlohmann::json({58393, 105600, 354869}));
  EXPECT_TRUE(j["lod"]["cache"].is_null());
}

// The same views rendered through the COPC octree and through the native LOD built from the same
// points (the must-show: >= 30 dB PSNR). Five poses at the default budget; the trees differ
// (3 COPC levels against the native tree's finer ones), so each draws its own subsample, and the
// views agree because both subsamples are dense enough for the pixels. With a budget that makes
// both trees stop refining early (100,000 points) the subsamples differ more than the splats can
// hide on this noisy grey texture (about 14 dB): only the budget and the coverage are checked
// there.
TEST(CopcRender, SameViewsAsTheNativeLodOfTheSamePoints) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  ScanSource source;
  source.path = path;
  const OpenedScan copc = OpenScan(source);
  ASSERT_TRUE(copc.octree.has_value());
  PointCloud cloud;
  cloud.origin = copc.octree->origin();
  cloud.points.assign(copc.octree->points().begin(), copc.octree->points().end());
  const OpenedScan native = OpenCloud(std::move(cloud), copc.info, /*no_lod=*/false);
  ASSERT_TRUE(native.octree.has_value());
  EXPECT_GT(native.octree->nodes().size(), copc.octree->nodes().size());  // its own, finer tree
  const Camera camera;
  const std::string dir = testing::MakeTempDir();
  // The explorer's start pose, and four eyes 8 m around it, each looking along the heading (of
  // twelve) that sees the most of the scan through the COPC tree.
  std::vector<Pose5> poses = {LoneStarPose()};
  for (const auto& [dx, dy] : {std::pair{8.0, 0.0}, {-8.0, 0.0}, {0.0, 8.0}, {0.0, -8.0}}) {
    Pose5 best;
    double best_coverage = -1;
    for (int k = 0; k < 12; ++k) {
      Pose5 q = LoneStarPose();
      q.eye += Eigen::Vector3d(dx, dy, 0);
      q.pan = k * M_PI / 6;
      render::Frame f;
      RenderView(copc, CamFromWorld(q, camera.frame), camera.intrinsics, {}, {}, &f);
      if (f.Coverage() > best_coverage) best_coverage = f.Coverage(), best = q;
    }
    poses.push_back(best);
  }
  double worst = 99;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Rigid3 cam_from_world = CamFromWorld(poses[i], camera.frame);
    render::Frame a, b;
    const std::size_t drawn_copc = RenderView(copc, cam_from_world, camera.intrinsics, {}, {}, &a);
    const std::size_t drawn_native =
        RenderView(native, cam_from_world, camera.intrinsics, {}, {}, &b);
    EXPECT_GT(a.Coverage(), 0.5) << "pose " << i;
    EXPECT_GT(drawn_copc, 10000u) << "pose " << i;
    const double psnr = Psnr(a, b);
    worst = std::min(worst, psnr);
    EXPECT_GE(psnr, 30.0) << "pose " << i;
    const std::string tag = std::to_string(i);
    io::WritePng(dir + "/copc_" + tag + ".png", a.width, a.height, 3, a.rgb.data());
    io::WritePng(dir + "/native_" + tag + ".png", b.width, b.height, 3, b.rgb.data());
    std::printf(
        "pose %zu: COPC %zu points (coverage %.3f), native %zu points (%.3f), PSNR %.2f dB\n", i,
        drawn_copc, a.Coverage(), drawn_native, b.Coverage(), psnr);
  }
  std::printf("worst PSNR %.2f dB over %zu poses (images in %s)\n", worst, poses.size(),
              dir.c_str());
  // A budget is honoured by the COPC tree as by the native one.
  render::LodOptions lod;
  lod.point_budget = 100000;
  const Rigid3 cam_from_world = CamFromWorld(poses[0], camera.frame);
  render::Frame a, b;
  const std::size_t drawn_copc = RenderView(copc, cam_from_world, camera.intrinsics, {}, lod, &a);
  const std::size_t drawn_native =
      RenderView(native, cam_from_world, camera.intrinsics, {}, lod, &b);
  EXPECT_LE(drawn_copc, lod.point_budget);
  EXPECT_LE(drawn_native, lod.point_budget);
  EXPECT_NEAR(a.Coverage(), b.Coverage(), 0.1);
  std::printf("budget %zu: COPC %zu points, native %zu points, PSNR %.2f dB\n", lod.point_budget,
              drawn_copc, drawn_native, Psnr(a, b));
}

// A short tour of lone-star through its hierarchy.
TEST(CopcTour, LoneStarToursThroughItsHierarchy) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  const std::string root = testing::MakeTempDir();
  TourRequest r;
  r.scan.path = path;
  r.start = LoneStarPose();
  r.config.explorer.steps = 20;
  r.config.recording.report = false;
  r.config.recording.video = false;
  r.out = root + "/tour";
  int steps = 0;
  double min_entropy = 1e9;
  TourCallbacks callbacks;
  callbacks.on_step = [&](const control::StepRecord& s, const render::Frame& frame) {
    ++steps;
    min_entropy = std::min(min_entropy, s.entropy);
    EXPECT_GT(frame.Coverage(), 0.3) << "step " << s.step;
  };
  const TourResult t = RunTour(r, callbacks);
  EXPECT_EQ(t.summary.steps, 20);
  EXPECT_EQ(steps, 20);
  EXPECT_FALSE(t.summary.interrupted);
  EXPECT_GT(min_entropy, 2.5);
  EXPECT_EQ(testing::CountLines(root + "/tour/trajectory.tum"), 20);
  const nlohmann::json summary =
      nlohmann::json::parse(testing::ReadFile(root + "/tour/summary.json"));
  EXPECT_EQ(summary["scene"]["format"], "copc (las 1.4 pdrf 6)");
  EXPECT_EQ(summary["scene"]["lod"]["nodes"], 15);
}

// ---- Nodes on demand ------------------------------------------------------------------------

// Lone-star (8.3 MB of points) opened within 3 MiB: every node decodes to the points of the full
// decode, span for span (the same decode and the same Morton sort), the bound holds while nodes
// come and go, and the root stays.
TEST(CopcNodeCache, NodesOnDemandEqualTheFullDecodeWithinTheBound) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  const CopcOctree full = ReadCopcOctree(path, {}, {});
  const CopcOctree od = OpenCopcOnDemand(path, 3u << 20, {});
  ASSERT_TRUE(od.cache != nullptr);
  ASSERT_EQ(od.octree.residency(), od.cache.get());
  EXPECT_EQ(full.octree.residency(), nullptr);
  EXPECT_EQ(od.octree.size(), full.octree.size());
  EXPECT_EQ(od.octree.origin(), full.octree.origin());
  EXPECT_EQ(od.info.color_source, ColorSource::kIntensity);
  ASSERT_EQ(od.octree.nodes().size(), full.octree.nodes().size());
  EXPECT_TRUE(od.cache->resident(0));
  const auto nodes = od.octree.nodes();
  for (int pass = 0; pass < 2; ++pass) {  // the second pass decodes evicted nodes again
    for (std::uint32_t i = 0; i < nodes.size(); ++i) {
      NodePins pin;
      ASSERT_TRUE(pin.Acquire(od.octree.residency(), i, /*force=*/false)) << i;
      const OctreeNode& n = nodes[i];
      ASSERT_EQ(n.first, full.octree.nodes()[i].first);
      ASSERT_EQ(n.count, full.octree.nodes()[i].count);
      std::size_t differ = 0;
      for (std::uint64_t k = n.first; k < n.first + n.count; ++k) {
        const Point& a = od.octree.points()[k];
        const Point& b = full.octree.points()[k];
        differ += a.x != b.x || a.y != b.y || a.z != b.z;
      }
      EXPECT_EQ(differ, 0u) << "node " << i << " pass " << pass;
      const CopcNodeCache::Stats st = od.cache->stats();
      EXPECT_LE(st.resident_bytes, st.bound_bytes) << "node " << i;
    }
  }
  const CopcNodeCache::Stats st = od.cache->stats();
  EXPECT_EQ(st.bound_bytes, 3u << 20);
  EXPECT_LE(st.peak_bytes, st.bound_bytes);
  EXPECT_GT(st.evictions, 0u);
  EXPECT_GT(st.decodes, nodes.size());  // evicted nodes were decoded again
  EXPECT_TRUE(od.cache->resident(0));
  std::printf("on demand within %.1f MiB: %llu decodes, %llu evictions, peak %.2f MiB\n",
              st.bound_bytes / 1048576.0, static_cast<unsigned long long>(st.decodes),
              static_cast<unsigned long long>(st.evictions), st.peak_bytes / 1048576.0);
}

// Rendering and obstacle queries through the on-demand octree, against the fully decoded COPC
// octree at the render test's poses. With a bound that holds most of a frame's nodes (6 MiB)
// nearly the same points are drawn; with one that does not (2 MiB) the refused nodes' parents
// stand for them: coarser, never holed (the coverage stays). The PSNR is printed, not asserted:
// the on-demand grey comes from the root's intensity percentiles, not the whole scan's, which
// alone costs lone-star's pose 3 (the same 27,769 points drawn) 25.8 dB. Obstacles equal the full
// decode's, and a short tour runs within the bound.
TEST(CopcNodeCache, RendersObstaclesAndToursOnDemand) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  ScanSource source;
  source.path = path;
  const OpenedScan full = OpenScan(source);
  EXPECT_EQ(full.copc_cache, nullptr);
  const Camera camera;
  std::vector<Pose5> poses = {LoneStarPose()};
  for (const double pan : {90.0, 180.0, 270.0}) {
    Pose5 q = LoneStarPose();
    q.pan += pan * M_PI / 180;
    poses.push_back(q);
  }
  for (const std::uint64_t mb : {6, 2}) {
    source.copc_cache_mb = mb;
    const OpenedScan od = OpenScan(source);
    ASSERT_TRUE(od.copc_cache != nullptr);
    EXPECT_NE(od.cache_status.find("on demand"), std::string::npos) << od.cache_status;
    double worst = 99;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const Rigid3 cam_from_world = CamFromWorld(poses[i], camera.frame);
      render::Frame a, b;
      const std::size_t drawn_full =
          RenderView(full, cam_from_world, camera.intrinsics, {}, {}, &a);
      const std::size_t drawn = RenderView(od, cam_from_world, camera.intrinsics, {}, {}, &b);
      const double psnr = Psnr(a, b);
      worst = std::min(worst, psnr);
      if (mb == 6) {
        EXPECT_GE(drawn, drawn_full * 3 / 4) << "pose " << i;
      }
      EXPECT_GE(b.Coverage(), a.Coverage() - 0.05) << mb << " MiB, pose " << i;
      std::printf(
          "%llu MiB, pose %zu: %zu points drawn (full decode %zu), coverage %.3f (%.3f), "
          "PSNR %.2f dB\n",
          static_cast<unsigned long long>(mb), i, drawn, drawn_full, b.Coverage(), a.Coverage(),
          psnr);
    }
    const CopcNodeCache::Stats st = od.copc_cache->stats();
    EXPECT_LE(st.peak_bytes, st.bound_bytes);
    std::printf(
        "%llu MiB: worst PSNR %.2f dB; peak %.2f MiB, %llu decodes, %llu evictions, %llu "
        "refusals\n",
        static_cast<unsigned long long>(mb), worst, st.peak_bytes / 1048576.0,
        static_cast<unsigned long long>(st.decodes), static_cast<unsigned long long>(st.evictions),
        static_cast<unsigned long long>(st.refusals));
  }
  source.copc_cache_mb = 3;
  const OpenedScan od = OpenScan(source);
  features::ObstacleOptions oo;
  const features::ObstacleField of(*full.octree, oo), od_field(*od.octree, oo);
  for (const Pose5& q : poses) {
    const Rigid3 cam_from_world = CamFromWorld(q, camera.frame);
    const features::ObstacleCost x = of.Evaluate(cam_from_world),
                                 y = od_field.Evaluate(cam_from_world);
    EXPECT_EQ(x.points, y.points);
    EXPECT_NEAR(x.cost, y.cost, 1e-9 * (1 + std::abs(x.cost)));
    EXPECT_FLOAT_EQ(static_cast<float>(x.nearest), static_cast<float>(y.nearest));
  }
  EXPECT_GT(od.copc_cache->stats().decodes, 1u);
  // The coverage map's surface voxels (read node by node) are the full decode's (the voxel
  // lattice is anchored at the bounding box: the header's here, the points' there).
  const features::SurfaceVoxels sv_full(*full.octree, {}), sv_od(*od.octree, {});
  EXPECT_NEAR(static_cast<double>(sv_od.size()), static_cast<double>(sv_full.size()),
              0.01 * static_cast<double>(sv_full.size()));
  std::printf("surface voxels: %zu on demand, %zu full decode\n", sv_od.size(), sv_full.size());
  EXPECT_LE(od.copc_cache->stats().resident_bytes, od.copc_cache->stats().bound_bytes);
  const std::string root = testing::MakeTempDir();
  TourRequest r;
  r.scan = source;
  r.start = LoneStarPose();
  r.config.explorer.steps = 10;
  r.config.recording.report = false;
  r.config.recording.video = false;
  r.out = root + "/tour";
  const TourResult t = RunTour(r, {});
  EXPECT_EQ(t.summary.steps, 10);
  EXPECT_EQ(testing::CountLines(root + "/tour/trajectory.tum"), 10);
}

}  // namespace
}  // namespace autotour::pipeline
