// Tests of the layered chunk decoder (LAS 1.4 point formats 6-8 in LAZ) on PDAL's COPC files,
// which are LAZ 1.4 files with variable chunks (EXPECTATIONS.md, COPC section): read flat, chunk
// by chunk, they must give the points of their uncompressed or pointwise twins. Corrupt chunks
// (truncated, lying layer sizes, garbage) must give one InputError or garbage values, never a
// crash or a read outside the chunk (run under ASan: scripts/test.sh asan).

#include "autotour/io/laz/layered_chunk.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"
#include "autotour/io/read_scan.h"
#include "autotour/io/readers.h"
#include "tests/test_utils.h"

namespace autotour::io::laz {
namespace {

std::vector<std::uint8_t> LoadBytes(const std::string& path) {
  const std::string s = testing::ReadFile(path);
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

// The parts of a LAS/LAZ file these tests need, parsed here independently of las_reader.cc (only
// well-formed test files are read this way).
struct LasFile {
  std::vector<std::uint8_t> bytes;
  int pdrf = 0;
  std::size_t record_length = 0;
  std::size_t offset_to_points = 0;
  std::uint64_t point_count = 0;
  std::array<double, 3> scale{}, offset{};
  std::array<double, 3> bbox_min{}, bbox_max{};
  bool compressed = false;
  LaszipInfo info;  // compressed files only
  struct ChunkSpan {
    std::size_t offset, bytes;
    std::uint32_t count;
  };
  std::vector<ChunkSpan> chunks;  // compressed files only
};

LasFile ParseLas(const std::string& path) {
  LasFile f;
  f.bytes = LoadBytes(path);
  const std::uint8_t* d = f.bytes.data();
  EXPECT_GE(f.bytes.size(), 227u);
  const std::size_t header_size = LoadLE<std::uint16_t>(d + 94);
  f.offset_to_points = LoadLE<std::uint32_t>(d + 96);
  const std::uint32_t vlrs = LoadLE<std::uint32_t>(d + 100);
  f.compressed = (d[104] & 0x80) != 0;
  f.pdrf = d[104] & 0x3F;
  f.record_length = LoadLE<std::uint16_t>(d + 105);
  f.point_count = LoadLE<std::uint32_t>(d + 107);
  if (d[25] >= 4 && LoadLE<std::uint64_t>(d + 247) != 0) {
    f.point_count = LoadLE<std::uint64_t>(d + 247);
  }
  for (int a = 0; a < 3; ++a) {
    f.scale[a] = LoadLE<double>(d + 131 + 8 * a);
    f.offset[a] = LoadLE<double>(d + 155 + 8 * a);
    f.bbox_max[a] = LoadLE<double>(d + 179 + 16 * a);
    f.bbox_min[a] = LoadLE<double>(d + 187 + 16 * a);
  }
  if (!f.compressed) return f;

  // The LASzip VLR (user "laszip encoded", record 22204) and the chunk table, by branch laz's
  // parsers (laszip_vlr.h).
  std::size_t pos = header_size;
  bool found = false;
  for (std::uint32_t v = 0; v < vlrs; ++v) {
    const std::string user(reinterpret_cast<const char*>(d + pos + 2), 14);
    const std::uint16_t record = LoadLE<std::uint16_t>(d + pos + 18);
    const std::uint16_t length = LoadLE<std::uint16_t>(d + pos + 20);
    if (user == "laszip encoded" && record == 22204) {
      found = true;
      f.info = ParseLaszipVlr(std::span<const std::uint8_t>(d + pos + 54, length), path);
    }
    pos += 54 + length;
  }
  EXPECT_TRUE(found) << path;
  std::size_t end = f.bytes.size();
  const std::uint64_t evlr_start = LoadLE<std::uint64_t>(d + 235);
  if (d[25] >= 4 && evlr_start > f.offset_to_points && evlr_start <= end) {
    end = static_cast<std::size_t>(evlr_start);
  }
  for (const Chunk& c :
       ReadChunkTable(f.info, f.bytes, f.offset_to_points, end, f.point_count, path).chunks) {
    f.chunks.push_back(
        {static_cast<std::size_t>(c.offset), static_cast<std::size_t>(c.bytes), c.count});
  }
  return f;
}

// Decodes every chunk of `f` in file order into uncompressed records, one DecodeLayeredChunk
// call per chunk (the LAS reader's path is DecodeLazRecords).
std::vector<std::uint8_t> DecodeFlat(const LasFile& f, std::uint32_t layers = kLayersAll) {
  std::vector<std::uint8_t> records(f.point_count * f.record_length);
  std::size_t point = 0;
  for (const LasFile::ChunkSpan& c : f.chunks) {
    EXPECT_LE(point + c.count, f.point_count);
    DecodeLayeredChunk(f.info, std::span<const std::uint8_t>(f.bytes).subspan(c.offset, c.bytes),
                       c.count, records.data() + point * f.record_length, "test", layers);
    point += c.count;
  }
  EXPECT_EQ(point, f.point_count);
  return records;
}

// One point in the fields the tests compare, world coordinates in double.
struct Pt {
  double x, y, z;
  int intensity, return_number, number_of_returns, classification;
  int r, g, b;
  double gps_time;
  // World coordinates from files with different offsets differ by a few ulps: compare them on
  // the files' common 0.01 or 0.00025 grid, everything else exactly.
  bool Near(const Pt& o) const {
    constexpr double kTol = 1e-6;
    return std::abs(x - o.x) < kTol && std::abs(y - o.y) < kTol && std::abs(z - o.z) < kTol &&
           std::tie(intensity, return_number, number_of_returns, classification, r, g, b,
                    gps_time) == std::tie(o.intensity, o.return_number, o.number_of_returns,
                                          o.classification, o.r, o.g, o.b, o.gps_time);
  }
  auto Key() const {
    return std::tie(x, y, z, intensity, return_number, number_of_returns, classification, r, g, b,
                    gps_time);
  }
  bool operator<(const Pt& o) const { return Key() < o.Key(); }
};

// Unpacks records of PDRF 0-3 (legacy) or 6-8 (LAS 1.4 layout) and sorts them (the COPC order
// is its octree's, not the twin's).
std::vector<Pt> Points(const LasFile& f, const std::vector<std::uint8_t>& records) {
  std::vector<Pt> pts;
  for (std::uint64_t i = 0; i < f.point_count; ++i) {
    const std::uint8_t* p = records.data() + i * f.record_length;
    Pt q{};
    q.x = LoadLE<std::int32_t>(p) * f.scale[0] + f.offset[0];
    q.y = LoadLE<std::int32_t>(p + 4) * f.scale[1] + f.offset[1];
    q.z = LoadLE<std::int32_t>(p + 8) * f.scale[2] + f.offset[2];
    q.intensity = LoadLE<std::uint16_t>(p + 12);
    int rgb = -1, time = -1;
    if (f.pdrf >= 6) {
      q.return_number = p[14] & 0x0F;
      q.number_of_returns = p[14] >> 4;
      q.classification = p[16];
      time = 22;
      if (f.pdrf >= 7) rgb = 30;
    } else {
      q.return_number = p[14] & 0x07;
      q.number_of_returns = (p[14] >> 3) & 0x07;
      q.classification = p[15] & 0x1F;
      if (f.pdrf == 1 || f.pdrf == 3) time = 20;
      if (f.pdrf == 2) rgb = 20;
      if (f.pdrf == 3) rgb = 28;
    }
    if (rgb >= 0) {
      q.r = LoadLE<std::uint16_t>(p + rgb);
      q.g = LoadLE<std::uint16_t>(p + rgb + 2);
      q.b = LoadLE<std::uint16_t>(p + rgb + 4);
    }
    if (time >= 0) q.gps_time = LoadLE<double>(p + time);
    pts.push_back(q);
  }
  std::sort(pts.begin(), pts.end());
  return pts;
}

// ---- real files -------------------------------------------------------------------------------

// The uncompressed records of a LAS file.
std::vector<std::uint8_t> LasRecords(const LasFile& f) {
  return std::vector<std::uint8_t>(
      f.bytes.begin() + static_cast<std::ptrdiff_t>(f.offset_to_points),
      f.bytes.begin() +
          static_cast<std::ptrdiff_t>(f.offset_to_points + f.point_count * f.record_length));
}

// The records of a LAZ file as the LAS reader decodes them (branch laz's chunk driver, which
// calls DecodeLayeredChunk per chunk on 2 threads).
std::vector<std::uint8_t> ReaderRecords(const LasFile& f, const std::string& name) {
  return DecodeLazRecords(InputBytes(f.bytes, name));
}

std::string Describe(const Pt& p) {
  return fmt::format("({}, {}, {}) i {} ret {}/{} class {} rgb {},{},{} t {}", p.x, p.y, p.z,
                     p.intensity, p.return_number, p.number_of_returns, p.classification, p.r, p.g,
                     p.b, p.gps_time);
}

// Expects two sorted point sets to be equal (coordinates to 1e-6, the rest exactly).
void ExpectSameSet(const std::vector<Pt>& a, const std::vector<Pt>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].Near(b[i]) && differ++ < 5) {
      ADD_FAILURE() << what << ", sorted point " << i << ": " << Describe(a[i]) << " vs "
                    << Describe(b[i]);
    }
  }
  EXPECT_EQ(differ, 0u) << what;
}

