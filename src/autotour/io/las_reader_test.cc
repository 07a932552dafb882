// Tests of the LAS reader: PDAL's LAS test files (values from
// /work/shared/data/peer_pdal/EXPECTATIONS.md), the three real LAS scans (values from
// /work/shared/data/SOURCES.md), and synthetic files built here for every PDRF and every
// malformed-header case.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/io_test_utils.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using reader_testing::HasWarning;
using testing::SourcePath;
using testing::WriteTempFile;

static_assert(std::endian::native == std::endian::little,
              "the synthetic files are written with memcpy, i.e. in host (little) endian order");

// ---- helpers ----------------------------------------------------------------------------------

// Minimum record size of PDRF 0-10 and the byte offset of R in each (-1: no colour), straight
// from the LAS 1.4 specification (tables 7-17), written out again here rather than shared with
// the reader so that a wrong table in either one shows up.
constexpr std::array<int, 11> kMinRecord = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
constexpr std::array<int, 11> kRgbOffset = {-1, -1, 20, 28, -1, 28, -1, 30, 30, -1, 30};

// Tolerance for a world position read back from the cloud. The cloud stores floats relative to
// its origin, so each coordinate carries a rounding error of at most half a float ulp of the
// relative value, which is <= |relative| * 2^-24 (6e-5 at 1000 units, 2.4e-4 at 4000). The
// expected values are decimals, within ~1e-9 of the doubles the file decodes to; 1e-6 covers that.
// This is as tight as float storage allows: a reader that lost precision anywhere else (e.g. by
// converting to float before subtracting the origin) fails it by orders of magnitude.
double FloatTolerance(double expected, double origin) {
  return std::abs(expected - origin) * 0x1p-24 + 1e-6;
}

void ExpectWorldNear(const Scan& s, std::size_t i, double x, double y, double z) {
  ASSERT_LT(i, s.cloud.size());
  const Eigen::Vector3d w = s.cloud.WorldPosition(i);
  const Eigen::Vector3d& o = s.cloud.origin;
  EXPECT_NEAR(w.x(), x, FloatTolerance(x, o.x())) << "x of point " << i;
  EXPECT_NEAR(w.y(), y, FloatTolerance(y, o.y())) << "y of point " << i;
  EXPECT_NEAR(w.z(), z, FloatTolerance(z, o.z())) << "z of point " << i;
}

void ExpectRgb(const Scan& s, std::size_t i, int r, int g, int b) {
  ASSERT_LT(i, s.cloud.size());
  const Point& p = s.cloud.points[i];
  EXPECT_EQ(p.r, r) << "red of point " << i;
  EXPECT_EQ(p.g, g) << "green of point " << i;
  EXPECT_EQ(p.b, b) << "blue of point " << i;
}

// The message of the InputError that reading `path` throws ("" when nothing is thrown).
std::string ReadError(const std::string& path, const ReadOptions& options = {}) {
  try {
    ReadScan(path, options);
  } catch (const InputError& e) {
    return e.message();
  }
  return "";
}

template <typename T>
T Get(const std::string& s, std::size_t at) {
  T v;
  std::memcpy(&v, s.data() + at, sizeof(T));
  return v;
}

// A deliberately naive reference decoder (header fields at their spec offsets, one point at a
// time), used to check *every* point the reader returns, not just the documented samples.
void ExpectMatchesReferenceDecode(const Scan& s, const std::string& path) {
  const std::string b = testing::ReadFile(path);
  ASSERT_GE(b.size(), 227u);
  const int minor = static_cast<std::uint8_t>(b[25]);
  const auto offset = Get<std::uint32_t>(b, 96);
  const int pdrf = static_cast<std::uint8_t>(b[104]) & 0x3F;
  const auto stride = Get<std::uint16_t>(b, 105);
  std::uint64_t n = Get<std::uint32_t>(b, 107);
  if (minor >= 4 && Get<std::uint64_t>(b, 247) != 0) n = Get<std::uint64_t>(b, 247);
  ASSERT_EQ(s.cloud.size(), n);
  const int rgb = kRgbOffset.at(pdrf);
  unsigned max_rgb = 0;
  for (std::uint64_t i = 0; rgb >= 0 && i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      max_rgb =
          std::max<unsigned>(max_rgb, Get<std::uint16_t>(b, offset + i * stride + rgb + 2 * c));
    }
  }
  const int shift = max_rgb > 255 ? 8 : 0;
  std::uint64_t bad = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::size_t p = offset + i * stride;
    std::array<double, 3> world;
    for (int a = 0; a < 3; ++a) {
      world[a] = Get<std::int32_t>(b, p + 4 * a) * Get<double>(b, 131 + 8 * a) +
                 Get<double>(b, 155 + 8 * a);
    }
    const Eigen::Vector3d w = s.cloud.WorldPosition(i);
    for (int a = 0; a < 3; ++a) {
      if (std::abs(w[a] - world[a]) > FloatTolerance(world[a], s.cloud.origin[a])) {
        if (++bad <= 5)
          ADD_FAILURE() << "point " << i << " axis " << a << ": " << w[a] << " vs " << world[a];
      }
    }
    if (rgb >= 0) {
      const Point& q = s.cloud.points[i];
      const std::array<int, 3> got = {q.r, q.g, q.b};
      for (int c = 0; c < 3; ++c) {
        if (got[c] != (Get<std::uint16_t>(b, p + rgb + 2 * c) >> shift)) {
          if (++bad <= 5) ADD_FAILURE() << "colour of point " << i << " channel " << c;
        }
      }
    }
  }
  EXPECT_EQ(bad, 0u) << "mismatches against the reference decode of " << path;
}

