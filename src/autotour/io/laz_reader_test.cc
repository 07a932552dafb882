// Tests of the LAZ (LASzip) decoding in the LAS reader, on the PDAL files in
// ../shared/data/peer_pdal/laz/ (read in place; EXPECTATIONS.md, LAZ section): every LAZ with an
// uncompressed twin must decode to the twin's point records byte for byte (x, y, z, intensity,
// return and classification fields, GPS time, RGB), and ReadScan must give the twin's points;
// lone-star.laz (no twin) must give its documented count and bounds. Corrupt files built from
// the real ones (truncated, a lying chunk table, garbage in a chunk) must give one InputError.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/read_scan.h"
#include "autotour/io/readers.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

std::vector<std::uint8_t> Bytes(const std::string& path) {
  const std::string s = testing::ReadFile(path);
  return {s.begin(), s.end()};
}

template <typename T>
T Get(const std::vector<std::uint8_t>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

// The uncompressed point records of a LAS file (header count * record length at the offset).
std::vector<std::uint8_t> LasRecords(const std::vector<std::uint8_t>& las) {
  const auto offset = Get<std::uint32_t>(las, 96);
  const auto length = Get<std::uint16_t>(las, 105);
  const auto n = Get<std::uint32_t>(las, 107);
  return {las.begin() + offset, las.begin() + offset + std::size_t{n} * length};
}

std::vector<std::uint8_t> Decode(const std::vector<std::uint8_t>& laz, const std::string& name) {
  return DecodeLazRecords(InputBytes(laz, name));
}

// The message of the InputError that decoding `bytes` as a scan throws ("" when none).
std::string ReadError(const std::vector<std::uint8_t>& bytes, const std::string& name) {
  try {
    ReadScanFromBytes(bytes, name);
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), name);
    return e.message();
  }
  return "";
}

void ExpectRecordsEqualTwin(const std::string& laz_name, const std::string& las_name,
                            std::size_t points) {
  AT_SHARED_DATA_OR_SKIP(laz_path, "peer_pdal/laz/" + laz_name);
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/laz/" + las_name);
  const std::vector<std::uint8_t> las = Bytes(las_path);
  const std::vector<std::uint8_t> twin = LasRecords(las);
  const std::vector<std::uint8_t> decoded = Decode(Bytes(laz_path), laz_path);
  const std::size_t length = Get<std::uint16_t>(las, 105);
  ASSERT_EQ(twin.size(), points * length);
  ASSERT_EQ(decoded.size(), twin.size()) << laz_name;
  std::size_t differing = 0, first = points;
  for (std::size_t i = 0; i < points; ++i) {
    if (std::memcmp(decoded.data() + i * length, twin.data() + i * length, length) != 0) {
      ++differing;
      first = std::min(first, i);
    }
  }
  EXPECT_EQ(differing, 0u) << laz_name << ": first differing point " << first;
}

TEST(LazPeer, AutzenTrimRecordsEqualTheTwin) {
  ExpectRecordsEqualTwin("autzen_trim.laz", "autzen_trim.las", 110000);
}

TEST(LazPeer, SimpleRecordsEqualTheTwin) {
  ExpectRecordsEqualTwin("simple.laz", "simple.las", 1065);
}

TEST(LazPeer, OldLaszipVersion1ItemsEqualTheTwin) {
  // LASzip 1.2r0: compressor 1 (one pointwise stream, no chunk table), items of version 1.
  ExpectRecordsEqualTwin("simple-laszip-compressor-version-1.2r0.laz", "simple.las", 1065);
}

void ExpectScanEqualsTwin(const std::string& laz_name, const std::string& las_name,
                          const std::string& format) {
  AT_SHARED_DATA_OR_SKIP(laz_path, "peer_pdal/laz/" + laz_name);
  AT_SHARED_DATA_OR_SKIP(las_path, "peer_pdal/laz/" + las_name);
  const Scan laz = ReadScan(laz_path);
  const Scan las = ReadScan(las_path);
  EXPECT_EQ(laz.info.format, format);
  EXPECT_EQ(laz.info.color_source, las.info.color_source);
  EXPECT_EQ(laz.info.has_color, las.info.has_color);
  EXPECT_EQ(laz.cloud.origin, las.cloud.origin);
  ASSERT_EQ(laz.cloud.size(), las.cloud.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < las.cloud.size(); ++i) {
    const Point& a = laz.cloud.points[i];
    const Point& b = las.cloud.points[i];
    differing += a.x != b.x || a.y != b.y || a.z != b.z || a.r != b.r || a.g != b.g || a.b != b.b;
  }
  EXPECT_EQ(differing, 0u) << laz_name;
}

TEST(LazPeer, ReadScanGivesTheTwinsPoints) {
  ExpectScanEqualsTwin("autzen_trim.laz", "autzen_trim.las",
                       "laz 1.2 pdrf 3 (LASzip 2.2r0, pointwise chunked)");
  ExpectScanEqualsTwin("simple.laz", "simple.las",
                       "laz 1.2 pdrf 3 (LASzip 3.4r3, pointwise chunked)");
  ExpectScanEqualsTwin("simple-laszip-compressor-version-1.2r0.laz", "simple.las",
                       "laz 1.2 pdrf 3 (LASzip 1.2r0, pointwise)");
}

