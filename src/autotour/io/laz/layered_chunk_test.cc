// Tests of the layered chunk decoder (LAS 1.4 point formats 6-8 in LAZ) on PDAL's COPC files,
// which are LAZ 1.4 files with variable chunks (EXPECTATIONS.md, COPC section): read flat, chunk
// by chunk, they must give the points of their uncompressed or pointwise twins. Corrupt chunks
// (truncated, lying layer sizes, garbage) must give one InputError or garbage values, never a
// crash or a read outside the chunk (run under ASan: scripts/test.sh asan).

#include "autotour/io/laz/layered_chunk.h"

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
#include "autotour/io/laz/arithmetic_decoder.h"
#include "autotour/io/laz/integer_decompressor.h"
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

  // The LASzip VLR (user "laszip encoded", record 22204).
  std::size_t pos = header_size;
  bool found = false;
  for (std::uint32_t v = 0; v < vlrs; ++v) {
    const std::string user(reinterpret_cast<const char*>(d + pos + 2), 14);
    const std::uint16_t record = LoadLE<std::uint16_t>(d + pos + 18);
    const std::uint16_t length = LoadLE<std::uint16_t>(d + pos + 20);
    const std::uint8_t* p = d + pos + 54;
    if (user == "laszip encoded" && record == 22204) {
      found = true;
      f.info.compressor = static_cast<Compressor>(LoadLE<std::uint16_t>(p));
      f.info.chunk_size = LoadLE<std::uint32_t>(p + 12);
      const std::uint16_t items = LoadLE<std::uint16_t>(p + 32);
      for (std::uint16_t i = 0; i < items; ++i) {
        f.info.items.push_back({static_cast<ItemType>(LoadLE<std::uint16_t>(p + 34 + 6 * i)),
                                LoadLE<std::uint16_t>(p + 36 + 6 * i),
                                LoadLE<std::uint16_t>(p + 38 + 6 * i)});
      }
    }
    pos += 54 + length;
  }
  EXPECT_TRUE(found) << path;

  // The chunk table (LASzip's lasreadpoint.cpp, read_chunk_table): its offset is the i64 at the
  // start of the point data; then u32 version, u32 chunk count, and the counts (variable chunks)
  // and byte sizes, each predicted from the previous one by a 32-bit, 2-context integer coder.
  const std::size_t table = static_cast<std::size_t>(LoadLE<std::int64_t>(d + f.offset_to_points));
  const std::uint32_t chunk_count = LoadLE<std::uint32_t>(d + table + 4);
  ArithmeticDecoder dec(std::span<const std::uint8_t>(f.bytes).subspan(table + 8));
  IntegerDecompressor ic(&dec, 32, 2);
  const bool variable = f.info.chunk_size == kVariableChunkSize;
  std::int32_t last_count = 0, last_bytes = 0;
  std::size_t start = f.offset_to_points + 8;
  std::uint64_t remaining = f.point_count;
  for (std::uint32_t c = 0; c < chunk_count; ++c) {
    std::uint32_t count;
    if (variable) {
      last_count = ic.Decompress(last_count, 0);
      count = static_cast<std::uint32_t>(last_count);
    } else {
      count = static_cast<std::uint32_t>(std::min<std::uint64_t>(f.info.chunk_size, remaining));
    }
    last_bytes = ic.Decompress(last_bytes, 1);
    f.chunks.push_back({start, static_cast<std::size_t>(last_bytes), count});
    start += static_cast<std::size_t>(last_bytes);
    remaining -= count;
  }
  return f;
}

// Decodes every chunk of `f` in file order into uncompressed records.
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

TEST(LayeredChunkTest, ColorCopcEqualsItsLasTwin) {
  AT_SHARED_DATA_OR_SKIP(copc_path, "peer_pdal/copc/1.2-with-color.copc.laz");
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/las/1.2-with-color.las");
  const LasFile copc = ParseLas(copc_path);
  const LasFile las = ParseLas(las_path);
  ASSERT_EQ(copc.pdrf, 7);
  ASSERT_EQ(copc.info.compressor, Compressor::kLayeredChunked);
  ASSERT_EQ(copc.point_count, 1065u);
  ASSERT_EQ(las.point_count, 1065u);
  const std::vector<Pt> a = Points(copc, DecodeFlat(copc));
  const std::vector<Pt> b = Points(
      las,
      las.bytes.size() >= las.offset_to_points
          ? std::vector<std::uint8_t>(las.bytes.begin() + las.offset_to_points, las.bytes.end())
          : std::vector<std::uint8_t>());
  ASSERT_EQ(a.size(), b.size());
  int differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].Near(b[i]) && differ++ < 5) {
      ADD_FAILURE() << "sorted point " << i << ": copc (" << a[i].x << ", " << a[i].y << ", "
                    << a[i].z << ") i " << a[i].intensity << " rgb " << a[i].r << "," << a[i].g
                    << "," << a[i].b << " ret " << a[i].return_number << "/"
                    << a[i].number_of_returns << " class " << a[i].classification << " t "
                    << a[i].gps_time << "; las (" << b[i].x << ", " << b[i].y << ", " << b[i].z
                    << ") i " << b[i].intensity << " rgb " << b[i].r << "," << b[i].g << ","
                    << b[i].b << " ret " << b[i].return_number << "/" << b[i].number_of_returns
                    << " class " << b[i].classification << " t " << b[i].gps_time;
    }
  }
  EXPECT_EQ(differ, 0);
  // PDAL's sample values (EXPECTATIONS.md): p0 of the LAS file is in the set, with its colour.
  const Pt p0{637012.24, 849028.31, 431.66, 143, 0, 0, 0, 68, 77, 88, 0};
  EXPECT_TRUE(std::any_of(a.begin(), a.end(), [&](const Pt& p) {
    return std::abs(p.x - p0.x) < 1e-6 && std::abs(p.y - p0.y) < 1e-6 &&
           std::abs(p.z - p0.z) < 1e-6 && p.intensity == 143 && p.r == 68 && p.g == 77 && p.b == 88;
  }));
}

TEST(LayeredChunkTest, LoneStarCopcDecodesAllPointsInItsBounds) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/copc/lone-star.copc.laz");
  const LasFile f = ParseLas(path);
  ASSERT_EQ(f.pdrf, 6);
  ASSERT_EQ(f.point_count, 518862u);
  EXPECT_EQ(f.scale[0], 0.00025);
  EXPECT_EQ(f.scale[1], 0.00025);
  EXPECT_EQ(f.scale[2], 0.00025);
  const std::vector<Pt> pts = Points(f, DecodeFlat(f));
  // The header's bounding box (x 515,368.6-515,401.0, y 4,918,340.4-4,918,381.1, z 2,322.9-2,338.6,
  // EXPECTATIONS.md) is the data's, to the 0.00025 grid: wrong decoded coordinates would fall
  // outside it or leave it unfilled.
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const Pt& p : pts) {
    const std::array<double, 3> w = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], w[a]);
      hi[a] = std::max(hi[a], w[a]);
    }
    ASSERT_TRUE(p.return_number >= 1 && p.return_number <= p.number_of_returns)
        << p.return_number << "/" << p.number_of_returns;
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], f.bbox_min[a], f.scale[a]) << "axis " << a;
    EXPECT_NEAR(hi[a], f.bbox_max[a], f.scale[a]) << "axis " << a;
  }
}

}  // namespace
}  // namespace autotour::io::laz