TEST(LayeredChunkTest, ColorCopcEqualsItsLasTwin) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/1.2-with-color.copc.laz");
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/las/1.2-with-color.las");
  const LasFile copc = ParseLas(copc_path);
  const LasFile las = ParseLas(las_path);
  ASSERT_EQ(copc.pdrf, 7);
  ASSERT_EQ(copc.info.compressor, Compressor::kLayeredChunked);
  ASSERT_EQ(copc.point_count, 1065u);
  ASSERT_EQ(copc.chunks.size(), 65u);  // octree nodes of 1 to 24 points
  ASSERT_EQ(las.point_count, 1065u);
  const std::vector<Pt> twin = Points(las, LasRecords(las));
  // x, y, z, intensity, returns, classification, RGB and GPS time of every point.
  ExpectSameSet(Points(copc, DecodeFlat(copc)), twin, "chunk by chunk");
  ExpectSameSet(Points(copc, ReaderRecords(copc, copc_path)), twin, "through the LAS reader");
  // PDAL's sample values (EXPECTATIONS.md): p0 and the last point of the LAS file, with colour.
  const std::vector<Pt> a = Points(copc, DecodeFlat(copc));
  auto has = [&](double x, double y, double z, int r, int g, int b) {
    return std::any_of(a.begin(), a.end(), [&](const Pt& p) {
      return std::abs(p.x - x) < 1e-6 && std::abs(p.y - y) < 1e-6 && std::abs(p.z - z) < 1e-6 &&
             p.r == r && p.g == g && p.b == b;
    });
  };
  EXPECT_TRUE(has(637012.24, 849028.31, 431.66, 68, 77, 88));
  EXPECT_TRUE(has(637342.85, 853240.32, 423.92, 138, 107, 136));
}