// ---- synthetic files ----------------------------------------------------------------------------

// Everything a synthetic LAS file is made of; the optional fields override the consistent default
// so that each test can break exactly one thing.
struct SyntheticLas {
  int major = 1;
  int minor = 2;
  int pdrf = 3;
  int extra_bytes = 0;  // bytes appended to every record beyond the PDRF's minimum
  std::array<double, 3> scale = {0.01, 0.01, 0.01};
  std::array<double, 3> offset = {0, 0, 0};
  std::vector<std::array<std::int32_t, 3>> xyz;
  std::vector<std::array<std::uint16_t, 3>> rgb;  // per point (zeros when shorter)
  std::vector<std::uint16_t> intensity;           // per point (zeros when shorter)
  std::vector<std::string> vlr_payloads;
  std::optional<std::uint32_t> vlr_count;     // declared VLRs; default: the payloads
  std::optional<std::uint64_t> point_count;   // declared points (both counts); default: xyz
  std::optional<std::uint32_t> legacy_count;  // overrides the 32-bit count only
  std::optional<std::uint8_t> pdrf_byte;      // the raw PDRF byte (compression bits)
  std::optional<int> header_size;
  std::optional<std::uint32_t> offset_to_points;
  std::optional<int> record_length;
  std::string evlr;      // 1.4+: payload of one extended VLR after the points ("" = none)
  std::string trailing;  // bytes after everything else
  std::string signature = "LASF";
};

template <typename T>
void Put(std::string* s, std::size_t at, T v) {
  std::memcpy(s->data() + at, &v, sizeof(T));
}

std::string BuildLas(const SyntheticLas& las) {
  const int header_size = las.header_size.value_or(las.minor >= 4   ? 375
                                                   : las.minor == 3 ? 235
                                                                    : 227);
  std::string vlrs;
  for (const std::string& payload : las.vlr_payloads) {
    std::string h(54, '\0');
    std::memcpy(h.data() + 2, "autotour_test", 13);
    Put<std::uint16_t>(&h, 18, 1);
    Put<std::uint16_t>(&h, 20, static_cast<std::uint16_t>(payload.size()));
    vlrs += h + payload;
  }
  const std::uint32_t offset = las.offset_to_points.value_or(header_size + vlrs.size());
  const int stride = las.record_length.value_or(kMinRecord.at(las.pdrf) + las.extra_bytes);
  const std::uint64_t n = las.point_count.value_or(las.xyz.size());

  std::string header(std::max(header_size, 375), '\0');
  std::memcpy(header.data(), las.signature.data(), std::min<std::size_t>(4, las.signature.size()));
  header[24] = static_cast<char>(las.major);
  header[25] = static_cast<char>(las.minor);
  std::memcpy(header.data() + 26, "autotour test", 13);
  Put<std::uint16_t>(&header, 94, static_cast<std::uint16_t>(header_size));
  Put<std::uint32_t>(&header, 96, offset);
  Put<std::uint32_t>(&header, 100, las.vlr_count.value_or(las.vlr_payloads.size()));
  header[104] = static_cast<char>(las.pdrf_byte.value_or(las.pdrf));
  Put<std::uint16_t>(&header, 105, static_cast<std::uint16_t>(stride));
  const std::uint32_t legacy = las.legacy_count.value_or(
      las.pdrf >= 6 || n > 0xFFFFFFFFu ? 0 : static_cast<std::uint32_t>(n));
  Put<std::uint32_t>(&header, 107, legacy);
  std::array<double, 3> lo = {0, 0, 0}, hi = {0, 0, 0};
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < las.xyz.size(); ++i) {
      const double v = las.xyz[i][a] * las.scale[a] + las.offset[a];
      lo[a] = i == 0 ? v : std::min(lo[a], v);
      hi[a] = i == 0 ? v : std::max(hi[a], v);
    }
    Put<double>(&header, 131 + 8 * a, las.scale[a]);
    Put<double>(&header, 155 + 8 * a, las.offset[a]);
    Put<double>(&header, 179 + 16 * a, hi[a]);
    Put<double>(&header, 187 + 16 * a, lo[a]);
  }
  if (las.minor >= 4) {
    const std::uint64_t evlr_start = las.evlr.empty() ? 0 : offset + las.xyz.size() * stride;
    Put<std::uint64_t>(&header, 235, evlr_start);
    Put<std::uint32_t>(&header, 243, las.evlr.empty() ? 0 : 1);
    Put<std::uint64_t>(&header, 247, n);
  }
  header.resize(header_size);

  std::string out = header + vlrs;
  if (out.size() < offset) out.resize(offset, '\0');  // pad to the declared point offset
  const int rgb = kRgbOffset.at(las.pdrf);
  for (std::size_t i = 0; i < las.xyz.size(); ++i) {
    // A test may declare a record shorter than its PDRF: only the fields that fit are written
    // (AddressSanitizer caught this helper writing the colour past a 28-byte record).
    std::string rec(std::max(stride, 0), '\0');
    for (int a = 0; a < 3 && 4 * a + 4 <= stride; ++a)
      Put<std::int32_t>(&rec, 4 * a, las.xyz[i][a]);
    if (i < las.intensity.size() && stride >= 14) Put<std::uint16_t>(&rec, 12, las.intensity[i]);
    if (rgb >= 0 && i < las.rgb.size() && rgb + 6 <= stride) {
      for (int c = 0; c < 3; ++c) Put<std::uint16_t>(&rec, rgb + 2 * c, las.rgb[i][c]);
    }
    // Extra bytes (none when a test declares a record shorter than the PDRF's).
    for (int k = kMinRecord.at(las.pdrf); k < stride; ++k) rec[k] = '\xEE';
    out += rec;
  }
  if (!las.evlr.empty()) {
    std::string h(60, '\0');
    std::memcpy(h.data() + 2, "autotour_test", 13);
    Put<std::uint64_t>(&h, 20, las.evlr.size());
    out += h + las.evlr;
  }
  return out + las.trailing;
}

