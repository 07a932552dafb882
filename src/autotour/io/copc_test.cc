// Tests of the COPC hierarchy parser: the two COPC files of the peer corpus (counts established by
// walking their hierarchy independently, /work/shared/data/peer_pdal/EXPECTATIONS.md, COPC) and
// synthetic files (copc_test_file.h) for every check of the parser.

#include "autotour/io/copc.h"

#include <gtest/gtest.h>

#include <map>

#include "autotour/core/mapped_file.h"
#include "autotour/io/copc_test_file.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using testing::MakeTestCopc;
using testing::PutLE;
using testing::TestCopcNode;

CopcFile Parse(const std::vector<std::uint8_t>& bytes) {
  return ParseCopc(InputBytes(bytes, "test.copc.laz"));
}

void ExpectError(const std::vector<std::uint8_t>& bytes, const std::string& needle) {
  try {
    Parse(bytes);
    ADD_FAILURE() << "no InputError (expected '" << needle << "')";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find(needle), std::string::npos)
        << "message '" << e.message() << "' does not contain '" << needle << "'";
    EXPECT_EQ(e.where(), "test.copc.laz");
  }
}

// Node counts and points per level of a parsed file.
std::map<int, std::pair<int, std::uint64_t>> PerLevel(const CopcFile& c) {
  std::map<int, std::pair<int, std::uint64_t>> m;
  for (const CopcNode& n : c.nodes) {
    m[n.key.level].first += 1;
    m[n.key.level].second += n.point_count;
  }
  return m;
}

// Chunks of the nodes with points lie after the point data's start, do not overlap and are in the
// file.
void ExpectDisjointChunks(const CopcFile& c, std::uint64_t file_size) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> chunks;
  for (const CopcNode& n : c.nodes) {
    if (n.point_count > 0) chunks.emplace_back(n.offset, n.byte_size);
  }
  std::sort(chunks.begin(), chunks.end());
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    EXPECT_GE(chunks[i].first, c.offset_to_points);
    EXPECT_LE(chunks[i].first + chunks[i].second,
              i + 1 < chunks.size() ? chunks[i + 1].first : file_size);
  }
}

TEST(Copc, LoneStarHierarchy) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  const MappedFile file(path);
  ASSERT_TRUE(LooksLikeCopc(file.bytes()));
  const CopcFile c = ParseCopc(InputBytes(file.bytes(), path));
  EXPECT_EQ(c.pdrf, 6);
  EXPECT_EQ(c.record_length, 30u);
  EXPECT_EQ(c.point_count, 518862u);
  EXPECT_EQ(c.pages, 1u);
  EXPECT_EQ(c.levels, 3);
  const auto m = PerLevel(c);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m.at(0), std::make_pair(1, std::uint64_t{58393}));
  EXPECT_EQ(m.at(1), std::make_pair(4, std::uint64_t{105600}));
  EXPECT_EQ(m.at(2), std::make_pair(10, std::uint64_t{354869}));
  EXPECT_DOUBLE_EQ(c.info.halfsize, 20.379875000100583);
  EXPECT_NEAR(c.info.spacing * 128, 2 * c.info.halfsize, 1e-9);  // the writers' 128-cell grid
  EXPECT_NEAR(c.info.center[0], 515388.982125, 1e-6);
  EXPECT_TRUE(c.nodes.front().key == CopcKey{});
  // The first chunk starts after the 8-byte chunk-table offset; the root's is not the first.
  std::uint64_t first_chunk = UINT64_MAX;
  for (const CopcNode& n : c.nodes) first_chunk = std::min(first_chunk, n.offset);
  EXPECT_EQ(first_chunk, c.offset_to_points + 8);
  EXPECT_EQ(c.nodes.front().offset, 1642789u);
  ExpectDisjointChunks(c, file.size());
}

TEST(Copc, ColorHierarchy) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/1.2-with-color.copc.laz");
  const MappedFile file(path);
  const CopcFile c = ParseCopc(InputBytes(file.bytes(), path));
  EXPECT_EQ(c.pdrf, 7);
  EXPECT_TRUE(c.has_rgb());
  EXPECT_EQ(c.point_count, 1065u);
  EXPECT_EQ(c.levels, 4);
  const auto m = PerLevel(c);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m.at(0), std::make_pair(1, std::uint64_t{24}));
  EXPECT_EQ(m.at(1), std::make_pair(4, std::uint64_t{66}));
  EXPECT_EQ(m.at(2), std::make_pair(12, std::uint64_t{197}));
  EXPECT_EQ(m.at(3), std::make_pair(48, std::uint64_t{778}));
  EXPECT_DOUBLE_EQ(c.info.gpstime_min, 245370.41706455982);
  ExpectDisjointChunks(c, file.size());
}