TEST(LazPeer, SixteenBitColourInOneChunkShiftsEveryChunk) {
  // ReadLas maps colours to 8 bits with one shift for the whole file (8 if any value > 255).
  // A LAZ reader learns the maximum only while decoding, chunk by chunk: make only the middle
  // chunk of autzen_trim (whose colours are all <= 255) 16-bit and check that the chunks before
  // and after it are shifted too. The first point of a chunk is stored raw: setting its colours'
  // high bytes to 0x12 changes nothing in the coded stream, and since autzen's high bytes never
  // change, every point of that chunk decodes with high byte 0x12.
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/autzen_trim.laz");
  std::vector<std::uint8_t> b = Bytes(path);
  laz::LaszipInfo info;
  info.compressor = laz::Compressor::kPointwiseChunked;
  info.chunk_size = 50000;
  info.items = {{laz::ItemType::kPoint10, 20, 2},
                {laz::ItemType::kGpsTime11, 8, 2},
                {laz::ItemType::kRgb12, 6, 2}};
  const laz::ChunkTable table =
      laz::ReadChunkTable(info, b, Get<std::uint32_t>(b, 96), b.size(), 110000, path);
  ASSERT_EQ(table.chunks.size(), 3u);
  const std::size_t rgb_at = table.chunks[1].offset + 28;
  for (int c = 0; c < 3; ++c) b[rgb_at + 2 * c + 1] = 0x12;

  const std::vector<std::uint8_t> records = Decode(b, "sixteen.laz");
  const Scan s = ReadScanFromBytes(b, "sixteen.laz");
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb16);
  ASSERT_EQ(s.cloud.size(), 110000u);
  std::size_t differing = 0, nonzero = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const Point& p = s.cloud.points[i];
    const std::uint8_t* r = records.data() + i * 34 + 28;
    differing += p.r != Get<std::uint16_t>(records, i * 34 + 28) >> 8 ||
                 p.g != Get<std::uint16_t>(records, i * 34 + 30) >> 8 ||
                 p.b != Get<std::uint16_t>(records, i * 34 + 32) >> 8;
    nonzero += r[1] != 0;
  }
  EXPECT_EQ(differing, 0u);
  EXPECT_EQ(nonzero, table.chunks[1].count);  // exactly the middle chunk is 16-bit
}

TEST(LazPeer, LoneStarCountAndBounds) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/lone-star.laz");
  const Scan s = ReadScan(path);
  EXPECT_EQ(s.cloud.size(), 518862u);
  EXPECT_EQ(s.info.format, "laz 1.1 pdrf 1 (LASzip 2.2r0, pointwise chunked)");
  EXPECT_FALSE(s.info.has_color);
  // EXPECTATIONS.md, COPC section: x 515,368-515,401, y 4,918,340-4,918,381, z 2,322-2,338.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const Eigen::Vector3d w = s.cloud.WorldPosition(i);
    lo = lo.cwiseMin(w);
    hi = hi.cwiseMax(w);
  }
  EXPECT_GE(lo.x(), 515368.0);
  EXPECT_LE(hi.x(), 515402.0);
  EXPECT_GE(lo.y(), 4918340.0);
  EXPECT_LE(hi.y(), 4918382.0);
  EXPECT_GE(lo.z(), 2322.0);
  EXPECT_LE(hi.z(), 2339.0);
  // And the extent really spans those ranges (not a handful of points).
  EXPECT_GT(hi.x() - lo.x(), 30.0);
  EXPECT_GT(hi.y() - lo.y(), 38.0);
  // The decoded extent lies inside the header's bbox (max x at byte 179, min x at 187, ...),
  // within 3 mm of it: the writer's bbox is up to 2.3 mm loose on every side.
  const std::vector<std::uint8_t> b = Bytes(path);
  for (int a = 0; a < 3; ++a) {
    const double header_max = Get<double>(b, 179 + 16 * a),
                 header_min = Get<double>(b, 187 + 16 * a);
    EXPECT_LE(hi[a], header_max + 1e-4) << "axis " << a;
    EXPECT_GE(hi[a], header_max - 3e-3) << "axis " << a;
    EXPECT_GE(lo[a], header_min - 1e-4) << "axis " << a;
    EXPECT_LE(lo[a], header_min + 3e-3) << "axis " << a;
  }
}

// ---- corrupt files, made from autzen_trim.laz (3 chunks of <= 50,000 points) ----

struct Autzen {
  std::vector<std::uint8_t> bytes;
  std::size_t points_at = 0;  // offset_to_points: the chunk table offset (i64) is stored here
  std::size_t table_at = 0;   // the chunk table
};

Autzen LoadAutzen(const std::string& path) {
  Autzen a;
  a.bytes = Bytes(path);
  a.points_at = Get<std::uint32_t>(a.bytes, 96);
  a.table_at = static_cast<std::size_t>(Get<std::int64_t>(a.bytes, a.points_at));
  return a;
}

