// Tests of the E57 reader: every file of ../shared/data/peer_e57 (record counts from its
// README.md; the values established against their twins: bunnyInt32 against bunnyDouble,
// ColouredCubeFloat against ColouredCubeDouble, lion_takanawa_3scans against the PLY it was made
// from), the CRC-32C, and files written here by e57_writer for the edge cases (bit-packed fields
// that straddle packets, poses, spherical coordinates, invalid states, damaged and lying files).

#include "autotour/io/e57/e57_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/core/mapped_file.h"
#include "autotour/io/e57/e57_pages.h"
#include "autotour/io/e57/e57_writer.h"
#include "autotour/io/io_test_utils.h"
#include "autotour/io/read_scan.h"
#include "autotour/io/readers.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using reader_testing::ExpectInputError;
using reader_testing::HasWarning;

// ---- helpers ----------------------------------------------------------------------------------

struct WorldPoint {
  double x, y, z;
  std::uint8_t r, g, b;
};

// Every kept point of every scan (or of scan `only`), in double, through the reader's lower layer.
std::vector<WorldPoint> ReadWorld(const InputBytes& input, int only = -1) {
  const e57::Reader reader(input);
  std::vector<WorldPoint> out;
  for (std::size_t i = 0; i < reader.document().scans.size(); ++i) {
    if (only >= 0 && static_cast<int>(i) != only) continue;
    reader.Decode(i, [&](const e57::Batch& b) {
      for (std::size_t j = 0; j < b.size; ++j) {
        out.push_back({b.x[j], b.y[j], b.z[j], b.r ? b.r[j] : std::uint8_t{0},
                       b.g ? b.g[j] : std::uint8_t{0}, b.b ? b.b[j] : std::uint8_t{0}});
      }
    });
  }
  return out;
}

std::vector<WorldPoint> ReadWorldFile(const std::string& path, int only = -1) {
  const MappedFile file(path);
  return ReadWorld(InputBytes(file.bytes(), path), only);
}

std::span<const std::uint8_t> Bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// Recomputes every page's checksum (after a test edited the payload).
void Repage(std::string* file) {
  for (std::size_t at = 0; at + e57::kPageSize <= file->size(); at += e57::kPageSize) {
    auto* page = reinterpret_cast<std::uint8_t*>(file->data()) + at;
    const std::uint32_t crc = e57::Crc32c(page, e57::kPagePayload);
    for (int k = 0; k < 4; ++k) {
      page[e57::kPagePayload + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
    }
  }
}

// Replaces `from` by `to` (same length) once in the file's bytes, then fixes the checksums.
void Patch(std::string* file, const std::string& from, const std::string& to) {
  ASSERT_EQ(from.size(), to.size());
  const std::size_t at = file->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  file->replace(at, from.size(), to);
  Repage(file);
}

e57::WriterScan RandomScan(std::size_t n, std::uint32_t seed, bool spherical = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-20.0, 20.0), range(0.5, 30.0), angle(-3.0, 3.0),
      el(-1.5, 1.5);
  e57::WriterScan s;
  s.name = "random " + std::to_string(seed);
  s.spherical = spherical;
  for (std::size_t i = 0; i < n; ++i) {
    if (spherical) {
      s.coordinates[0].push_back(range(rng));
      s.coordinates[1].push_back(angle(rng));
      s.coordinates[2].push_back(el(rng));
    } else {
      for (auto& c : s.coordinates) c.push_back(u(rng));
    }
    s.rgb.push_back({static_cast<std::uint8_t>(rng()), static_cast<std::uint8_t>(rng()),
                     static_cast<std::uint8_t>(rng())});
  }
  return s;
}

// ---- CRC-32C
// --------------------------------------------------------------------------------------

TEST(Crc32c, KnownValue) {
  // The check value of CRC-32C (RFC 3720, B.4; "123456789" -> 0xE3069283).
  const std::string s = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(e57::Crc32cTable(p, s.size()), 0xE3069283u);
  EXPECT_EQ(e57::Crc32c(p, s.size()), 0xE3069283u);
  // RFC 3720 B.4: 32 bytes of zeros give 0x8A9136AA.
  const std::vector<std::uint8_t> zeros(32, 0);
  EXPECT_EQ(e57::Crc32cTable(zeros.data(), zeros.size()), 0x8A9136AAu);
}