std::string WriteLas(const std::string& name, const SyntheticLas& las) {
  return WriteTempFile(name, BuildLas(las));
}

// Three points with distinct integer coordinates, colours and intensities.
SyntheticLas ThreePoints(int pdrf, int minor = 2) {
  SyntheticLas las;
  las.minor = minor;
  las.pdrf = pdrf;
  las.xyz = {{100, -200, 300}, {-123456, 654321, 7}, {0, 1, -2}};
  las.rgb = {{10, 20, 30}, {255, 0, 128}, {1, 2, 3}};
  las.intensity = {100, 900, 500};
  return las;
}

// ---- PDAL's LAS test files --------------------------------------------------------------------

TEST(LasPeer, WithColorPointsAndEightBitColour) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/1.2-with-color.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1065u);
  EXPECT_EQ(s.info.points, 1065u);
  EXPECT_EQ(s.info.declared_points, 1065u);
  EXPECT_EQ(s.info.format, "las 1.2 pdrf 3");
  EXPECT_TRUE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 16);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);  // max 249: 8-bit values in 16-bit fields
  EXPECT_TRUE(s.info.warnings.empty());
  // Point data starts at 229 (two pad bytes after the header): reading at 227 shifts everything.
  ExpectWorldNear(s, 0, 637012.24, 849028.31, 431.66);
  ExpectWorldNear(s, 1, 636896.33, 849087.70, 446.39);
  ExpectWorldNear(s, 2, 636784.74, 849106.66, 426.71);
  ExpectWorldNear(s, 100, 636661.06, 849854.13, 424.90);
  ExpectWorldNear(s, 101, 636568.18, 850179.49, 441.80);
  ExpectWorldNear(s, 102, 636554.63, 850040.03, 499.11);
  ExpectWorldNear(s, 1064, 637342.85, 853240.32, 423.92);
  const std::array<std::array<int, 3>, 11> rgb = {{{68, 77, 88},
                                                   {92, 100, 110},
                                                   {79, 87, 87},
                                                   {100, 102, 116},
                                                   {162, 114, 145},
                                                   {163, 137, 155},
                                                   {154, 131, 144},
                                                   {104, 111, 126},
                                                   {164, 136, 156},
                                                   {72, 87, 82},
                                                   {117, 117, 136}}};
  for (std::size_t k = 0; k < rgb.size(); ++k)
    ExpectRgb(s, 100 * k, rgb[k][0], rgb[k][1], rgb[k][2]);
  ExpectRgb(s, 1064, 138, 107, 136);
  // Header bounds equal the data bounds in this file (EXPECTATIONS.md).
  const BoundingBox box = ComputeBoundingBox(s.cloud);
  EXPECT_NEAR(box.min.x(), 635619.85, 1e-3);
  EXPECT_NEAR(box.min.y(), 848899.70, 1e-3);
  EXPECT_NEAR(box.min.z(), 406.59, 1e-3);
  EXPECT_NEAR(box.max.x(), 638982.55, 1e-3);
  EXPECT_NEAR(box.max.y(), 853535.43, 1e-3);
  EXPECT_NEAR(box.max.z(), 586.38, 1e-3);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, HundredPoints) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/100-points.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 100u);
  ExpectWorldNear(s, 0, 636782.32, 849043.18, 426.41);
  ExpectRgb(s, 0, 140, 104, 132);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, Las14Pdrf6UsesIntensityFallback) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/test1_4.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1000u);
  EXPECT_EQ(s.info.declared_points, 1000u);
  EXPECT_EQ(s.info.format, "las 1.4 pdrf 6");
  ExpectWorldNear(s, 0, 1694510.386935, 1816497.966264, 5598.359613);
  EXPECT_FALSE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 0);
  // Intensities 2..68 vary, so they become the grey fallback (and a warning says so).
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
  EXPECT_TRUE(HasWarning(s, "intensity used as grey"));
  for (const Point& p : s.cloud.points) ASSERT_TRUE(p.r == p.g && p.g == p.b);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, WontCompress3) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/wontcompress3.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1000u);
  EXPECT_EQ(s.info.format, "las 1.4 pdrf 6");
  ExpectWorldNear(s, 0, 768323.751, 2028765.291, 105.58);
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, ExtraBytesUseRecordLengthAsStride) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/extrabytes.las");
  const Scan s = ReadScan(path);
  // Record length 61 = PDRF 3's 34 + 27 extra bytes; the same 1065 points as 1.2-with-color.
  ASSERT_EQ(s.cloud.size(), 1065u);
  EXPECT_EQ(s.info.format, "las 1.4 pdrf 3");
  ExpectWorldNear(s, 0, 637012.24, 849028.31, 431.66);
  ExpectWorldNear(s, 102, 636554.63, 850040.03, 499.11);
  ExpectWorldNear(s, 1064, 637342.85, 853240.32, 423.92);
  ExpectRgb(s, 0, 68, 77, 88);
  ExpectRgb(s, 500, 163, 137, 155);
  ExpectRgb(s, 1000, 117, 117, 136);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, EmptyGeotiffVlrsStride34) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/1.2-empty-geotiff-vlrs.las");
  const Scan s = ReadScan(path);
  // PDRF 1 (28 bytes) in 34-byte records; two VLRs have zero-length payloads, which is valid.
  ASSERT_EQ(s.cloud.size(), 43u);
  EXPECT_EQ(s.info.format, "las 1.2 pdrf 1");
  EXPECT_FALSE(HasWarning(s, "VLR"));
  ExpectWorldNear(s, 0, -19.929, -14.84025, -12.149);
  ExpectWorldNear(s, 42, 211.08525, 81.46075, -8.50575);
  // Every intensity is 0 here: a constant grey would carry nothing, so the height ramp is used.
  EXPECT_EQ(s.info.color_source, ColorSource::kHeightRamp);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, LotsOfVlrs) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/lots_of_vlr.las");
  const Scan s = ReadScan(path);
  // 390 VLRs end exactly at the point offset 81891: all present, no warning.
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.info.format, "las 1.1 pdrf 1");
  EXPECT_FALSE(HasWarning(s, "VLR"));
  ExpectWorldNear(s, 0, 715001.346, 839349.171, 17.275);
}