TEST(LayeredChunkTest, LoneStarCopcEqualsThePointwiseLaz) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/lone-star.copc.laz");
  AT_SHARED_DATA_OR_SKIP(laz_path, "peer_pdal/laz/lone-star.laz");
  const LasFile copc = ParseLas(copc_path);
  const LasFile laz = ParseLas(laz_path);
  ASSERT_EQ(copc.pdrf, 6);
  ASSERT_EQ(laz.pdrf, 1);
  ASSERT_EQ(copc.point_count, 518862u);
  ASSERT_EQ(copc.chunks.size(), 15u);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(copc.scale[a], 0.00025);
  const std::vector<Pt> pts = Points(copc, ReaderRecords(copc, copc_path));
  // x, y, z, intensity, returns, classification and GPS time of every point (PDRF 1 has no RGB).
  ExpectSameSet(pts, Points(laz, ReaderRecords(laz, laz_path)), "lone-star");
  // The header's bounding box (x 515,368.6-515,401.0, y 4,918,340.4-4,918,381.1, z 2,322.9-
  // 2,338.6) is the data's, to the 0.00025 grid.
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const Pt& p : pts) {
    const std::array<double, 3> w = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], w[a]);
      hi[a] = std::max(hi[a], w[a]);
    }
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], copc.bbox_min[a], copc.scale[a]) << "axis " << a;
    EXPECT_NEAR(hi[a], copc.bbox_max[a], copc.scale[a]) << "axis " << a;
  }
}

