#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/io_test_utils.h"
#include "autotour/io/lzf.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using reader_testing::ExpectInputError;
using reader_testing::ExpectUtm17;
using reader_testing::kUtm17;
using testing::WriteTempFile;

template <typename T>
std::string Bytes(T v) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}

float PackedRgb(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  const std::uint32_t bits = (std::uint32_t{r} << 16) | (std::uint32_t{g} << 8) | b;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// LZF stream of literal runs only (at most 32 bytes each): valid input for any data.
std::string LzfLiterals(const std::string& data) {
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, data.size() - i);
    out += static_cast<char>(n - 1);
    out += data.substr(i, n);
  }
  return out;
}

std::string PcdHeader(const std::string& fields, const std::string& size, const std::string& type,
                      std::uint64_t points, const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         size + "\nTYPE " + type + "\nCOUNT" +
         [&] {
           std::string c;
           for (char ch : size) {
             if (ch != ' ') c += " 1";
           }
           return c;
         }() +
         "\nWIDTH " + std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(points) + "\nDATA " + data + "\n";
}

// ---- LZF ---------------------------------------------------------------------------------------

std::vector<std::uint8_t> Stream(std::initializer_list<int> bytes) {
  std::vector<std::uint8_t> v;
  for (int b : bytes) v.push_back(static_cast<std::uint8_t>(b));
  return v;
}

bool Decompress(const std::vector<std::uint8_t>& in, std::size_t out_size, std::string* out) {
  // Guard bytes after the output catch any write past out_size.
  std::vector<std::uint8_t> buf(out_size + 16, 0xA5);
  const bool ok = LzfDecompress(in.data(), in.size(), buf.data(), out_size);
  for (std::size_t i = out_size; i < buf.size(); ++i) EXPECT_EQ(buf[i], 0xA5) << "wrote past end";
  out->assign(buf.begin(), buf.begin() + out_size);
  return ok;
}

TEST(Lzf, LiteralsAndBackReferences) {
  // "abc" literal, then a back-reference of 4 + 2 = 6 at distance 3 (overlapping: it re-reads what
  // it writes), then literal "XY", then 1 + 2 = 3 bytes at distance 4 (not overlapping: "bcX").
  const auto in = Stream({2, 'a', 'b', 'c', (4 << 5) | 0, 2, 1, 'X', 'Y', (1 << 5) | 0, 3});
  std::string out;
  ASSERT_TRUE(Decompress(in, 14, &out));
  EXPECT_EQ(out, "abcabcabcXYbcX");
}

TEST(Lzf, RunLengthAndExtraLengthByte) {
  // One literal 'z', then length code 7 with extra byte 91: 7 + 91 + 2 = 100 bytes at distance 1.
  const auto in = Stream({0, 'z', (7 << 5) | 0, 91, 0});
  std::string out;
  ASSERT_TRUE(Decompress(in, 101, &out));
  EXPECT_EQ(out, std::string(101, 'z'));
  // Longest reference: 7 + 255 + 2 = 264.
  std::string big;
  ASSERT_TRUE(Decompress(Stream({0, 'q', 0xE0, 255, 0}), 265, &big));
  EXPECT_EQ(big, std::string(265, 'q'));
}

TEST(Lzf, DistanceWithHighBits) {
  // 300 literal bytes, then 8 bytes from distance 300 (distance - 1 = 299 = 0x12B: high bits 1).
  std::string data;
  for (int i = 0; i < 300; ++i) data += static_cast<char>('A' + i % 26);
  std::vector<std::uint8_t> in;
  for (char c : LzfLiterals(data)) in.push_back(static_cast<std::uint8_t>(c));
  in.push_back((6 << 5) | 0x01);
  in.push_back(0x2B);
  std::string out;
  ASSERT_TRUE(Decompress(in, 308, &out));
  EXPECT_EQ(out, data + data.substr(0, 8));
}