TEST(Copc, LazWithoutCopcVlrIsNotCopc) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/lone-star.laz");
  const MappedFile file(path);
  EXPECT_FALSE(LooksLikeCopc(file.bytes()));
  try {
    ParseCopc(InputBytes(file.bytes(), path));
    ADD_FAILURE() << "parsed a non-COPC file";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("COPC"), std::string::npos) << e.message();
  }
}

std::vector<TestCopcNode> ThreeNodes() {
  return {{{0, 0, 0, 0}, {{1000, 1000, 1000}, {15000, 15000, 15000}}, {}},
          {{1, 0, 0, 0}, {{2000, 2000, 2000}}, {}},
          {{1, 1, 1, 1}, {{9000, 9000, 9000}, {12000, 9000, 14000}}, {}}};
}

TEST(Copc, SyntheticHierarchyParses) {
  const CopcFile c = Parse(MakeTestCopc(ThreeNodes()));
  ASSERT_EQ(c.nodes.size(), 3u);
  EXPECT_EQ(c.point_count, 5u);
  EXPECT_EQ(c.levels, 2);
  EXPECT_TRUE(c.nodes[2].key == (CopcKey{1, 1, 1, 1}));
  EXPECT_EQ(c.nodes[2].point_count, 2u);
  EXPECT_EQ(c.nodes[2].byte_size, 72u);
}

TEST(Copc, InvalidKeysAreSkippedEmptyNodesKept) {
  auto nodes = ThreeNodes();
  nodes.push_back({{-1, 5, 5, 5}, {}, {}, 0});  // "< 0: an invalid VoxelKey"
  nodes.push_back({{2, 3, 3, 3}, {}, {}, 0});   // empty node under 1-1-1-1
  const CopcFile c = Parse(MakeTestCopc(nodes));
  ASSERT_EQ(c.nodes.size(), 4u);
  EXPECT_EQ(c.levels, 3);
  EXPECT_EQ(c.nodes.back().point_count, 0u);
}

TEST(Copc, ChildPagesAreFollowed) {
  // Root page: the root and a reference to the page of 1-1-1-1, which holds that node and a child.
  std::vector<TestCopcNode> nodes = {{{0, 0, 0, 0}, {{1000, 1000, 1000}}, {}},
                                     {{1, 1, 1, 1}, {{9000, 9000, 9000}}, {}},
                                     {{2, 3, 3, 3}, {{15000, 15000, 15000}}, {}}};
  std::size_t page = 0;
  std::vector<std::uint8_t> b = MakeTestCopc(nodes, {}, &page);
  // Split the page: entries 1 and 2 become the child page, the root page keeps entry 0 and a
  // reference entry appended after the EVLR.
  const std::size_t child_page = page + kCopcEntrySize;
  const std::size_t ref = b.size();
  PutLE<std::int32_t>(&b, ref, 1);
  PutLE<std::int32_t>(&b, ref + 4, 1);
  PutLE<std::int32_t>(&b, ref + 8, 1);
  PutLE<std::int32_t>(&b, ref + 12, 1);
  PutLE<std::uint64_t>(&b, ref + 16, child_page);
  PutLE<std::int32_t>(&b, ref + 24, 2 * kCopcEntrySize);
  PutLE<std::int32_t>(&b, ref + 28, -1);
  // The root page: entry 0 copied before the reference, so [ref - 32, ref + 32).
  std::vector<std::uint8_t> root(b.begin() + static_cast<std::ptrdiff_t>(page),
                                 b.begin() + static_cast<std::ptrdiff_t>(page + kCopcEntrySize));
  b.insert(b.begin() + static_cast<std::ptrdiff_t>(ref), root.begin(), root.end());
  PutLE<std::uint64_t>(&b, kCopcInfoOffset + 40, ref);
  PutLE<std::uint64_t>(&b, kCopcInfoOffset + 48, 2 * kCopcEntrySize);
  const CopcFile c = Parse(b);
  EXPECT_EQ(c.pages, 2u);
  ASSERT_EQ(c.nodes.size(), 3u);
  EXPECT_EQ(c.point_count, 3u);
  // A page that references itself: a cycle, one clear error.
  PutLE<std::uint64_t>(&b, ref + kCopcEntrySize + 16, ref);
  PutLE<std::int32_t>(&b, ref + kCopcEntrySize + 24, 2 * kCopcEntrySize);
  ExpectError(b, "referenced twice");
}