TEST(Crc32c, TableAndHardwareAgree) {
  if (!e57::HasHardwareCrc32c()) GTEST_SKIP() << "SKIPPED LOUDLY: no SSE4.2 on this CPU";
  std::vector<std::uint8_t> data(3100);
  for (auto& b : data) b = static_cast<std::uint8_t>(testing::TestRng()());
  // Below, at and above the three-lane block (1008 bytes) and several blocks.
  for (std::size_t n : {0, 1, 7, 8, 9, 63, 1007, 1008, 1009, 1020, 1021, 2016, 2030, 3000}) {
    for (std::size_t offset : {0, 1, 3}) {
      if (offset + n > data.size()) continue;
      EXPECT_EQ(e57::Crc32cHardware(data.data() + offset, n),
                e57::Crc32cTable(data.data() + offset, n))
          << n << " bytes at " << offset;
    }
  }
}

// ---- the peer files ---------------------------------------------------------------------------

struct PeerFile {
  const char* name;
  std::vector<std::uint64_t> records;  // per scan, from README.md
  std::uint64_t points;                // kept
};

TEST(E57Reader, PeerFilesReadWithTheirRecordCounts) {
  AT_SHARED_DATA_OR_SKIP(dir, "peer_e57");
  const std::vector<PeerFile> files = {
      {"pdal_A4.e57", {4}, 4},
      {"pdal_A4_moved.e57", {4}, 4},
      {"pdal_A_B.e57", {2, 4}, 6},
      {"pdal_A_moved_B.e57", {2, 4}, 6},
      {"pdal_A_merged_B.e57", {6}, 6},
      {"pdal_A_B_different_dims.e57", {1, 1}, 2},
      {"pdal_B2.e57", {2}, 2},
      {"libe57td_bunnyDouble.e57", {30571}, 30571},
      {"libe57td_bunnyInt32.e57", {30571}, 30571},
      {"libe57td_ColouredCubeFloat.e57", {7680}, 7680},
      {"libe57td_ColouredCubeDouble.e57", {7680}, 7680},
      {"libe57td_ColourRepresentation.e57", {153}, 153},
      {"lion_takanawa_3scans.e57", {150530, 78241, 113218}, 341989},
  };
  for (const PeerFile& f : files) {
    SCOPED_TRACE(f.name);
    const Scan s = ReadScan(dir + "/" + f.name);
    EXPECT_EQ(s.info.points, f.points);
    EXPECT_EQ(s.cloud.size(), f.points);
    EXPECT_EQ(s.info.declared_points, f.points);
    ASSERT_EQ(s.info.sub_scans.size(), f.records.size());
    for (std::size_t i = 0; i < f.records.size(); ++i) {
      EXPECT_EQ(s.info.sub_scans[i].records, f.records[i]);
      EXPECT_EQ(s.info.sub_scans[i].points, f.records[i]);
      EXPECT_TRUE(s.info.sub_scans[i].selected);
    }
    EXPECT_EQ(s.info.format, "e57 1.0 (" + std::to_string(f.records.size()) +
                                 (f.records.size() == 1 ? " scan)" : " scans)"));
  }
}

TEST(E57Reader, PeerFilesWithoutPointsAreOneClearError) {
  AT_SHARED_DATA_OR_SKIP(dir, "peer_e57");
  ExpectInputError(dir + "/libe57td_bad-crc.e57",
                   "corrupt E57 file: page 0 (bytes 0-1023) fails its CRC-32C checksum");
  ExpectInputError(dir + "/libe57td_InvalidCVHeader.e57",
                   "E57 scan 0 (''): invalid CompressedVector header at byte 48: section id 182");
  ExpectInputError(dir + "/libe57td_PinholeImageWithDistortionParameters.e57",
                   "E57 file has no 3D scans (data3D is empty; it holds 3 images)");
  ExpectInputError(dir + "/libe57td_empty.e57", "E57 file has no 3D scans (data3D is empty)");
  ExpectInputError(dir + "/libe57td_ZeroPoints.e57",
                   "E57 file has no points: its 1 scan declares 0 records");
  ExpectInputError(dir + "/libe57td_ZeroPointsInvalid.e57",
                   "E57 file has no points: its 1 scan declares 0 records");
}