// Layers left out keep the chunk's first-point value; the layers read are unaffected.
TEST(LayeredChunkTest, SkippedLayersKeepTheFirstPointValue) {
  // 1.2-with-color (PDRF 7): its GPS times, classes and scan angles vary within a chunk, so a
  // skipped layer is seen to be skipped (lone-star varies only in x, y, z and intensity).
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/1.2-with-color.copc.laz");
  const LasFile f = ParseLas(path);
  ASSERT_EQ(f.record_length, 36u);
  const std::vector<std::uint8_t> all = DecodeFlat(f);
  const std::vector<std::uint8_t> some = DecodeFlat(f, kLayersForCloud);
  ASSERT_EQ(all.size(), some.size());
  const std::size_t n = f.record_length;
  std::size_t point = 0, differ = 0, not_first = 0, skipped_vary = 0;
  for (const LasFile::ChunkSpan& c : f.chunks) {
    const std::uint8_t* first = some.data() + point * n;
    const std::uint8_t* first_all = all.data() + point * n;
    for (std::uint32_t i = 0; i < c.count; ++i, ++point) {
      const std::uint8_t* a = all.data() + point * n;
      const std::uint8_t* b = some.data() + point * n;
      // x, y, z, intensity (0-13), the returns (14) and RGB (30-35) are decoded in both.
      differ += std::memcmp(a, b, 15) != 0 || std::memcmp(a + 30, b + 30, 6) != 0;
      // Flags and channel (15), classification (16), user data (17), scan angle (18-19), point
      // source (20-21) and GPS time (22-29) are skipped: the first point's.
      not_first += std::memcmp(b + 15, first + 15, 15) != 0;
      skipped_vary += std::memcmp(a + 15, first_all + 15, 15) != 0;
    }
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(not_first, 0u);
  // So the full decode did decode the skipped layers, and they do vary in this file.
  EXPECT_GT(skipped_vary, 900u);  // 1,000 of the 1,065 points
}

TEST(LayeredChunkTest, ReadScanReadsCopcFlat) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/1.2-with-color.copc.laz");
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/las/1.2-with-color.las");
  const Scan copc = ReadScan(copc_path);
  const Scan las = ReadScan(las_path);
  EXPECT_EQ(copc.info.format.rfind("laz 1.4 pdrf 7 (", 0), 0u) << copc.info.format;
  EXPECT_EQ(copc.info.color_source, ColorSource::kRgb8);
  ASSERT_EQ(copc.cloud.size(), 1065u);
  // Same world positions (float storage: 1e-3 at 10^6) and colours, as sets.
  auto world = [](const Scan& s) {
    std::vector<std::array<double, 6>> v;
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const Eigen::Vector3d w = s.cloud.WorldPosition(i);
      const Point& p = s.cloud.points[i];
      v.push_back({std::round(w.x() * 100), std::round(w.y() * 100), std::round(w.z() * 100),
                   static_cast<double>(p.r), static_cast<double>(p.g), static_cast<double>(p.b)});
    }
    std::sort(v.begin(), v.end());
    return v;
  };
  EXPECT_EQ(world(copc), world(las));
}

// ---- corrupt chunks ---------------------------------------------------------------------------

// One chunk of a real file, copied out (the tests edit it), with what it takes to decode it.
struct TestChunk {
  LaszipInfo info;
  std::size_t record_length = 0;
  std::size_t layers = 0;  // number of layers
  std::vector<std::uint8_t> bytes;
  std::uint32_t count = 0;

  // Byte offset of layer size `i` (after the raw point and the count), and of the first layer.
  std::size_t LayerSizeAt(std::size_t i) const { return record_length + 4 + 4 * i; }
  std::size_t LayersBegin() const { return LayerSizeAt(layers); }
  std::uint32_t LayerSize(std::size_t i) const {
    return LoadLE<std::uint32_t>(bytes.data() + LayerSizeAt(i));
  }
  void SetLayerSize(std::vector<std::uint8_t>* chunk, std::size_t i, std::uint32_t v) const {
    std::memcpy(chunk->data() + LayerSizeAt(i), &v, 4);
  }