TEST(LasPeer, BadVlrCountWarnsAndReadsAllPoints) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/bad_vlr_count.las");
  const Scan s = ReadScan(path);
  EXPECT_TRUE(HasWarning(s, "header declares 3 VLRs, 2 present"));
  // The utm17.las points (EXPECTATIONS.md, reference table).
  const auto& utm17 = reader_testing::kUtm17;
  ASSERT_EQ(s.cloud.size(), 10u);
  for (std::size_t i = 0; i < utm17.size(); ++i)
    ExpectWorldNear(s, i, utm17[i][0], utm17[i][1], utm17[i][2]);
  ExpectRgb(s, 0, 0, 0, 0);  // RGB all 0 in the file
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, BadVlrCountIsAnErrorWhenStrict) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/bad_vlr_count.las");
  ReadOptions strict;
  strict.strict = true;
  EXPECT_NE(ReadError(path, strict).find("declares 3 VLRs, 2 present"), std::string::npos);
}

TEST(LasPeer, SpuriousPointOutsideHeaderBboxIsKept) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/spurious.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1065u);
  ExpectWorldNear(s, 0, -124.0687348, 44.0502429, 131.57);
  ExpectRgb(s, 0, 68, 77, 88);
  // Header min x is -123.0749695; p0 lies 0.99377 degrees west of it and sets the data bbox.
  EXPECT_LT(s.cloud.WorldPosition(0).x(), -123.0749695 - 0.99);
  EXPECT_NEAR(ComputeBoundingBox(s.cloud).min.x(), -124.0687348, 1e-5);
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, TestUtm16PointsSlightlyOutsideHeaderBbox) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/test_utm16.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 10u);
  ExpectWorldNear(s, 0, 809327.68, 4324249.48, 170.76);
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);  // intensities 240..280
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasPeer, Permutations10Pdrf0SkipsPointStartSignature) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/permutations_1.0_0.las");
  const Scan s = ReadScan(path);
  // The 0xCCDD pad of LAS 1.0 sits between the VLRs (end 1005) and the points (1007).
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.info.format, "las 1.0 pdrf 0");
  EXPECT_FALSE(s.info.has_color);
  ExpectWorldNear(s, 0, 470692.44, 4602888.90, 16.00);
}

TEST(LasPeer, Permutations12Pdrf2Colour) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/permutations_1.2_2.las");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.info.format, "las 1.2 pdrf 2");
  ExpectWorldNear(s, 0, 470692.44, 4602888.90, 16.00);
  ExpectRgb(s, 0, 255, 12, 234);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);
}