TEST(E57Reader, ColourAndIntensityOfThePdalFiles) {
  AT_SHARED_DATA_OR_SKIP(dir, "peer_e57");
  const Scan a4 = ReadScan(dir + "/pdal_A4.e57");
  EXPECT_TRUE(a4.info.has_color);
  EXPECT_EQ(a4.info.color_bits, 8);
  EXPECT_EQ(a4.info.color_source, ColorSource::kRgb8);
  EXPECT_TRUE(a4.info.warnings.empty());
  // The first point's x lies inside the declared bounds of cartesianX.
  const Eigen::Vector3d p0 = a4.cloud.WorldPosition(0);
  EXPECT_GE(p0.x(), -44.9522019);
  EXPECT_LE(p0.x(), -44.3000984);
  // 16-bit colour (0..65535) is scaled to 8 bits.
  const Scan c = ReadScan(dir + "/libe57td_ColourRepresentation.e57");
  EXPECT_EQ(c.info.color_bits, 16);
  EXPECT_EQ(c.info.color_source, ColorSource::kRgb16);
  // One scan with intensity only, one with colour: the colourless one is grey, with a warning.
  const Scan d = ReadScan(dir + "/pdal_A_B_different_dims.e57");
  EXPECT_TRUE(d.info.has_color);
  EXPECT_TRUE(HasWarning(d, "has no colour among coloured scans"));
  const Point& grey = d.cloud.points[0];
  EXPECT_EQ(grey.r, grey.g);
  EXPECT_EQ(grey.g, grey.b);
}

TEST(E57Reader, BunnyInt32EqualsBunnyDoubleWithinTheScale) {
  AT_SHARED_DATA_OR_SKIP(dir, "peer_e57");
  const std::string int_path = dir + "/libe57td_bunnyInt32.e57";
  const MappedFile int_file(int_path);
  const InputBytes int_input(int_file.bytes(), int_path);
  const e57::Reader int_reader(int_input);
  const e57::ScanDescription& s = int_reader.document().scans[0];
  ASSERT_EQ(s.fields[0].type, e57::FieldType::kScaledInteger);
  const double scale = s.fields[0].scale;  // 1e-6 in the file
  EXPECT_NEAR(scale, 1e-6, 1e-18);
  const std::vector<WorldPoint> a = ReadWorld(int_input);
  const std::vector<WorldPoint> b = ReadWorldFile(dir + "/libe57td_bunnyDouble.e57");
  ASSERT_EQ(a.size(), 30571u);
  ASSERT_EQ(b.size(), a.size());
  // Rounding to the nearest multiple of the scale errs by at most half of it (plus the double
  // rounding of integer * scale, ~1e-16 here).
  const double tolerance = scale / 2 + 1e-12;
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    worst = std::max(
        {worst, std::abs(a[i].x - b[i].x), std::abs(a[i].y - b[i].y), std::abs(a[i].z - b[i].z)});
  }
  EXPECT_LE(worst, tolerance);
  // Measured: 0. bunnyDouble holds the very products integer * 1e-6 in double, so the two decode
  // to the same bits; the tolerance is what the standard guarantees, not what these files need.
  ::testing::Test::RecordProperty("worst_difference", std::to_string(worst));
}

TEST(E57Reader, ColouredCubeFloatEqualsDoubleWithinFloatPrecision) {
  AT_SHARED_DATA_OR_SKIP(dir, "peer_e57");
  const std::vector<WorldPoint> f = ReadWorldFile(dir + "/libe57td_ColouredCubeFloat.e57");
  const std::vector<WorldPoint> d = ReadWorldFile(dir + "/libe57td_ColouredCubeDouble.e57");
  ASSERT_EQ(f.size(), 7680u);
  ASSERT_EQ(d.size(), f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    // A double rounded to float moves by at most half an ulp: |v| * 2^-24.
    for (auto [a, b] : {std::pair{f[i].x, d[i].x}, {f[i].y, d[i].y}, {f[i].z, d[i].z}}) {
      ASSERT_LE(std::abs(a - b), std::abs(b) * 0x1p-24) << "point " << i;
      ASSERT_EQ(a, static_cast<double>(static_cast<float>(b))) << "point " << i;
    }
    ASSERT_EQ(std::tie(f[i].r, f[i].g, f[i].b), std::tie(d[i].r, d[i].g, d[i].b)) << i;
  }
}

