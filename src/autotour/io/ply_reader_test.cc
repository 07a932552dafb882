#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "autotour/core/error.h"
#include "autotour/io/ply_writer.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using testing::WriteTempFile;

TEST(PlyReader, AsciiWithExtraPropertiesAndFaces) {
  const std::string path =
      WriteTempFile("a.ply",
                    "ply\nformat ascii 1.0\ncomment x\nelement vertex 2\n"
                    "property float y\nproperty float x\nproperty double z\n"
                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                    "property int extra\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n"
                    "1 2 3 10 20 30 7\n4 5 6 40 50 60 8\n3 0 1 1\n");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.format, "ply ascii");
  EXPECT_EQ(s.cloud.points[0].x, 2.f);
  EXPECT_EQ(s.cloud.points[0].y, 1.f);
  EXPECT_EQ(s.cloud.points[1].z, 6.f);
  EXPECT_EQ(s.cloud.points[1].g, 50);
  EXPECT_TRUE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 8);
}

std::string BinaryPly(bool big_endian, const std::string& props, const std::string& body, int n) {
  return std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
         " 1.0\nelement vertex " + std::to_string(n) + "\n" + props + "end_header\n" + body;
}

template <typename T>
std::string Bytes(T v, bool big_endian = false) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  if (big_endian) std::reverse(s.begin(), s.end());
  return s;
}

TEST(PlyReader, BinaryLittleEndianFastPath) {
  std::string body;
  for (int i = 0; i < 1000; ++i) {
    body += Bytes<float>(i * 0.5f) + Bytes<float>(-i) + Bytes<float>(2.f) +
            std::string(1, char(i % 256)) + std::string(1, char(7)) + std::string(1, char(9));
  }
  const std::string props =
      "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\n";
  const Scan s = ReadScan(WriteTempFile("b.ply", BinaryPly(false, props, body, 1000)));
  ASSERT_EQ(s.cloud.size(), 1000u);
  EXPECT_EQ(s.cloud.points[999].x, 499.5f);
  EXPECT_EQ(s.cloud.points[999].y, -999.f);
  EXPECT_EQ(s.cloud.points[300].r, 300 % 256);
  EXPECT_EQ(s.cloud.points[300].b, 9);
}

TEST(PlyReader, BinaryBigEndianDoubleAndUshortColour) {
  std::string body;
  body += Bytes<double>(637012.24, true) + Bytes<double>(849028.31, true) +
          Bytes<double>(431.66, true) + Bytes<std::uint16_t>(65535, true) +
          Bytes<std::uint16_t>(256, true) + Bytes<std::uint16_t>(0, true);
  const std::string props =
      "property double x\nproperty double y\nproperty double z\n"
      "property ushort red\nproperty ushort green\nproperty ushort blue\n";
  const Scan s = ReadScan(WriteTempFile("c.ply", BinaryPly(true, props, body, 1)));
  ASSERT_EQ(s.cloud.size(), 1u);
  // Stored as float relative to the origin: |x - origin| < 1024 gives a float step below 1.2e-4.
  EXPECT_NEAR(s.cloud.WorldPosition(0).x(), 637012.24, 1.2e-4);
  EXPECT_NEAR(s.cloud.WorldPosition(0).y(), 849028.31, 1.2e-4);
  EXPECT_EQ(s.cloud.origin.x(), 622.0 * 1024);  // 637012.24 rounded to a multiple of 1024
  EXPECT_EQ(s.cloud.points[0].r, 255);
  EXPECT_EQ(s.cloud.points[0].g, 1);
  EXPECT_EQ(s.info.color_bits, 16);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb16);
}

TEST(PlyReader, FloatColourInUnitRange) {
  const Scan s = ReadScan(WriteTempFile("f.ply",
                                        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float "
                                        "x\nproperty float y\nproperty float z\n"
                                        "property float r\nproperty float g\nproperty float "
                                        "b\nend_header\n0 0 0 1 0.5 0\n1 1 1 0 0 0.25\n"));
  EXPECT_EQ(s.cloud.points[0].r, 255);
  EXPECT_EQ(s.cloud.points[0].g, 128);
  EXPECT_EQ(s.cloud.points[1].b, 64);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgbFloat);
}

TEST(PlyReader, RejectsLyingHeaderBeforeAllocating) {
  const std::string props = "property float x\nproperty float y\nproperty float z\n";
  const std::string path =
      WriteTempFile("l.ply", BinaryPly(false, props, std::string(24, '\0'), 1000000000));
  EXPECT_THROW(ReadScan(path), InputError);
}

TEST(PlyReader, WriterRoundTrip) {
  PointCloud c;
  c.origin = {1e5, 2e5, 0};
  c.points.push_back(Point{1.5f, -2.f, 3.f, 1, 2, 3, 0});
  c.points.push_back(Point{0.f, 0.f, 0.f, 255, 0, 128, 0});
  const std::string path = testing::MakeTempDir() + "/w.ply";
  WritePly(c, path);
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_NEAR(s.cloud.WorldPosition(0).x(), 100001.5, 1e-9);
  EXPECT_NEAR(s.cloud.WorldPosition(1).y(), 2e5, 1e-9);
  EXPECT_EQ(s.cloud.points[1].b, 128);
}

}  // namespace
}  // namespace autotour::io