TEST(Lzf, CorruptStreamsReturnFalse) {
  std::string out;
  // Reference before the start: 2 bytes written, distance 3.
  EXPECT_FALSE(Decompress(Stream({1, 'a', 'b', (1 << 5) | 0, 2}), 5, &out));
  // Reference on an empty output.
  EXPECT_FALSE(Decompress(Stream({(1 << 5) | 0, 0}), 3, &out));
  // Output overrun: the stream makes 9 bytes, the buffer holds 8.
  EXPECT_FALSE(Decompress(Stream({2, 'a', 'b', 'c', (4 << 5) | 0, 2}), 8, &out));
  // Literal overrun of the output and of the input.
  EXPECT_FALSE(Decompress(Stream({3, 'a', 'b', 'c', 'd'}), 2, &out));
  EXPECT_FALSE(Decompress(Stream({5, 'a', 'b'}), 6, &out));
  // Truncated back-reference (no distance byte) and truncated extra-length byte.
  EXPECT_FALSE(Decompress(Stream({0, 'a', (1 << 5)}), 4, &out));
  EXPECT_FALSE(Decompress(Stream({0, 'a', (7 << 5)}), 20, &out));
  // Valid stream, but shorter than the expected size.
  EXPECT_FALSE(Decompress(Stream({1, 'a', 'b'}), 3, &out));
  // The empty stream is exactly zero bytes.
  EXPECT_TRUE(Decompress(Stream({}), 0, &out));
}

TEST(Lzf, RandomInputNeverWritesOutside) {
  // Garbage must fail cleanly (the guard bytes in Decompress check the writes).
  std::uniform_int_distribution<int> byte(0, 255);
  auto& rng = testing::TestRng();
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<std::uint8_t> in(1 + trial % 64);
    for (auto& b : in) b = static_cast<std::uint8_t>(byte(rng));
    std::string out;
    Decompress(in, trial % 300, &out);
  }
}

// ---- Peer PCD files (PDAL)
// -----------------------------------------------------------------------

TEST(PcdReader, PeerUtm17SpaceAndTabSeparated) {
  for (const char* name : {"peer_pdal/pcd/utm17_space.pcd", "peer_pdal/pcd/utm17_tab.pcd"}) {
    AT_SHARED_DATA_OR_SKIP(path, name);
    SCOPED_TRACE(name);
    const Scan s = ReadScan(path);
    ExpectUtm17(s);
    EXPECT_EQ(s.info.format, "pcd ascii");
    EXPECT_EQ(s.info.declared_points, 10u);
    EXPECT_EQ(s.info.points, 10u);
    EXPECT_EQ(s.info.dropped, 0u);
    EXPECT_FALSE(s.info.has_color);
    EXPECT_EQ(s.info.color_source, ColorSource::kHeightRamp);
  }
}

TEST(PcdReader, PeerCommaSeparatedIsRejected) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/pcd/utm17_comma.pcd");
  ExpectInputError(path, "row 1 (line 11): 1 field, 3 expected");
}

TEST(PcdReader, PeerMissingHeaderIsRejected) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/pcd/missingheader.pcd");
  ExpectInputError(path, "missing PCD header (VERSION/FIELDS/.../DATA)");
}

TEST(PcdReader, PeerAutzenBinaryDoublesAndU2Colour) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/pcd/autzen-utm.pcd");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 1065u);
  EXPECT_EQ(s.info.format, "pcd binary");
  EXPECT_EQ(s.info.declared_points, 1065u);
  const Eigen::Vector3d p0 = s.cloud.WorldPosition(0);
  EXPECT_NEAR(p0.x(), 494428.61, 3e-5);
  EXPECT_NEAR(p0.y(), 4877455.58, 3e-5);
  EXPECT_NEAR(p0.z(), 131.57, 3e-5);
  EXPECT_EQ(s.cloud.points[0].r, 68);
  EXPECT_EQ(s.cloud.points[0].g, 77);
  EXPECT_EQ(s.cloud.points[0].b, 88);
  EXPECT_TRUE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 16);                    // U2 fields
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);  // holding 8-bit values
  EXPECT_TRUE(s.info.warnings.empty());
}

// ---- office1.pcd: binary_compressed, organised, NaN returns
// --------------------------------------