// The three posed spherical scans equal the PLY they were made from, as a set of points and
// colours. Compared in double: the E57 side through e57::Reader (world coordinates in double),
// the PLY side as the floats it stores (its origin is 0: the statue is within 1024 units), both
// rounded to 1e-7 as integers, then sorted by (x, y, z, r, g, b).
TEST(E57Reader, LionThreeScansEqualThePly) {
  AT_SHARED_DATA_OR_SKIP(e57_path, "peer_e57/lion_takanawa_3scans.e57");
  AT_SHARED_DATA_OR_SKIP(ply_path, "statue_lion_takanawa/lion_takanawa.ply");
  using Key = std::tuple<std::int64_t, std::int64_t, std::int64_t, int, int, int>;
  auto key = [](double x, double y, double z, int r, int g, int b) {
    return Key{std::llround(x * 1e7), std::llround(y * 1e7), std::llround(z * 1e7), r, g, b};
  };
  std::vector<Key> from_e57, from_ply;
  for (const WorldPoint& p : ReadWorldFile(e57_path)) {
    from_e57.push_back(key(p.x, p.y, p.z, p.r, p.g, p.b));
  }
  const Scan ply = ReadScan(ply_path);
  ASSERT_EQ(ply.cloud.origin, Eigen::Vector3d::Zero());
  for (const Point& p : ply.cloud.points) from_ply.push_back(key(p.x, p.y, p.z, p.r, p.g, p.b));
  ASSERT_EQ(from_e57.size(), 341989u);
  ASSERT_EQ(from_ply.size(), from_e57.size());
  std::sort(from_e57.begin(), from_e57.end());
  std::sort(from_ply.begin(), from_ply.end());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < from_ply.size(); ++i) differ += from_e57[i] != from_ply[i];
  EXPECT_EQ(differ, 0u);
  // And through ReadScan (float storage): the same count, the poses listed.
  const Scan s = ReadScan(e57_path);
  EXPECT_EQ(s.info.points, 341989u);
  ASSERT_EQ(s.info.sub_scans.size(), 3u);
  EXPECT_EQ(s.info.sub_scans[0].name, "station 1");
  EXPECT_DOUBLE_EQ(s.info.sub_scans[1].rotation_wxyz[0], 0.8658935039207541);
  EXPECT_DOUBLE_EQ(s.info.sub_scans[2].translation[1], 0.4173983905842924);
}

TEST(E57Reader, ScanSelectsOneScan) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_e57/pdal_A_B.e57");
  ReadOptions options;
  options.e57_scan = 1;
  const Scan b = ReadScan(path, options);
  EXPECT_EQ(b.info.points, 4u);
  ASSERT_EQ(b.info.sub_scans.size(), 2u);
  EXPECT_FALSE(b.info.sub_scans[0].selected);
  EXPECT_EQ(b.info.sub_scans[0].points, 0u);
  EXPECT_TRUE(b.info.sub_scans[1].selected);
  EXPECT_EQ(b.info.sub_scans[1].points, 4u);
  options.e57_scan = 0;
  const Scan a = ReadScan(path, options);
  EXPECT_EQ(a.info.points, 2u);
  // The two scans add up to the whole file, point for point (identity poses).
  const Scan all = ReadScan(path);
  ASSERT_EQ(all.cloud.size(), a.cloud.size() + b.cloud.size());
  for (std::size_t i = 0; i < all.cloud.size(); ++i) {
    const Scan& part = i < a.cloud.size() ? a : b;
    const std::size_t j = i < a.cloud.size() ? i : i - a.cloud.size();
    EXPECT_EQ(all.cloud.WorldPosition(i), part.cloud.WorldPosition(j)) << i;
  }
  options.e57_scan = 2;
  ExpectInputError(path, "--scan 2: the E57 file has 2 scans (0 to 1)", options);
  options.e57_scan = -2;
  ExpectInputError(path, "--scan must be 0 or more", options);
}