namespace autotour::io {
namespace {

// The first vertex of a binary little-endian PLY with float x y z first, decoded independently of
// the reader (header text scanned for end_header).
std::array<float, 3> FirstVertex(const std::string& path, std::array<int, 3>* rgb,
                                 std::size_t record, std::size_t rgb_offset) {
  std::ifstream in(path, std::ios::binary);
  std::string head(8192, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  const std::size_t body = head.find("end_header\n") + 11;
  std::array<float, 3> xyz;
  std::memcpy(xyz.data(), head.data() + body, 12);
  for (int c = 0; c < 3; ++c) (*rgb)[c] = static_cast<unsigned char>(head[body + rgb_offset + c]);
  (void)record;
  return xyz;
}

struct RealPly {
  const char* path;
  std::size_t points;
};

// Every real PLY of ../shared/data: the count SOURCES.md gives, colour present, and the first
// point's exact values (float coordinates stored with a zero origin are bit-exact).
TEST(PlyRealScans, CountsColoursAndFirstPoint) {
  const RealPly scans[] = {{"indoor_kitchen_7scenes/redkitchen_fused_1cm.ply", 1653953},
                           {"indoor_office_kinect/office1_finite.ply", 254456},
                           {"statue_lion_takanawa/lion_takanawa.ply", 341989},
                           {"cathedral_sibenik/sibenik.ply", 5999980}};
  for (const RealPly& r : scans) {
    AT_SHARED_DATA_OR_SKIP(path, r.path);
    const Scan s = ReadScan(path);
    EXPECT_EQ(s.cloud.size(), r.points) << r.path;
    EXPECT_EQ(s.info.dropped, 0u);
    EXPECT_TRUE(s.info.has_color) << r.path;
    EXPECT_EQ(s.info.color_bits, 8);
    EXPECT_TRUE(s.cloud.origin.isZero()) << r.path;
    std::array<int, 3> rgb{};
    const std::array<float, 3> first = FirstVertex(path, &rgb, 15, 12);
    EXPECT_EQ(s.cloud.points[0].x, first[0]) << r.path;
    EXPECT_EQ(s.cloud.points[0].y, first[1]) << r.path;
    EXPECT_EQ(s.cloud.points[0].z, first[2]) << r.path;
    EXPECT_EQ(s.cloud.points[0].r, rgb[0]) << r.path;
    EXPECT_EQ(s.cloud.points[0].g, rgb[1]) << r.path;
    EXPECT_EQ(s.cloud.points[0].b, rgb[2]) << r.path;
    // Plausible colours: not all one value, mean luminance neither black nor white.
    double sum = 0;
    std::size_t distinct_r = 0;
    std::array<bool, 256> seen{};
    for (const Point& p : s.cloud.points) {
      sum += 0.299 * p.r + 0.587 * p.g + 0.114 * p.b;
      if (!seen[p.r]) ++distinct_r, seen[p.r] = true;
    }
    const double mean = sum / s.cloud.size();
    EXPECT_GT(mean, 30.0) << r.path;
    EXPECT_LT(mean, 240.0) << r.path;
    EXPECT_GT(distinct_r, 64u) << r.path;
  }
}

// Regression tests for inputs found by fuzz/ply_fuzz (docs/reliability.md). They read from memory
// through ReadScanFromBytes, the entry point the fuzz targets use.
Scan ReadPlyBytes(const std::string& bytes, const ReadOptions& options = {}) {
  return ReadScanFromBytes({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()},
                           "fuzz.ply", options);
}

void ExpectPlyError(const std::string& bytes, const std::string& needle) {
  try {
    ReadPlyBytes(bytes);
    ADD_FAILURE() << "no InputError (expected '" << needle << "')";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find(needle), std::string::npos) << e.message();
    EXPECT_EQ(e.where(), "fuzz.ply");
  }
}

TEST(PlyReader, CoordinateBeyondFloatRangeIsInvalid) {
  // A first point at x = 1e233 put the origin there; the next point's offset, -1e233, became an
  // infinite float. Coordinates beyond 1e30 are now invalid like NaN (generic and fast paths).
  const std::string doubles = "property double x\nproperty double y\nproperty double z\n";
  const std::string generic = BinaryPly(true, doubles,
                                        Bytes(1e233, true) + Bytes(2.0, true) + Bytes(3.0, true) +
                                            Bytes(4.0, true) + Bytes(5.0, true) + Bytes(6.0, true),
                                        2);
  ExpectPlyError(generic, "point 0 has a coordinate beyond +-1e30");
  const std::string floats = "property float x\nproperty float y\nproperty float z\n";
  const std::string fast =
      BinaryPly(false, floats,
                Bytes(1.f) + Bytes(2.f) + Bytes(3.f) + Bytes(4.f) + Bytes(-3e38f) + Bytes(6.f), 2);
  ExpectPlyError(fast, "point 1 has a coordinate beyond +-1e30");

  ReadOptions drop;
  drop.drop_invalid = true;
  for (const std::string& bytes : {generic, fast}) {
    const Scan s = ReadPlyBytes(bytes, drop);
    ASSERT_EQ(s.cloud.size(), 1u);
    EXPECT_EQ(s.info.dropped, 1u);
    EXPECT_TRUE(s.cloud.WorldPosition(0).allFinite());
  }
  EXPECT_EQ(ReadPlyBytes(fast, drop).cloud.points[0].y, 2.f);
  EXPECT_EQ(ReadPlyBytes(generic, drop).cloud.points[0].z, 6.f);
}

TEST(PlyReader, HeightRampOverAFewUlps) {
  // z from 0 to the smallest denormal: 1 / (hi - lo) in float was infinite and t = 0 * inf NaN.
  const std::string floats = "property float x\nproperty float y\nproperty float z\n";
  const float tiny = std::numeric_limits<float>::denorm_min();
  const Scan s = ReadPlyBytes(
      BinaryPly(false, floats,
                Bytes(1.f) + Bytes(2.f) + Bytes(0.f) + Bytes(4.f) + Bytes(5.f) + Bytes(tiny), 2));
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.color_source, ColorSource::kHeightRamp);
  // The two ends of the viridis ramp (cloud_builder.cc).
  EXPECT_EQ(s.cloud.points[0].r, 68);
  EXPECT_EQ(s.cloud.points[0].b, 84);
  EXPECT_EQ(s.cloud.points[1].r, 253);
  EXPECT_EQ(s.cloud.points[1].g, 231);
}

TEST(PlyReader, NonFiniteIntensitiesBecomeBlackOrWhite) {
  // Intensity as grey used the NaN and Inf values in its percentiles (NaN breaks nth_element's
  // ordering) and cast NaN to uint8 (UB). Now: percentiles of the finite values, NaN and -Inf
  // black, +Inf white.
  const std::string props =
      "property float x\nproperty float y\nproperty float z\nproperty float intensity\n";
  const float values[5] = {1.f, 2.f, std::numeric_limits<float>::quiet_NaN(),
                           std::numeric_limits<float>::infinity(),
                           -std::numeric_limits<float>::infinity()};
  std::string body;
  for (int i = 0; i < 5; ++i) body += Bytes<float>(i) + Bytes(0.f) + Bytes(0.f) + Bytes(values[i]);
  const Scan s = ReadPlyBytes(BinaryPly(false, props, body, 5));
  ASSERT_EQ(s.cloud.size(), 5u);
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
  const std::array<int, 5> grey = {0, 255, 0, 255, 0};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(s.cloud.points[i].g, grey[i]) << "point " << i;
}

TEST(PlyReader, HugeListCountsAreErrors) {
  // ascii: a list count of 5.5e58 was cast to size_t (UB) before being compared with the words.
  const std::string ascii_header =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty list uchar int vertex_indices\nend_header\n";
  ExpectPlyError(ascii_header + "0 0 0 " + std::string(59, '5') + " 1 2\n", "too few values");
  ExpectPlyError(ascii_header + "0 0 0 3 1 2\n", "too few values");
  EXPECT_EQ(ReadPlyBytes(ascii_header + "0 0 7 2 1 2\n").cloud.points[0].z, 7.f);
  // binary: counts are checked against the bytes left before any size arithmetic.
  const std::string props =
      "property float x\nproperty float y\nproperty float z\n"
      "property list int int indices\n";
  const std::string xyz = Bytes(1.f) + Bytes(2.f) + Bytes(3.f);
  ExpectPlyError(BinaryPly(false, props, xyz + Bytes<int>(0x7fffffff) + Bytes<int>(0), 1),
                 "truncated PLY body (a list of");
  ExpectPlyError(BinaryPly(false, props, xyz + Bytes<int>(-1) + Bytes<int>(0), 1),
                 "bad PLY list count");
  const Scan s = ReadPlyBytes(BinaryPly(false, props, xyz + Bytes<int>(1) + Bytes<int>(9), 1));
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.cloud.points[0].z, 3.f);
}

TEST(PlyRealScans, SibenikBoundingBoxMatchesSources) {
  AT_SHARED_DATA_OR_SKIP(path, "cathedral_sibenik/sibenik.ply");
  const BoundingBox b = ComputeBoundingBox(ReadScan(path).cloud);
  EXPECT_NEAR(b.min.x(), -20.141, 1e-3);
  EXPECT_NEAR(b.max.x(), 20.141, 1e-3);
  EXPECT_NEAR(b.min.y(), -8.497, 1e-3);
  EXPECT_NEAR(b.max.z(), 30.600, 1e-3);
}

}  // namespace
}  // namespace autotour::io