TEST(LasPeer, GarbageVlrCountAndShortBodyIsRejected) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/las/garbage_nVariableLength.las");
  // VLR count 1,069,128,089 with no room for any VLR, and 719 points declared where 718 fit.
  EXPECT_THROW(ReadScan(path), InputError);
  EXPECT_EQ(ReadError(path), "LAS header declares 719 points, the file holds 718");
}

// ---- the real scans -----------------------------------------------------------------------------

struct RealScan {
  const char* path;
  std::uint64_t points;
  std::array<double, 3> min, max;
  ColorSource color;
};

void CheckRealScan(const RealScan& r) {
  AT_SHARED_DATA_OR_SKIP(path, r.path);
  const Scan s = ReadScan(path);
  std::cout << "[ timing   ] " << r.path << ": " << s.cloud.size() << " points in "
            << s.info.load_seconds << " s\n";
  ::testing::Test::RecordProperty("load_seconds", std::to_string(s.info.load_seconds));
  ASSERT_EQ(s.cloud.size(), r.points);
  EXPECT_EQ(s.info.declared_points, r.points);
  EXPECT_TRUE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 16);
  EXPECT_EQ(s.info.color_source, r.color);
  EXPECT_TRUE(s.info.warnings.empty());
  const BoundingBox box = ComputeBoundingBox(s.cloud);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(box.min[a], r.min[a], 0.01) << "min, axis " << a;
    EXPECT_NEAR(box.max[a], r.max[a], 0.01) << "max, axis " << a;
  }
  ExpectMatchesReferenceDecode(s, path);
}

TEST(LasRealScan, AutzenStadiumCrop) {
  CheckRealScan({"urban_autzen_stadium/autzen_stadium_crop.las",
                 2634247,
                 {636416.00, 850932.01, 411.01},
                 {638416.00, 852931.98, 598.15},
                 ColorSource::kRgb8});
}

TEST(LasRealScan, AutzenStadiumCropColourRange) {
  AT_SHARED_DATA_OR_SKIP(path, "urban_autzen_stadium/autzen_stadium_crop.las");
  const Scan s = ReadScan(path);
  // SOURCES.md: values 0-255 in the 16-bit fields, min 47, max 255 (over R, G and B).
  int lo = 255, hi = 0;
  for (const Point& p : s.cloud.points) {
    lo = std::min({lo, int{p.r}, int{p.g}, int{p.b}});
    hi = std::max({hi, int{p.r}, int{p.g}, int{p.b}});
  }
  EXPECT_EQ(lo, 47);
  EXPECT_EQ(hi, 255);
}

TEST(LasRealScan, AutzenTrim) {
  CheckRealScan({"urban_autzen_trim/autzen_trim.las",
                 110000,
                 {636001.76, 848935.20, 406.26},
                 {637179.22, 849497.90, 520.51},
                 ColorSource::kRgb8});
}

TEST(LasRealScan, SorvilierSixteenBitColour) {
  CheckRealScan({"village_sorvilier_aerial/sorvilier_vol_total.las",
                 498868,
                 {589500.00, 231300.00, 722.56},
                 {590099.99, 231565.70, 789.90},
                 ColorSource::kRgb16});
}

// ---- synthetic files: what must read -----------------------------------------------------------

TEST(LasSynthetic, EveryPdrfDecodesPositionsAndColour) {
  for (int pdrf = 0; pdrf <= 10; ++pdrf) {
    SCOPED_TRACE("pdrf " + std::to_string(pdrf));
    SyntheticLas las = ThreePoints(pdrf, pdrf >= 6 ? 4 : 2);
    las.extra_bytes = 5;  // the stride must come from the header, not from the PDRF
    las.scale = {0.001, 0.01, 0.1};
    las.offset = {1000.5, -20, 3};
    const Scan s = ReadScan(WriteLas("pdrf" + std::to_string(pdrf) + ".las", las));
    ASSERT_EQ(s.cloud.size(), 3u);
    EXPECT_EQ(s.info.format,
              "las 1." + std::to_string(las.minor) + " pdrf " + std::to_string(pdrf));
    ExpectWorldNear(s, 0, 100 * 0.001 + 1000.5, -200 * 0.01 - 20, 300 * 0.1 + 3);
    ExpectWorldNear(s, 1, -123456 * 0.001 + 1000.5, 654321 * 0.01 - 20, 7 * 0.1 + 3);
    ExpectWorldNear(s, 2, 1000.5, 0.01 - 20, -0.2 + 3);
    if (kRgbOffset[pdrf] >= 0) {
      EXPECT_TRUE(s.info.has_color);
      EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);
      ExpectRgb(s, 0, 10, 20, 30);
      ExpectRgb(s, 1, 255, 0, 128);
      ExpectRgb(s, 2, 1, 2, 3);
    } else {
      // Intensities 100, 900, 500 map to grey over their [p1, p99] range: 0, 255, 128.
      EXPECT_FALSE(s.info.has_color);
      EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
      ExpectRgb(s, 0, 0, 0, 0);
      ExpectRgb(s, 1, 255, 255, 255);
      ExpectRgb(s, 2, 128, 128, 128);
    }
  }
}