  // Decodes `chunk` (edited from `bytes`) and returns the InputError's message, or "" when the
  // decode succeeded (garbage values are a success: nothing in the bytes says they are wrong).
  std::string Error(const std::vector<std::uint8_t>& chunk, std::uint32_t points = 0) const {
    if (points == 0) points = count;
    std::vector<std::uint8_t> records(std::size_t{points} * record_length);
    try {
      DecodeLayeredChunk(info, chunk, points, records.data(), "chunk.laz");
    } catch (const InputError& e) {
      EXPECT_EQ(e.where(), "chunk.laz");
      EXPECT_EQ(e.message().find('\n'), std::string::npos) << "one line: " << e.message();
      return e.message();
    }
    return "";
  }
};

// The chunk of `f` whose point count is the largest (largest = true) or the smallest above 1000.
TestChunk PickChunk(const LasFile& f, std::size_t layers, bool largest) {
  const LasFile::ChunkSpan* best = nullptr;
  for (const LasFile::ChunkSpan& c : f.chunks) {
    if (!largest && c.count < 1000) continue;
    if (!best || (largest ? c.count > best->count : c.count < best->count)) best = &c;
  }
  TestChunk t;
  t.info = f.info;
  t.record_length = f.record_length;
  t.layers = layers;
  if (!best) return t;
  t.bytes.assign(f.bytes.begin() + static_cast<std::ptrdiff_t>(best->offset),
                 f.bytes.begin() + static_cast<std::ptrdiff_t>(best->offset + best->bytes));
  t.count = best->count;
  return t;
}

class CorruptChunkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto dir = testing::SharedDataDir();
    if (!dir) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent";
    // PDRF 6 (POINT14: 9 layers), chunks of up to 126,731 points; PDRF 7 (+ RGB14: 10 layers),
    // chunks of up to 24 points.
    const LasFile lone_star = ParseLas(*dir + "/peer_pdal/copc/lone-star.copc.laz");
    const LasFile color = ParseLas(*dir + "/peer_pdal/copc/1.2-with-color.copc.laz");
    big_ = PickChunk(lone_star, 9, /*largest=*/true);
    small_ = PickChunk(lone_star, 9, /*largest=*/false);
    color_ = PickChunk(color, 10, /*largest=*/true);
    ASSERT_EQ(big_.count, 126731u);
    ASSERT_GT(small_.count, 1000u);
    ASSERT_LT(small_.count, 50000u);
    ASSERT_EQ(color_.count, 24u);
    // The untouched chunks decode.
    for (const TestChunk* t : {&big_, &small_, &color_}) ASSERT_EQ(t->Error(t->bytes), "");
  }

  TestChunk big_, small_, color_;
};

TEST_F(CorruptChunkTest, TruncatedChunkIsOneClearError) {
  for (const TestChunk* t : {&big_, &color_}) {
    const std::size_t size = t->bytes.size();
    for (std::size_t keep :
         {std::size_t{0}, std::size_t{1}, t->record_length - 1, t->record_length,
          t->record_length + 3, t->LayersBegin() - 1, t->LayersBegin(), size / 2, size - 1}) {
      const std::vector<std::uint8_t> cut(t->bytes.begin(),
                                          t->bytes.begin() + static_cast<std::ptrdiff_t>(keep));
      const std::string e = t->Error(cut);
      EXPECT_NE(e.find("LAZ chunk"), std::string::npos) << keep << " bytes kept: '" << e << "'";
    }
    EXPECT_NE(t->Error({}).find("truncated LAZ chunk: 0 bytes"), std::string::npos);
  }
}