TEST(Copc, MalformedFilesGiveOneClearError) {
  const std::vector<std::uint8_t> good = MakeTestCopc(ThreeNodes());
  {
    auto b = good;
    b.resize(500);
    ExpectError(b, "truncated COPC file");
  }
  {
    auto b = good;
    b[25] = 2;
    ExpectError(b, "LAS 1.4");
  }
  {
    auto b = good;
    b[kCopcInfoVlrOffset + 2] = 'x';
    ExpectError(b, "not a COPC file");
  }
  {
    auto b = good;
    b[104] = 0x83;
    ExpectError(b, "point data record format 6, 7 or 8");
  }
  {
    auto b = good;
    PutLE<double>(&b, kCopcInfoOffset + 24, -1.0);
    ExpectError(b, "halfsize");
  }
  {
    auto b = good;
    PutLE<double>(&b, kCopcInfoOffset + 32, std::nan(""));
    ExpectError(b, "root spacing");
  }
  {
    auto b = good;
    PutLE<std::uint64_t>(&b, kCopcInfoOffset + 40, b.size() - 16);
    ExpectError(b, "the root page");
  }
  {
    auto b = good;
    PutLE<std::uint64_t>(&b, kCopcInfoOffset + 48, 40);  // not a multiple of 32
    ExpectError(b, "whole number of 32-byte entries");
  }
  {
    auto b = good;
    PutLE<std::uint64_t>(&b, 247, 6);
    ExpectError(b, "hierarchy holds 5 points, the LAS header declares 6");
  }
  {
    auto b = good;
    PutLE<double>(&b, 131, 0.0);
    ExpectError(b, "x scale");
  }
}

TEST(Copc, MalformedEntriesGiveOneClearError) {
  auto with = [](auto edit) {
    auto nodes = ThreeNodes();
    edit(&nodes);
    return MakeTestCopc(nodes);
  };
  ExpectError(with([](auto* n) { (*n)[2].key = {1, 2, 0, 0}; }), "outside the 2^3 grid");
  ExpectError(with([](auto* n) { (*n)[2].key = {31, 0, 0, 0}; }), "deeper than level 30");
  ExpectError(with([](auto* n) { (*n)[2].key = {2, 3, 3, 3}; }), "no parent node 1-1-1-1");
  ExpectError(with([](auto* n) { (*n)[2].key = {1, 0, 0, 0}; }), "node 1-0-0-0 is listed twice");
  ExpectError(with([](auto* n) { (*n)[0].key = {1, 1, 0, 0}; }), "no parent node 0-0-0-0");
  ExpectError(with([](auto* n) { (*n)[1].declared_count = -7; }), "point count -7");
  {
    // A chunk beyond the file's end.
    std::size_t page = 0;
    auto b = MakeTestCopc(ThreeNodes(), {}, &page);
    PutLE<std::uint64_t>(&b, page + kCopcEntrySize + 16, b.size() - 10);
    ExpectError(b, "the chunk of node 1-0-0-0 (36 bytes at byte");
    PutLE<std::uint64_t>(&b, page + kCopcEntrySize + 16, 100);  // inside the header
    ExpectError(b, "is not inside the point data");
  }
  {
    // Pages overlapping each other: 1-byte shifted references, bounded by the entry budget.
    std::size_t page = 0;
    auto b = MakeTestCopc(ThreeNodes(), {}, &page);
    for (int i = 0; i < 3; ++i) {
      const std::size_t e = page + i * kCopcEntrySize;
      PutLE<std::uint64_t>(&b, e + 16, page + 1 + i);
      PutLE<std::int32_t>(&b, e + 24, 2 * kCopcEntrySize);
      PutLE<std::int32_t>(&b, e + 28, -1);
    }
    try {
      Parse(b);
      ADD_FAILURE() << "parsed overlapping pages";
    } catch (const InputError& e) {
      SUCCEED() << e.message();  // whichever check fires first, it is one InputError
    }
  }
}

TEST(Copc, RecordsToPointsUseTheLasArithmetic) {
  TestCopcNode node{{0, 0, 0, 0}, {{1000, -2000, 3001}}, {{255, 1000, 65535}}};
  const auto bytes = MakeTestCopc({node});
  const CopcFile c = Parse(bytes);
  const std::uint8_t* rec = bytes.data() + c.nodes[0].offset;
  EXPECT_EQ(CopcMaxColor(c, rec, 1), 65535u);
  Point p{};
  const Eigen::Vector3d origin(1, 0, 0);
  EXPECT_EQ(CopcRecordsToPoints(c, rec, 1, origin, 8, &p, nullptr), 0u);
  EXPECT_EQ(p.x, static_cast<float>(1000 * 0.001 - 1.0));
  EXPECT_EQ(p.y, static_cast<float>(-2000 * 0.001));
  EXPECT_EQ(p.z, static_cast<float>(3001 * 0.001));
  EXPECT_EQ(p.r, 0);
  EXPECT_EQ(p.g, 1000 >> 8);
  EXPECT_EQ(p.b, 255);
  // Shift 0 leaves two channels above 255: they saturate and are counted.
  EXPECT_EQ(CopcRecordsToPoints(c, rec, 1, origin, 0, &p, nullptr), 2u);
  EXPECT_EQ(p.r, 255);
  EXPECT_EQ(p.g, 255);
}

}  // namespace
}  // namespace autotour::io