TEST(PcdReader, Office1CompressedMatchesFinitePly) {
  AT_SHARED_DATA_OR_SKIP(pcd_path, "indoor_office_kinect/office1.pcd");
  AT_SHARED_DATA_OR_SKIP(ply_path, "indoor_office_kinect/office1_finite.ply");
  const Scan pcd = ReadScan(pcd_path);
  EXPECT_EQ(pcd.info.format, "pcd binary_compressed");
  EXPECT_EQ(pcd.info.declared_points, 307200u);
  EXPECT_EQ(pcd.info.points, 254456u);
  EXPECT_EQ(pcd.info.dropped, 52744u);
  EXPECT_TRUE(pcd.info.has_color);
  EXPECT_EQ(pcd.info.color_bits, 8);
  EXPECT_EQ(pcd.info.color_source, ColorSource::kRgb8);
  // NaN returns of an organised cloud are expected: no warning.
  EXPECT_TRUE(pcd.info.warnings.empty());

  const Scan ply = ReadScan(ply_path);
  ASSERT_EQ(pcd.cloud.size(), ply.cloud.size());
  EXPECT_EQ(pcd.cloud.origin, ply.cloud.origin);
  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < pcd.cloud.size(); ++i) {
    const Point& a = pcd.cloud.points[i];
    const Point& b = ply.cloud.points[i];
    if (a.x != b.x || a.y != b.y || a.z != b.z || a.r != b.r || a.g != b.g || a.b != b.b) {
      if (mismatches++ < 5) ADD_FAILURE() << "point " << i << " differs";
    }
  }
  EXPECT_EQ(mismatches, 0u);
  const BoundingBox box = ComputeBoundingBox(pcd.cloud);
  EXPECT_NEAR(box.min.x(), -2.645, 1e-3);
  EXPECT_NEAR(box.max.z(), 5.364, 1e-3);
}

// ---- Synthetic files
// -----------------------------------------------------------------------------

TEST(PcdReader, BinaryPackedRgbAndNaNDropped) {
  std::string body;
  body += Bytes(1.0f) + Bytes(2.0f) + Bytes(3.0f) + Bytes(PackedRgb(255, 128, 7));
  body += Bytes(std::numeric_limits<float>::quiet_NaN()) + Bytes(0.0f) + Bytes(0.0f) +
          Bytes(PackedRgb(1, 2, 3));
  body += Bytes(-4.0f) + Bytes(5.5f) + Bytes(6.0f) + Bytes(PackedRgb(10, 20, 30));
  const Scan s = ReadScan(
      WriteTempFile("rgb.pcd", PcdHeader("x y z rgb", "4 4 4 4", "F F F F", 3, "binary") + body));
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.dropped, 1u);
  EXPECT_EQ(s.info.declared_points, 3u);
  EXPECT_EQ(s.cloud.points[0].x, 1.f);
  EXPECT_EQ(s.cloud.points[0].r, 255);
  EXPECT_EQ(s.cloud.points[0].g, 128);
  EXPECT_EQ(s.cloud.points[0].b, 7);
  EXPECT_EQ(s.cloud.points[1].y, 5.5f);
  EXPECT_EQ(s.cloud.points[1].b, 30);
  EXPECT_EQ(s.info.color_bits, 8);
}

TEST(PcdReader, BinaryRgbaU4AndUpperCaseDoubleFields) {
  std::string body = Bytes(10.0) + Bytes(std::uint32_t{0xFF112233}) + Bytes(20.0) + Bytes(30.0);
  const Scan s = ReadScan(
      WriteTempFile("rgba.pcd", PcdHeader("X rgba Y Z", "8 4 8 8", "F U F F", 1, "binary") + body));
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.cloud.points[0].x, 10.f);
  EXPECT_EQ(s.cloud.points[0].z, 30.f);
  EXPECT_EQ(s.cloud.points[0].r, 0x11);
  EXPECT_EQ(s.cloud.points[0].g, 0x22);
  EXPECT_EQ(s.cloud.points[0].b, 0x33);
}