TEST(E57Reader, ScanOnAnotherFormatIsAnError) {
  const std::string ply = testing::WriteTempFile("one.xyz", "1 2 3\n");
  ReadOptions options;
  options.e57_scan = 0;
  ExpectInputError(ply, "--scan 0 selects a scan of an E57 file; this file is not E57", options);
}

// ---- files written here -------------------------------------------------------------------------

TEST(E57Reader, WrittenFileReadsBackExactly) {
  // Small packets (7 records): records straddle packets; 2-bit invalid states that are not
  // byte-aligned; single and double precision; a posed spherical scan.
  e57::WriterScan a = RandomScan(1000, 1);
  a.records_per_packet = 7;
  a.invalid_state.assign(1000, 0);
  for (std::size_t i = 0; i < 1000; i += 10) a.invalid_state[i] = (i / 10) % 2 == 0 ? 2 : 1;
  e57::WriterScan b = RandomScan(500, 2, /*spherical=*/true);
  b.pose.rotation_wxyz = {std::cos(0.3), 0.0, 0.0, std::sin(0.3)};  // 0.6 rad about z
  b.pose.translation = {10, -5, 2};
  e57::WriterScan c = RandomScan(300, 3);
  c.single = true;
  const std::string bytes = e57::WriteE57({a, b, c});
  const InputBytes input(Bytes(bytes), "written.e57");
  const std::vector<WorldPoint> w = ReadWorld(input);
  ASSERT_EQ(w.size(), 900u + 500u + 300u);
  std::size_t k = 0;
  for (std::size_t i = 0; i < 1000; ++i) {
    if (a.invalid_state[i] != 0) continue;
    EXPECT_EQ(w[k].x, a.coordinates[0][i]);
    EXPECT_EQ(w[k].y, a.coordinates[1][i]);
    EXPECT_EQ(w[k].z, a.coordinates[2][i]);
    EXPECT_EQ(w[k].r, a.rgb[i][0]);
    EXPECT_EQ(w[k].b, a.rgb[i][2]);
    ++k;
  }
  const double ca = std::cos(0.6), sa = std::sin(0.6);
  for (std::size_t i = 0; i < 500; ++i, ++k) {
    const double r = b.coordinates[0][i], az = b.coordinates[1][i], el = b.coordinates[2][i];
    const double x = r * std::cos(el) * std::cos(az), y = r * std::cos(el) * std::sin(az),
                 z = r * std::sin(el);
    EXPECT_NEAR(w[k].x, ca * x - sa * y + 10, 1e-12);
    EXPECT_NEAR(w[k].y, sa * x + ca * y - 5, 1e-12);
    EXPECT_NEAR(w[k].z, z + 2, 1e-12);
  }
  for (std::size_t i = 0; i < 300; ++i, ++k) {
    EXPECT_EQ(w[k].x, static_cast<double>(static_cast<float>(c.coordinates[0][i])));
  }
  // Through ReadScanFromBytes: the invalid records are dropped, counted and announced.
  const Scan s = ReadScanFromBytes(Bytes(bytes), "written.e57");
  EXPECT_EQ(s.info.points, 1700u);
  EXPECT_EQ(s.info.declared_points, 1800u);
  EXPECT_EQ(s.info.dropped, 100u);
  EXPECT_TRUE(HasWarning(s, "100 E57 records marked invalid"));
  EXPECT_EQ(s.info.sub_scans[0].points, 900u);
  EXPECT_EQ(s.info.format, "e57 1.0 (3 scans)");
}