TEST_F(CorruptChunkTest, LayerSizesThatDoNotAddUpAreRejected) {
  for (const TestChunk* t : {&big_, &color_}) {
    for (std::size_t layer = 0; layer < t->layers; ++layer) {
      const std::uint32_t size = t->LayerSize(layer);
      for (std::uint32_t lie : {size + 1, size ^ 0x80000000u, 0xFFFFFFFFu}) {
        std::vector<std::uint8_t> c = t->bytes;
        t->SetLayerSize(&c, layer, lie);
        EXPECT_NE(t->Error(c).find("layer sizes add up to"), std::string::npos)
            << "layer " << layer;
      }
    }
  }
}

TEST_F(CorruptChunkTest, PointCountThatDisagreesIsRejected) {
  const std::string e = color_.Error(color_.bytes, color_.count + 1);
  EXPECT_NE(e.find(fmt::format("it declares {} points, the file's index {}", color_.count,
                               color_.count + 1)),
            std::string::npos)
      << e;
}

// A layer cut short while the sizes still add up (its last bytes become trailing zeros of the
// chunk's last layer): its decoder runs past its end, which must be reported, not read from the
// neighbour.
TEST_F(CorruptChunkTest, LayerThatEndsBeforeItsPointsIsReported) {
  const TestChunk& t = big_;
  const std::size_t last = t.layers - 1;
  for (std::size_t layer : {std::size_t{0}, std::size_t{1}, std::size_t{4}}) {
    ASSERT_GT(t.LayerSize(layer), 16u) << layer;
    std::vector<std::uint8_t> c = t.bytes;
    const std::uint32_t cut = t.LayerSize(layer) / 2;
    std::size_t begin = t.LayersBegin();
    for (std::size_t i = 0; i < layer; ++i) begin += t.LayerSize(i);
    const auto end = static_cast<std::ptrdiff_t>(begin + t.LayerSize(layer));
    c.erase(c.begin() + end - cut, c.begin() + end);
    c.insert(c.end(), cut, 0);
    t.SetLayerSize(&c, layer, t.LayerSize(layer) - cut);
    t.SetLayerSize(&c, last, t.LayerSize(last) + cut);
    const std::string e = t.Error(c);
    EXPECT_NE(e.find("ends before its " + std::to_string(t.count) + " points do"),
              std::string::npos)
        << "layer " << layer << ": '" << e << "'";
  }
}

// The streaming decoder gives in batches exactly the records of one call, whatever the batch
// sizes, and one object decodes chunk after chunk (its state restarts with each Begin).
TEST_F(CorruptChunkTest, BatchesGiveTheRecordsOfOneCall) {
  for (const TestChunk* t : {&small_, &color_}) {
    std::vector<std::uint8_t> whole(std::size_t{t->count} * t->record_length);
    DecodeLayeredChunk(t->info, t->bytes, t->count, whole.data(), "chunk.laz");
    LayeredChunkDecoder decoder(t->info);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::uint8_t> batched(whole.size(), 0xAB);
      decoder.Begin(t->bytes, t->count, "chunk.laz");
      std::uint32_t done = 0;
      for (std::uint32_t n : {1u, 5u, 17u, 256u, 1000u, 0u}) {
        n = std::min(n, t->count - done);
        decoder.Next(n, batched.data() + std::size_t{done} * t->record_length);
        done += n;
      }
      decoder.Next(t->count - done, batched.data() + std::size_t{done} * t->record_length);
      EXPECT_TRUE(batched == whole) << "pass " << pass << ", " << t->count << " points";
    }
  }
}

// A chunk that declares 2^32 - 1 points (in its own count and in the file's index) is decoded
// batch by batch: the overrun check stops it soon after its bytes end, and nothing is ever
// allocated for the points it claims (a whole-chunk buffer would be 2^32 * 30 bytes).
TEST_F(CorruptChunkTest, HugeLyingCountCostsNoMemory) {
  const TestChunk& t = small_;
  constexpr std::uint32_t kLie = 0xFFFFFFFFu;
  std::vector<std::uint8_t> c = t.bytes;
  std::memcpy(c.data() + t.record_length, &kLie, 4);
  LayeredChunkDecoder decoder(t.info);
  decoder.Begin(c, kLie, "chunk.laz");
  std::vector<std::uint8_t> batch(std::size_t{4096} * t.record_length);
  std::string error;
  std::uint64_t decoded = 0;
  try {
    for (; decoded < kLie; decoded += 4096) decoder.Next(4096, batch.data());
  } catch (const InputError& e) {
    error = e.message();
  }
  EXPECT_NE(error.find("ends before its 4294967295 points do"), std::string::npos) << error;
  EXPECT_LT(decoded, std::uint64_t{t.count} + 2 * 4096);
}