TEST(PcdReader, Binary16BitSeparateChannelsAreShifted) {
  std::string body;
  for (std::uint16_t v : {std::uint16_t{65535}, std::uint16_t{256}}) {
    body += Bytes(1.0f) + Bytes(2.0f) + Bytes(3.0f) + Bytes(v) + Bytes(std::uint16_t{0}) +
            Bytes(std::uint16_t{512});
  }
  const Scan s = ReadScan(WriteTempFile(
      "rgb16.pcd",
      PcdHeader("x y z red green blue", "4 4 4 2 2 2", "F F F U U U", 2, "binary") + body));
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.cloud.points[0].r, 255);
  EXPECT_EQ(s.cloud.points[1].r, 1);
  EXPECT_EQ(s.cloud.points[1].b, 2);
  EXPECT_EQ(s.info.color_bits, 16);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb16);
}

TEST(PcdReader, IntensityBecomesGreyWithoutColour) {
  std::string body;
  for (int i = 0; i < 3; ++i)
    body += Bytes(float(i)) + Bytes(0.f) + Bytes(0.f) + Bytes(float(i * 10));
  const Scan s = ReadScan(WriteTempFile(
      "i.pcd", PcdHeader("x y z intensity", "4 4 4 4", "F F F F", 3, "binary") + body));
  ASSERT_EQ(s.cloud.size(), 3u);
  EXPECT_FALSE(s.info.has_color);
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
  EXPECT_EQ(s.cloud.points[0].r, 0);
  EXPECT_EQ(s.cloud.points[2].r, 255);
}

TEST(PcdReader, AsciiPackedRgbAsIntegerOrFloatText) {
  // PCL writes a packed rgb as the uint32 of its bits; old writers printed the float itself.
  char float_text[64];
  std::snprintf(float_text, sizeof(float_text), "%.9g", PackedRgb(9, 8, 7));
  const std::string text = PcdHeader("x y z rgb", "4 4 4 4", "F F F F", 3, "ascii") + "1 2 3 " +
                           std::to_string(0x00FF8040) + "\n" +
                           "nan nan nan 0\n"
                           "4 5 6 " +
                           float_text + "\n";
  const Scan s = ReadScan(WriteTempFile("a.pcd", text));
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.dropped, 1u);
  EXPECT_EQ(s.cloud.points[0].r, 0xFF);
  EXPECT_EQ(s.cloud.points[0].g, 0x80);
  EXPECT_EQ(s.cloud.points[0].b, 0x40);
  EXPECT_EQ(s.cloud.points[1].r, 9);
  EXPECT_EQ(s.cloud.points[1].g, 8);
  EXPECT_EQ(s.cloud.points[1].b, 7);
  EXPECT_EQ(s.info.format, "pcd ascii");
}

TEST(PcdReader, AsciiErrorsNameTheRow) {
  const std::string header = PcdHeader("x y z", "4 4 4", "F F F", 3, "ascii");
  ExpectInputError(WriteTempFile("short.pcd", header + "1 2 3\n4 5 6\n7 8\n"),
                   "row 3 (line 14): 2 fields, 3 expected");
  ExpectInputError(WriteTempFile("nan.pcd", header + "1 2 3\n4 x 6\n7 8 9\n"),
                   "row 2 (line 13): not a number 'x'");
  ExpectInputError(WriteTempFile("few.pcd", header + "1.0000 2.0000 3.0000\n"),
                   "3 points declared, 1 rows present");
}

TEST(PcdReader, InfinityIsAnErrorUnlessDropInvalid) {
  const std::string path = WriteTempFile(
      "inf.pcd", PcdHeader("x y z", "4 4 4", "F F F", 2, "ascii") + "1 2 3\ninf 0 0\n");
  ExpectInputError(path, "non-finite");
  const Scan s = ReadScan(path, ReadOptions{.drop_invalid = true});
  EXPECT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.info.dropped, 1u);
}

TEST(PcdReader, TruncatedBinaryIsRejected) {
  std::string body;
  for (int i = 0; i < 5; ++i) body += Bytes(1.f) + Bytes(2.f) + Bytes(3.f);
  ExpectInputError(
      WriteTempFile("t.pcd", PcdHeader("x y z", "4 4 4", "F F F", 10, "binary") + body),
      "truncated PCD binary data: header declares 10 points of 12 bytes, the file holds 5");
}