// The committed LAS fuzz seeds (fuzz/seeds/make_las_seeds.py writes them) are valid files of
// three known points, so the fuzzer starts from inputs that reach the point decoding.
TEST(LasSynthetic, FuzzSeedsReadBackAsTheirThreePoints) {
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"las12_pdrf0.las", "las 1.2 pdrf 0"}, {"las12_pdrf1.las", "las 1.2 pdrf 1"},
      {"las12_pdrf2.las", "las 1.2 pdrf 2"}, {"las12_pdrf3.las", "las 1.2 pdrf 3"},
      {"las14_pdrf6.las", "las 1.4 pdrf 6"}, {"las14_pdrf7.las", "las 1.4 pdrf 7"},
      {"las14_pdrf8.las", "las 1.4 pdrf 8"}, {"las12_pdrf2_vlr_extra.las", "las 1.2 pdrf 2"}};
  for (const auto& [name, format] : seeds) {
    SCOPED_TRACE(name);
    const Scan s = ReadScan(SourcePath("fuzz/seeds/las/" + name));
    ASSERT_EQ(s.cloud.size(), 3u);
    EXPECT_EQ(s.info.format, format);
    ExpectWorldNear(s, 0, 100 * 0.01 + 1000, -200 * 0.01 + 2000, 300 * 0.01 + 10);
    ExpectWorldNear(s, 1, -123456 * 0.01 + 1000, 654321 * 0.01 + 2000, 7 * 0.01 + 10);
    ExpectWorldNear(s, 2, 0 + 1000, 1 * 0.01 + 2000, -2 * 0.01 + 10);
    if (format.ends_with("pdrf 2") || format.ends_with("pdrf 3") || format.ends_with("pdrf 7") ||
        format.ends_with("pdrf 8")) {
      EXPECT_TRUE(s.info.warnings.empty());
      ExpectRgb(s, 1, 255, 0, 128);
    } else {  // no colour: grey from the intensity, said once
      EXPECT_TRUE(HasWarning(s, "intensit"));
    }
  }
}

TEST(LasSynthetic, SixteenBitColourIsShiftedToEightBits) {
  SyntheticLas las = ThreePoints(2);
  las.rgb = {{0xFF00, 0x1234, 0x00FF}, {256, 255, 0}, {65535, 0, 0x8080}};
  const Scan s = ReadScan(WriteLas("rgb16.las", las));
  EXPECT_EQ(s.info.color_bits, 16);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb16);
  ExpectRgb(s, 0, 0xFF, 0x12, 0x00);
  ExpectRgb(s, 1, 1, 0, 0);
  ExpectRgb(s, 2, 255, 0, 0x80);
}

TEST(LasSynthetic, LargeCloudDecodesEveryPointInBothChunks) {
  // 300,000 points take the two-thread path; checking every one catches chunk-boundary errors.
  SyntheticLas las;
  las.pdrf = 3;
  las.offset = {500000, 4000000, 100};
  const int n = 300000;
  for (int i = 0; i < n; ++i) {
    las.xyz.push_back(
        {i - n / 2, static_cast<std::int32_t>(std::int64_t{i} * 7919 % 100003) - 50000, i % 5000});
    las.rgb.push_back({static_cast<std::uint16_t>((i % 256) << 8),
                       static_cast<std::uint16_t>((i % 251) << 8),
                       static_cast<std::uint16_t>((i % 13) << 8)});
  }
  const Scan s = ReadScan(WriteLas("large.las", las));
  ASSERT_EQ(s.cloud.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb16);
  // Origin policy: the first point (498500, 3999500.00, 100) rounded to multiples of 1024; z is
  // below 1024 in magnitude, so its origin stays 0.
  EXPECT_EQ(s.cloud.origin, Eigen::Vector3d(487 * 1024.0, 3906 * 1024.0, 0.0));
  std::size_t bad = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d w = s.cloud.WorldPosition(i);
    const Eigen::Vector3d e(las.xyz[i][0] * 0.01 + 500000, las.xyz[i][1] * 0.01 + 4000000,
                            las.xyz[i][2] * 0.01 + 100);
    for (int a = 0; a < 3; ++a)
      bad += std::abs(w[a] - e[a]) > FloatTolerance(e[a], s.cloud.origin[a]);
    const Point& p = s.cloud.points[i];
    bad += p.r != i % 256 || p.g != i % 251 || p.b != i % 13 || p.spacing_code != 0;
  }
  EXPECT_EQ(bad, 0u);
}

TEST(LasSynthetic, Uses64BitCountWhenLegacyIsZero) {
  SyntheticLas las = ThreePoints(7, 4);
  las.legacy_count = 0;  // what the 1.4 spec asks for with PDRF 6-10
  const Scan s = ReadScan(WriteLas("count64.las", las));
  EXPECT_EQ(s.cloud.size(), 3u);
  EXPECT_EQ(s.info.declared_points, 3u);
  EXPECT_TRUE(s.info.warnings.empty());
}