// ScaledInteger coordinates of 17 bits (not byte-aligned) and of 16 (the whole-load path), a
// 12-bit intensity: the values are the stored integers times the scale, exactly; without colour
// the intensity becomes the grey.
TEST(E57Reader, ScaledIntegersAndIntensityReadBackExactly) {
  e57::WriterScan a = RandomScan(700, 31);  // coordinates in +-20
  a.scale = 0.0005;                         // +-40000: 17 bits
  a.rgb.clear();
  a.records_per_packet = 11;
  for (std::size_t i = 0; i < 700; ++i) a.intensity.push_back(static_cast<std::uint16_t>(i * 5));
  e57::WriterScan b = RandomScan(300, 32);
  b.scale = 0.001;  // +-20000: 16 bits
  b.rgb.clear();
  b.intensity.assign(300, 1000);
  const std::string bytes = e57::WriteE57({a, b});
  ASSERT_NE(bytes.find("type=\"ScaledInteger\""), std::string::npos);
  const std::vector<WorldPoint> w = ReadWorld(InputBytes(Bytes(bytes), "scaled.e57"));
  ASSERT_EQ(w.size(), 1000u);
  for (std::size_t i = 0; i < 1000; ++i) {
    const e57::WriterScan& s = i < 700 ? a : b;
    const std::size_t j = i < 700 ? i : i - 700;
    EXPECT_EQ(w[i].x, static_cast<double>(std::llround(s.coordinates[0][j] / s.scale)) * s.scale);
    EXPECT_EQ(w[i].z, static_cast<double>(std::llround(s.coordinates[2][j] / s.scale)) * s.scale);
    EXPECT_NEAR(w[i].y, s.coordinates[1][j], s.scale / 2 + 1e-12);
  }
  const Scan scan = ReadScanFromBytes(Bytes(bytes), "scaled.e57");
  EXPECT_EQ(scan.info.points, 1000u);
  EXPECT_EQ(scan.info.color_source, ColorSource::kIntensity);
  // Grey rises with the intensity of scan 0 (0, 5, ..., 3495).
  EXPECT_LT(scan.cloud.points[10].r, scan.cloud.points[600].r);
  EXPECT_EQ(scan.cloud.points[10].r, scan.cloud.points[10].g);
}

TEST(E57Reader, AllRecordsInvalidIsOneClearError) {
  e57::WriterScan a = RandomScan(10, 4);
  a.invalid_state.assign(10, 2);
  const std::string bytes = e57::WriteE57({a});
  const InputError e =
      testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(bytes), "invalid.e57"); });
  EXPECT_EQ(e.message(), "E57 file has no valid points: all 10 records are marked invalid");
}

TEST(E57Reader, ABadChecksumNamesThePage) {
  std::string bytes = e57::WriteE57({RandomScan(200, 5)});
  ASSERT_GT(bytes.size(), 3 * e57::kPageSize);
  bytes[2 * e57::kPageSize + 100] ^= 0x10;
  const InputError e =
      testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(bytes), "crc.e57"); });
  EXPECT_NE(e.message().find("page 2 (bytes 2048-3071) fails its CRC-32C checksum"),
            std::string::npos)
      << e.message();
}

TEST(E57Reader, LyingRecordCountsAreOneClearError) {
  const std::string good = e57::WriteE57({RandomScan(1000, 6)});
  // More records than the section can hold.
  std::string more = good;
  Patch(&more, "recordCount=\"1000\"", "recordCount=\"9000\"");
  testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(more), "more.e57"); });
  // A few more than written: the section holds them by size, but its packets end first.
  std::string few = good;
  Patch(&few, "recordCount=\"1000\"", "recordCount=\"1001\"");
  const InputError e = testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(few), "few.e57"); });
  EXPECT_NE(e.message().find("records missing"), std::string::npos) << e.message();
  // Fewer: the first 999 are read.
  std::string fewer = good;
  Patch(&fewer, "recordCount=\"1000\"", "recordCount=\"0999\"");
  EXPECT_EQ(ReadScanFromBytes(Bytes(fewer), "fewer.e57").info.points, 999u);
  // A section offset into a checksum, and a huge one.
  std::string offset = good;
  Patch(&offset, "fileOffset=\"48\" recordCount=\"1000\"",
        "fileOffset=\"1022\" recordCount=\"99\"");
  const InputError o =
      testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(offset), "offset.e57"); });
  EXPECT_NE(o.message().find("inside a page checksum"), std::string::npos) << o.message();
}