TEST(PcdReader, HeaderLyingAboutPointsIsRejectedBeforeAllocation) {
  // 10^12 points would need 12 TB for the data and 16 TB for the cloud: this must fail on the
  // size check, never reach an allocation.
  const std::uint64_t n = 1'000'000'000'000ull;
  const std::string body = Bytes(1.f) + Bytes(2.f) + Bytes(3.f);
  ExpectInputError(WriteTempFile("b.pcd", PcdHeader("x y z", "4 4 4", "F F F", n, "binary") + body),
                   "truncated PCD binary data");
  ExpectInputError(
      WriteTempFile("a.pcd", PcdHeader("x y z", "4 4 4", "F F F", n, "ascii") + "1 2 3\n"),
      "more than the file's");
  // Compressed: the block's sizes cannot match 10^12 points of 12 bytes.
  const std::string block = Bytes(std::uint32_t{13}) + Bytes(std::uint32_t{12}) + LzfLiterals(body);
  ExpectInputError(
      WriteTempFile("c.pcd", PcdHeader("x y z", "4 4 4", "F F F", n, "binary_compressed") + block),
      "PCD binary_compressed block holds 12 bytes");
  // A huge COUNT makes a row wider than the file: refused before the row buffer is allocated.
  ExpectInputError(WriteTempFile("w.pcd",
                                 "FIELDS x y z h\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                 "COUNT 1 1 1 1000000\nWIDTH 1\nDATA ascii\n1 2 3 4\n"),
                   "a row of 1000003 values cannot fit");
  // Beyond 10^12 the count itself is refused.
  ExpectInputError(WriteTempFile("d.pcd", PcdHeader("x y z", "4 4 4", "F F F", 10 * n, "binary")),
                   "bad WIDTH value");
}

// Field-by-field (structure of arrays) data of 3 points x y z rgb, as binary_compressed stores it.
std::string CompressedBody3() {
  std::string soa;
  for (float x : {1.f, 2.f, 3.f}) soa += Bytes(x);
  for (float y : {-1.f, -2.f, -3.f}) soa += Bytes(y);
  for (float z : {0.5f, std::numeric_limits<float>::quiet_NaN(), 1.5f}) soa += Bytes(z);
  soa += Bytes(PackedRgb(1, 2, 3)) + Bytes(PackedRgb(4, 5, 6)) + Bytes(PackedRgb(7, 8, 9));
  return soa;
}

TEST(PcdReader, CompressedStructureOfArrays) {
  const std::string soa = CompressedBody3();
  const std::string lzf = LzfLiterals(soa);
  const std::string file = PcdHeader("x y z rgb", "4 4 4 4", "F F F F", 3, "binary_compressed") +
                           Bytes(static_cast<std::uint32_t>(lzf.size())) +
                           Bytes(static_cast<std::uint32_t>(soa.size())) + lzf;
  const Scan s = ReadScan(WriteTempFile("c.pcd", file));
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.dropped, 1u);
  EXPECT_EQ(s.info.format, "pcd binary_compressed");
  EXPECT_EQ(s.cloud.points[0].x, 1.f);
  EXPECT_EQ(s.cloud.points[0].y, -1.f);
  EXPECT_EQ(s.cloud.points[0].z, 0.5f);
  EXPECT_EQ(s.cloud.points[0].g, 2);
  EXPECT_EQ(s.cloud.points[1].x, 3.f);
  EXPECT_EQ(s.cloud.points[1].z, 1.5f);
  EXPECT_EQ(s.cloud.points[1].b, 9);
}