TEST(LasSynthetic, LegacyCountUsedWhen64BitCountIsZero) {
  SyntheticLas las = ThreePoints(3, 4);
  las.point_count = 0;   // 64-bit count 0 ...
  las.legacy_count = 3;  // ... but the legacy count set, as some 1.4 writers do
  const Scan s = ReadScan(WriteLas("legacy.las", las));
  EXPECT_EQ(s.cloud.size(), 3u);
}

TEST(LasSynthetic, DisagreeingCountsWarnOrFailWhenStrict) {
  SyntheticLas las = ThreePoints(3, 4);
  las.legacy_count = 2;  // the 64-bit count (3) wins
  const std::string path = WriteLas("disagree.las", las);
  const Scan s = ReadScan(path);
  EXPECT_EQ(s.cloud.size(), 3u);
  EXPECT_TRUE(HasWarning(s, "legacy 2, 64-bit 3"));
  ReadOptions strict;
  strict.strict = true;
  EXPECT_NE(ReadError(path, strict).find("legacy 2, 64-bit 3"), std::string::npos);
}

TEST(LasSynthetic, ExtendedVlrsAfterPointsAreNotPoints) {
  SyntheticLas las = ThreePoints(6, 4);
  las.evlr = std::string(1000, '\x55');  // room for many more 30-byte "records"
  const Scan s = ReadScan(WriteLas("evlr.las", las));
  EXPECT_EQ(s.cloud.size(), 3u);
  EXPECT_TRUE(s.info.warnings.size() == 1 && HasWarning(s, "intensity used as grey"));
  // Declaring a 4th point that would overlap the EVLR is an error, although the bytes exist.
  las.point_count = 4;
  EXPECT_EQ(
      ReadError(WriteLas("evlr4.las", las)),
      "LAS header declares 4 points, the file holds 3 (before the extended VLRs at byte 465)");
}

TEST(LasSynthetic, TrailingBytesAfterThePointsAreFine) {
  SyntheticLas las = ThreePoints(3);
  las.trailing = std::string(33, '\x01');  // less than one record, then more than one
  EXPECT_EQ(ReadScan(WriteLas("trail1.las", las)).cloud.size(), 3u);
  las.trailing = std::string(100, '\x01');
  EXPECT_EQ(ReadScan(WriteLas("trail2.las", las)).cloud.size(), 3u);
}

TEST(LasSynthetic, VlrsIncludingZeroLengthAreSkipped) {
  SyntheticLas las = ThreePoints(3);
  las.vlr_payloads = {"", std::string(300, 'v'), ""};
  const Scan s = ReadScan(WriteLas("vlrs.las", las));
  ASSERT_EQ(s.cloud.size(), 3u);
  EXPECT_TRUE(s.info.warnings.empty());
  ExpectRgb(s, 1, 255, 0, 128);
}

TEST(LasSynthetic, VlrCountOverrunWarnsWithCounts) {
  SyntheticLas las = ThreePoints(3);
  las.vlr_payloads = {std::string(20, 'v')};
  las.vlr_count = 5;
  const Scan s = ReadScan(WriteLas("vlr5.las", las));
  EXPECT_EQ(s.cloud.size(), 3u);
  EXPECT_TRUE(HasWarning(s, "header declares 5 VLRs, 1 present"));
}

TEST(LasSynthetic, HugeVlrCountIsBoundedByThePointOffset) {
  SyntheticLas las = ThreePoints(3);
  las.vlr_count = 0xFFFFFFFFu;  // must neither loop 4 billion times nor allocate
  const Scan s = ReadScan(WriteLas("vlrmax.las", las));
  EXPECT_EQ(s.cloud.size(), 3u);
  EXPECT_TRUE(HasWarning(s, "header declares 4294967295 VLRs, 0 present"));
}

TEST(LasSynthetic, PointOffsetBeyondVlrsIsHonoured) {
  SyntheticLas las = ThreePoints(3);
  las.offset_to_points = 227 + 7;  // 7 pad bytes, as LAS 1.0 (0xCCDD) and some writers leave
  const Scan s = ReadScan(WriteLas("pad.las", las));
  ASSERT_EQ(s.cloud.size(), 3u);
  ExpectWorldNear(s, 1, -1234.56, 6543.21, 0.07);
}

// ---- synthetic files: what must be rejected ---------------------------------------------------

TEST(LasReject, TruncatedBody) {
  SyntheticLas las = ThreePoints(3);
  las.xyz.resize(10, {1, 2, 3});
  std::string bytes = BuildLas(las);
  bytes.resize(bytes.size() - 10);  // 9 records and 24 bytes of the 10th
  EXPECT_EQ(ReadError(WriteTempFile("trunc.las", bytes)),
            "LAS header declares 10 points, the file holds 9");
}

TEST(LasReject, TrillionPointsBeforeAllocating) {
  // 10^12 points would be 16 TB of cloud: the size check must come first (a std::bad_alloc or
  // std::length_error would escape the InputError expectation).
  SyntheticLas las = ThreePoints(6, 4);
  las.point_count = 1000000000000ull;
  EXPECT_EQ(ReadError(WriteLas("trillion.las", las)),
            "LAS header declares 1000000000000 points, the file holds 3");
  // Also a 64-bit count that would overflow count * record_length.
  las.point_count = 0xFFFFFFFFFFFFFFFFull;
  EXPECT_NE(ReadError(WriteLas("max64.las", las)).find("18446744073709551615 points"),
            std::string::npos);
  // And the 32-bit legacy count of LAS 1.2.
  SyntheticLas legacy = ThreePoints(3);
  legacy.point_count = 4000000000u;
  EXPECT_EQ(ReadError(WriteLas("legacy4e9.las", legacy)),
            "LAS header declares 4000000000 points, the file holds 3");
}