// Scans whose binary sections overlap would let a small file declare many times the records it
// holds (each scan's count is bounded by its own section): refused, naming both scans.
TEST(E57Reader, ScansSharingABinarySectionAreOneClearError) {
  std::string file = e57::WriteE57({RandomScan(1000, 10), RandomScan(1000, 11)});
  const std::size_t second = file.find("fileOffset=\"", file.find("fileOffset=\"48\"") + 1);
  ASSERT_NE(second, std::string::npos);
  const std::size_t begin = second + std::string("fileOffset=\"").size();
  const std::string offset = file.substr(begin, file.find('"', begin) - begin);
  ASSERT_GT(offset.size(), 2u);
  Patch(&file, "fileOffset=\"" + offset + "\"",
        "fileOffset=\"" + std::string(offset.size() - 2, '0') + "48\"");
  const InputError e = testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(file), "x.e57"); });
  EXPECT_NE(e.message().find("the binary sections of scan 0 ('random 10') and scan 1 ('random "
                             "11') overlap"),
            std::string::npos)
      << e.message();
  // Either scan alone still reads.
  ReadOptions one;
  one.e57_scan = 1;
  EXPECT_EQ(ReadScanFromBytes(Bytes(file), "x.e57", one).info.points, 1000u);
}

// The committed E57 fuzz seeds (fuzz/seeds/e57/) are the writer's files below, byte for byte:
// tiny, so that the fuzzer's mutations land in every layout the writer makes (double and single
// floats, colour, a 2-bit invalid state across several packets, spherical scans with poses,
// 17-bit scaled integers with a 12-bit intensity).
// AUTOTOUR_WRITE_E57_SEEDS=1 rewrites them (then commit them).
std::vector<std::pair<std::string, std::vector<e57::WriterScan>>> FuzzSeeds() {
  e57::WriterScan a = RandomScan(3, 21);
  e57::WriterScan b = RandomScan(5, 22);
  b.single = true;
  b.rgb.clear();
  b.invalid_state = {0, 1, 2, 0, 0};
  b.records_per_packet = 2;
  e57::WriterScan c = RandomScan(3, 23, /*spherical=*/true);
  c.pose.rotation_wxyz = {0.8658935039207541, 0.0087262032186418, 0.0151142273, -0.4999238475};
  c.pose.translation = {-4.887, 7.3456, -0.6605};
  e57::WriterScan d = RandomScan(2, 24, /*spherical=*/true);
  d.invalid_state = {2, 0};
  d.pose.rotation_wxyz = {0.0, 0.0, -0.0348994967, 0.9993908270};
  e57::WriterScan e = RandomScan(4, 25);
  e.scale = 0.0005;
  e.rgb.clear();
  e.intensity = {1, 20, 300, 4000};
  e.records_per_packet = 3;
  return {{"cartesian_double_rgb.e57", {a}},
          {"single_invalid_packets.e57", {b}},
          {"spherical_two_posed_scans.e57", {c, d}},
          {"scaled_integer_intensity.e57", {e}}};
}

TEST(E57Reader, FuzzSeedsAreTheWritersFilesAndRead) {
  const bool write = std::getenv("AUTOTOUR_WRITE_E57_SEEDS") != nullptr;
  const std::vector<std::size_t> points = {3, 3, 4, 4};
  const auto seeds = FuzzSeeds();
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    const auto& [name, scans] = seeds[k];
    SCOPED_TRACE(name);
    const std::string bytes = e57::WriteE57(scans);
    const std::string path = testing::SourcePath("fuzz/seeds/e57/" + name);
    if (write) {
      std::ofstream(path, std::ios::binary) << bytes;
    }
    EXPECT_EQ(testing::ReadFile(path), bytes);
    EXPECT_EQ(ReadScan(path).info.points, points[k]);
  }
}

TEST(E57Reader, TruncatedAndDamagedFilesNeverCrash) {
  const std::string good = e57::WriteE57({RandomScan(300, 7), RandomScan(200, 8, true)});
  for (std::size_t n = 1; n < good.size(); n += 97) {
    const std::string cut = good.substr(0, n);
    testing::ExpectInputError([&] { ReadScanFromBytes(Bytes(cut), "cut.e57"); });
  }
  // Random bytes anywhere, checksums fixed afterwards so that the upper layers see them.
  std::mt19937 rng(9);
  int read = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bad = good;
    for (int k = 0; k < 4; ++k) bad[rng() % bad.size()] = static_cast<char>(rng());
    Repage(&bad);
    try {
      ReadScanFromBytes(Bytes(bad), "bad.e57");
      ++read;
    } catch (const InputError&) {
    }
  }
  EXPECT_GT(read, 0);  // most damage lands in point values, which stay readable
}

}  // namespace
}  // namespace autotour::io