TEST(PcdReader, CorruptCompressedBlockIsRejected) {
  const std::string soa = CompressedBody3();
  const std::string header = PcdHeader("x y z rgb", "4 4 4 4", "F F F F", 3, "binary_compressed");
  auto file = [&](std::uint32_t csize, std::uint32_t usize, const std::string& lzf) {
    return header + Bytes(csize) + Bytes(usize) + lzf;
  };
  // A back-reference before the start of the output.
  std::string bad = LzfLiterals(soa);
  bad.insert(0, std::string{static_cast<char>(1 << 5), 0x10});
  ExpectInputError(WriteTempFile("a.pcd", file(bad.size(), soa.size(), bad)),
                   "corrupt PCD binary_compressed block (LZF decompression failed)");
  // Data missing at the end (the stream decodes fewer bytes than declared).
  const std::string shorter = LzfLiterals(soa.substr(0, 40));
  ExpectInputError(WriteTempFile("b.pcd", file(shorter.size(), soa.size(), shorter)),
                   "LZF decompression failed");
  // Compressed size beyond the file.
  const std::string good = LzfLiterals(soa);
  ExpectInputError(WriteTempFile("c.pcd", file(good.size() + 100, soa.size(), good)),
                   "truncated PCD binary_compressed data");
  // Uncompressed size other than POINTS * record size.
  ExpectInputError(WriteTempFile("d.pcd", file(good.size(), soa.size() + 4, good)), "need 48");
  // An absurd expansion ratio is refused before allocating.
  const std::string big_header =
      PcdHeader("x y z rgb", "4 4 4 4", "F F F F", 100'000'000, "binary_compressed");
  ExpectInputError(
      WriteTempFile("e.pcd", big_header + Bytes(std::uint32_t{10}) +
                                 Bytes(std::uint32_t{1'600'000'000}) + std::string(10, '\0')),
      "cannot hold");
  // No room for the two sizes.
  ExpectInputError(WriteTempFile("f.pcd", header + "abc"), "no block sizes");
}

TEST(PcdReader, InconsistentHeadersAreRejected) {
  ExpectInputError(WriteTempFile("a.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\n"
                                 "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                   "SIZE has 2 entries, FIELDS has 3");
  ExpectInputError(WriteTempFile("b.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 2\nTYPE F F F\n"
                                 "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                   "field 'z' has TYPE F with SIZE 2");
  ExpectInputError(WriteTempFile("c.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                 "WIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n1 2 3\n"),
                   "POINTS 3 but WIDTH * HEIGHT = 2 * 2 = 4");
  ExpectInputError(WriteTempFile("d.pcd",
                                 "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\n"
                                 "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n"),
                   "no x, y and z fields");
  ExpectInputError(WriteTempFile("e.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                 "WIDTH 1\nPOINTS 1\nDATA lzma\n"),
                   "unknown DATA encoding 'lzma'");
  ExpectInputError(WriteTempFile("f.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                 "WIDTH 1\nPOINTS 1\n"),
                   "no DATA line");
  ExpectInputError(WriteTempFile("g.pcd",
                                 "VERSION 0.7\nFIELDS x y z x\nSIZE 4 4 4 4\n"
                                 "TYPE F F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n"),
                   "'x' declared twice");
  ExpectInputError(WriteTempFile("h.pcd",
                                 "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                 "WIDTH 1\nPOINTS 1\nFOO 3\nDATA ascii\n1 2 3\n"),
                   "line 7: unknown keyword 'FOO'");
}

TEST(PcdReader, CountAndPaddingFieldsAreSkipped) {
  // A 2-value padding field "_" between y and z, and the default COUNT (no COUNT line).
  std::string body =
      Bytes(1.f) + Bytes(2.f) + Bytes(std::uint16_t{7}) + Bytes(std::uint16_t{8}) + Bytes(3.f);
  const Scan s = ReadScan(
      WriteTempFile("pad.pcd",
                    "VERSION .7\nFIELDS x y _ z\nSIZE 4 4 2 4\nTYPE F F U F\nCOUNT 1 1 2 1\n"
                    "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n" +
                        body));
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.cloud.points[0].z, 3.f);
  const Scan t = ReadScan(WriteTempFile(
      "nocount.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n1 2 3\n4 5 6\n"));
  ASSERT_EQ(t.cloud.size(), 2u);
  EXPECT_EQ(t.info.declared_points, 2u);
}

}  // namespace
}  // namespace autotour::io