TEST(LasReject, LazCompressionFlagWithoutLaszipVlr) {
  for (const int flag : {0x80, 0x40}) {  // LASzip sets bit 7; early versions bit 6
    SyntheticLas las = ThreePoints(3);
    las.pdrf_byte = static_cast<std::uint8_t>(3 | flag);
    EXPECT_NE(ReadError(WriteLas("scan.laz", las)).find("LAZ file without a LASzip VLR"),
              std::string::npos)
        << flag;
  }
  // Same with a .las extension: the flag, not the name, decides.
  SyntheticLas las = ThreePoints(3);
  las.pdrf_byte = 0x83;
  EXPECT_NE(ReadError(WriteLas("renamed.las", las)).find("LAZ"), std::string::npos);
}

TEST(LasReject, BadSignature) {
  SyntheticLas las = ThreePoints(3);
  las.signature = "LASG";
  EXPECT_EQ(ReadError(WriteLas("sig.las", las)), "not a LAS file (no LASF signature)");
}

TEST(LasReject, FileSmallerThanHeader) {
  EXPECT_EQ(ReadError(WriteTempFile("tiny.las", "LASF" + std::string(96, '\0'))),
            "truncated LAS header: the file has 100 bytes, a LAS header needs at least 227");
  EXPECT_EQ(ReadError(WriteTempFile("las2.las", "LA")), "not a LAS file (no LASF signature)");
  // A 1.4 header cut after its 227 legacy bytes.
  SyntheticLas las = ThreePoints(6, 4);
  EXPECT_NE(ReadError(WriteTempFile("cut14.las", BuildLas(las).substr(0, 300))).find("truncated"),
            std::string::npos);
}

TEST(LasReject, MalformedHeaderFields) {
  auto error_for = [](const std::string& name, auto&& modify) {
    SyntheticLas las = ThreePoints(3);
    modify(las);
    return ReadError(WriteLas(name, las));
  };
  EXPECT_EQ(error_for("v2.las", [](SyntheticLas& l) { l.major = 2; }),
            "unsupported LAS version 2.2 (only 1.x exists)");
  EXPECT_EQ(error_for("hs.las", [](SyntheticLas& l) { l.header_size = 200; }),
            "malformed LAS header: header size 200 is below the minimum 227");
  EXPECT_EQ(error_for("off.las", [](SyntheticLas& l) { l.offset_to_points = 100; }),
            "malformed LAS header: point data offset 100 lies inside the 227-byte header");
  EXPECT_EQ(error_for("rl.las", [](SyntheticLas& l) { l.record_length = 28; }),
            "malformed LAS header: point record length 28 is shorter than the 34 bytes of point "
            "data record format 3");
  EXPECT_EQ(error_for("pdrf11.las", [](SyntheticLas& l) { l.pdrf_byte = 11; }),
            "unsupported LAS point data record format 11 (0-10 exist)");
  EXPECT_EQ(error_for("scale0.las", [](SyntheticLas& l) { l.scale[1] = 0; }),
            "malformed LAS header: y scale factor is 0");
  EXPECT_EQ(error_for("scalenan.las", [](SyntheticLas& l) { l.scale[2] = std::nan(""); }),
            "malformed LAS header: z scale factor is nan");
  EXPECT_EQ(
      error_for("scaleinf.las",
                [](SyntheticLas& l) { l.scale[0] = std::numeric_limits<double>::infinity(); }),
      "malformed LAS header: x scale factor is inf");
  EXPECT_NE(error_for("scalebig.las", [](SyntheticLas& l) { l.scale[0] = 1e300; }).find("beyond"),
            std::string::npos);
  EXPECT_EQ(error_for("offnan.las", [](SyntheticLas& l) { l.offset[0] = std::nan(""); }),
            "malformed LAS header: x offset is nan");
  EXPECT_EQ(error_for("hs14.las",
                      [](SyntheticLas& l) {
                        l.minor = 4;
                        l.header_size = 227;
                      }),
            "malformed LAS 1.4 header: header size 227, at least 375 expected");
  std::string beyond = BuildLas(ThreePoints(3));
  Put<std::uint32_t>(&beyond, 96, 100000);  // the point offset past the end of the file
  EXPECT_EQ(ReadError(WriteTempFile("offbig.las", beyond)),
            "truncated LAS file: point data offset 100000 is beyond the file's 329 bytes");
}

TEST(LasReject, NoPoints) {
  SyntheticLas las = ThreePoints(3);
  las.xyz.clear();
  EXPECT_EQ(ReadError(WriteLas("empty.las", las)), "no points");
}

}  // namespace
}  // namespace autotour::io