TEST_F(CorruptChunkTest, EmptyFirstLayerIsRejected) {
  std::vector<std::uint8_t> c = color_.bytes;
  color_.SetLayerSize(&c, 0, 0);
  color_.SetLayerSize(&c, 1, color_.LayerSize(1) + color_.LayerSize(0));
  EXPECT_NE(color_.Error(c).find("channel/returns/XY layer is empty"), std::string::npos);
}

// Garbage: random bytes over the layers, the layer table or everything. Any outcome but a crash,
// a hang or a read outside the chunk (ASan) is acceptable; random layer tables must be caught.
TEST_F(CorruptChunkTest, GarbageNeverCrashes) {
  std::mt19937_64& rng = testing::TestRng();
  for (const TestChunk* t : {&color_, &small_}) {
    const int trials = t == &color_ ? 400 : 40;
    int errors = 0, random_tables = 0, random_tables_rejected = 0;
    for (int trial = 0; trial < trials; ++trial) {
      std::vector<std::uint8_t> c = t->bytes;
      const int mode = trial % 4;  // 0, 1: layers; 2: table and layers; 3: whole chunk
      const std::size_t from = mode < 2 ? t->LayersBegin() : (mode == 2 ? t->record_length : 0);
      const std::size_t flips = 1 + rng() % 64;
      for (std::size_t k = 0; k < flips; ++k) {
        c[from + rng() % (c.size() - from)] = static_cast<std::uint8_t>(rng());
      }
      const bool random_table = trial % 8 == 7;
      if (random_table) {
        for (std::size_t i = t->record_length; i < c.size(); ++i) {
          c[i] = static_cast<std::uint8_t>(rng());
        }
      }
      const bool error = !t->Error(c).empty();
      errors += error;
      random_tables += random_table;
      random_tables_rejected += random_table && error;
    }
    EXPECT_GT(errors, 0);
    EXPECT_EQ(random_tables_rejected, random_tables);
  }
}

TEST(LayeredChunkTest, ItemListsThatAreNotLayeredAreRejected) {
  std::vector<std::uint8_t> chunk(64, 0);
  std::vector<std::uint8_t> records(64);
  auto error = [&](const LaszipInfo& info) -> std::string {
    try {
      DecodeLayeredChunk(info, chunk, 1, records.data(), "x.laz");
    } catch (const InputError& e) {
      return e.message();
    }
    return "";
  };
  LaszipInfo info;
  EXPECT_NE(error(info).find("no items"), std::string::npos);
  info.items = {{ItemType::kRgb14, 6, 3}, {ItemType::kPoint14, 30, 3}};
  EXPECT_NE(error(info).find("exactly one POINT14 item, first"), std::string::npos);
  info.items = {{ItemType::kPoint14, 28, 3}};
  EXPECT_NE(error(info).find("has 28 bytes, 30 expected"), std::string::npos);
  info.items = {{ItemType::kPoint10, 20, 2}};
  EXPECT_NE(error(info).find("cannot be in a layered chunk"), std::string::npos);
  info.items = {{ItemType::kPoint14, 30, 5}};
  EXPECT_NE(error(info).find("version 5"), std::string::npos);
  info.items = {{ItemType::kPoint14, 30, 3}, {ItemType::kRgb14, 6, 3}, {ItemType::kRgbNir14, 8, 3}};
  EXPECT_NE(error(info).find("appears twice"), std::string::npos);
  // A valid list and a one-point chunk of exactly one raw record: that record.
  info.items = {{ItemType::kPoint14, 30, 3}};
  chunk.assign(30, 7);
  EXPECT_EQ(error(info), "");
  EXPECT_EQ(records[0], 7);
  EXPECT_EQ(records[29], 7);
}

}  // namespace
}  // namespace autotour::io::laz