TEST(LazReject, TruncatedFilesGiveOneClearError) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/autzen_trim.laz");
  const Autzen a = LoadAutzen(path);
  // Cut inside the chunk table, inside the last chunk, the first chunk, the offset, the VLRs.
  for (const std::size_t size : {a.bytes.size() - 4, a.table_at + 4, a.table_at - 1000,
                                 a.points_at + 500, a.points_at + 4, std::size_t{1000}}) {
    const std::vector<std::uint8_t> cut(a.bytes.begin(), a.bytes.begin() + size);
    const std::string message = ReadError(cut, "cut.laz");
    EXPECT_FALSE(message.empty()) << "no error for a file cut at " << size;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
  EXPECT_NE(ReadError({a.bytes.begin(), a.bytes.begin() + a.table_at - 1000}, "cut.laz")
                .find("chunk table at byte"),
            std::string::npos);
}

TEST(LazReject, LyingChunkTableGivesOneClearError) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/autzen_trim.laz");
  const Autzen a = LoadAutzen(path);
  auto with = [&](std::size_t at, std::uint32_t v) {
    std::vector<std::uint8_t> b = a.bytes;
    std::memcpy(b.data() + at, &v, 4);
    return b;
  };
  // More chunks than 110,000 points in chunks of 50,000 make, and a huge count.
  EXPECT_NE(ReadError(with(a.table_at + 4, 4), "lie.laz").find("corrupt LAZ chunk table"),
            std::string::npos);
  EXPECT_NE(ReadError(with(a.table_at + 4, 0xFFFFFFF0u), "lie.laz").find("corrupt LAZ chunk table"),
            std::string::npos);
  // An unknown table version.
  EXPECT_NE(ReadError(with(a.table_at, 7), "lie.laz").find("chunk table version 7"),
            std::string::npos);
  // The table offset pointing into the VLRs, and beyond the file.
  EXPECT_NE(ReadError(with(a.points_at, 100), "lie.laz").find("chunk table offset"),
            std::string::npos);
  EXPECT_NE(ReadError(with(a.points_at, 0x7FFFFFF0u), "lie.laz").find("beyond the file"),
            std::string::npos);
  // The header claiming more points than the chunks hold.
  EXPECT_NE(ReadError(with(107, 160000), "lie.laz").find("corrupt LAZ chunk table"),
            std::string::npos);
  // Chunk sizes that do not fit before the table: the coded sizes garbled.
  std::vector<std::uint8_t> garbled = a.bytes;
  for (std::size_t i = a.table_at + 8; i < garbled.size(); ++i) garbled[i] ^= 0x5A;
  EXPECT_FALSE(ReadError(garbled, "lie.laz").empty());
}

TEST(LazReject, GarbageInAChunkGivesOneClearError) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/autzen_trim.laz");
  const Autzen a = LoadAutzen(path);
  // Overwrite 64 bytes in the middle of each chunk in turn (chunk k starts after the previous).
  for (const std::size_t at :
       {a.points_at + 5000, (a.points_at + a.table_at) / 2, a.table_at - 3000}) {
    std::vector<std::uint8_t> b = a.bytes;
    for (std::size_t i = at; i < at + 64; ++i) b[i] = static_cast<std::uint8_t>(i * 131);
    const std::string message = ReadError(b, "garbage.laz");
    EXPECT_NE(message.find("corrupt LAZ chunk"), std::string::npos)
        << "garbage at " << at << ": '" << message << "'";
  }
}

TEST(LazReject, NoLaszipVlr) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/simple.laz");
  std::vector<std::uint8_t> b = Bytes(path);
  b[227 + 2] = 'X';  // the LASzip VLR's user id, first VLR after the 227-byte header
  EXPECT_NE(ReadError(b, "novlr.laz").find("without a LASzip VLR"), std::string::npos);
}

TEST(LazReject, ItemsThatDoNotMatchThePointFormat) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/laz/simple.laz");
  const std::vector<std::uint8_t> good = Bytes(path);
  const std::size_t vlr = 227 + 54;  // the LASzip VLR payload
  {
    std::vector<std::uint8_t> b = good;
    b[vlr + 34 + 6 + 4] = 9;  // GPSTIME11 of version 9
    EXPECT_NE(ReadError(b, "items.laz").find("unsupported LASzip item GPSTIME11"),
              std::string::npos);
  }
  {
    std::vector<std::uint8_t> b = good;
    b[vlr + 34 + 12] = 7;  // RGB12 -> GPSTIME11
    EXPECT_NE(ReadError(b, "items.laz").find("RGB12 expected"), std::string::npos);
  }
  {
    std::vector<std::uint8_t> b = good;
    b[vlr] = 9;  // compressor 9
    EXPECT_NE(ReadError(b, "items.laz").find("unsupported LASzip compressor 9"), std::string::npos);
  }
}

}  // namespace
}  // namespace autotour::io
