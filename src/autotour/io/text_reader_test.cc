#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>

#include "autotour/core/error.h"
#include "autotour/io/io_test_utils.h"
#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

using reader_testing::ExpectInputError;
using reader_testing::ExpectUtm17;
using reader_testing::HasWarning;
using reader_testing::kUtm17;
using testing::WriteTempFile;

// ---- Peer text files (PDAL)
// ----------------------------------------------------------------------

TEST(TextReader, PeerUtm17Csv) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/text/utm17_1.txt");
  const Scan s = ReadScan(path);
  ExpectUtm17(s);
  EXPECT_EQ(s.info.format, "text csv");
  EXPECT_EQ(s.info.declared_points, 0u);
  EXPECT_FALSE(s.info.has_color);
  EXPECT_EQ(s.info.color_source, ColorSource::kHeightRamp);
}

TEST(TextReader, PeerCrlfWithIntensityColumn) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/text/crlf_test.txt");
  const Scan s = ReadScan(path);
  ExpectUtm17(s);
  // "Intensity\r" is recognised: intensity 0..9 becomes grey 0..255, increasing.
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);
  EXPECT_EQ(s.cloud.points[0].r, 0);
  EXPECT_EQ(s.cloud.points[9].r, 255);
  for (int i = 1; i < 10; ++i) EXPECT_GT(s.cloud.points[i].g, s.cloud.points[i - 1].g);
  EXPECT_EQ(s.cloud.points[3].r, 85);  // 3 * 255 / 9
}

TEST(TextReader, PeerBadHeaderIsRejected) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/text/badheader.txt");
  ExpectInputError(path, "duplicate column X");
}

TEST(TextReader, PeerMissingHeaderReadsXyzIntensityWithWarning) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/text/missingheader.txt");
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(s.cloud.points[i].x, float(i + 1));
    EXPECT_EQ(s.cloud.points[i].z, float(i + 1));
  }
  EXPECT_TRUE(HasWarning(s, "no header line: columns taken as x y z intensity"));
  EXPECT_EQ(s.info.color_source, ColorSource::kIntensity);  // 25..45 as grey
  EXPECT_EQ(s.cloud.points[0].r, 0);
  EXPECT_EQ(s.cloud.points[4].r, 255);
  EXPECT_EQ(s.info.format, "text xyz");
}

TEST(TextReader, PeerProseIsRejected) {
  AT_SHARED_DATA_OR_SKIP(path, "peer_pdal/text/text.txt");
  ExpectInputError(path, "no numeric rows");
}

// ---- Synthetic files
// -----------------------------------------------------------------------------

TEST(TextReader, PtsWithCountLine) {
  const Scan s = ReadScan(WriteTempFile("scan.pts",
                                        "3\n"
                                        "1.5 2.5 3.5 -1200 255 0 10\n"
                                        "4 5 6 300 0 128 20\n"
                                        "7 8 9 0 1 2 3\n"));
  ASSERT_EQ(s.cloud.size(), 3u);
  EXPECT_EQ(s.info.format, "text pts");
  EXPECT_EQ(s.info.declared_points, 3u);
  EXPECT_TRUE(s.info.warnings.empty());  // PTS order is the convention: nothing to warn about
  EXPECT_EQ(s.cloud.points[0].x, 1.5f);
  EXPECT_EQ(s.cloud.points[0].z, 3.5f);
  EXPECT_EQ(s.cloud.points[0].r, 255);
  EXPECT_EQ(s.cloud.points[0].b, 10);
  EXPECT_EQ(s.cloud.points[1].g, 128);
  EXPECT_EQ(s.cloud.points[2].b, 3);
  EXPECT_TRUE(s.info.has_color);
  EXPECT_EQ(s.info.color_bits, 8);
  EXPECT_EQ(s.info.color_source, ColorSource::kRgb8);
}

TEST(TextReader, PtsCountMismatchWarnsAndMultiScanCountsAdd) {
  const Scan s = ReadScan(WriteTempFile("a.pts", "5\n1 2 3 0 1 2 3\n4 5 6 0 4 5 6\n"));
  EXPECT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.declared_points, 5u);
  EXPECT_TRUE(HasWarning(s, "PTS count line declares 5 points, 2 rows present"));
  // Two scans, each with its own count line (also in a .txt file).
  const Scan t =
      ReadScan(WriteTempFile("b.txt", "1\n1 2 3 0 9 9 9\n2\n4 5 6 0 1 1 1\n7 8 9 0 2 2 2\n"));
  EXPECT_EQ(t.cloud.size(), 3u);
  EXPECT_EQ(t.info.declared_points, 3u);
  EXPECT_EQ(t.info.format, "text pts");
  EXPECT_TRUE(t.info.warnings.empty());
}

TEST(TextReader, TabCommaSpaceAndCrlfSeparators) {
  const std::string expected_rows[] = {
      "1\t2\t3\t10\t20\t30\n4\t5\t6\t40\t50\t60\n",
      "1,2,3,10,20,30\r\n4,5,6,40,50,60\r\n",
      "1, 2, 3, 10, 20, 30\n4 ,5 , 6,40,50,60\n",
      "  1  2 3 10 20 30  \r\n\r\n# comment\n// another\n4 5 6 40 50 60",
  };
  int k = 0;
  for (const std::string& rows : expected_rows) {
    SCOPED_TRACE(k);
    // Built with += : GCC 12 gives a false -Wrestrict on "f" + std::to_string(k) + ".xyz".
    std::string name = "f";
    name += std::to_string(k++);
    name += ".xyz";
    const Scan s = ReadScan(WriteTempFile(name, rows));
    ASSERT_EQ(s.cloud.size(), 2u);
    EXPECT_EQ(s.cloud.points[0].x, 1.f);
    EXPECT_EQ(s.cloud.points[1].z, 6.f);
    EXPECT_EQ(s.cloud.points[0].r, 10);
    EXPECT_EQ(s.cloud.points[1].b, 60);
    EXPECT_TRUE(s.info.warnings.empty());
  }
}

TEST(TextReader, FormatNames) {
  EXPECT_EQ(ReadScan(WriteTempFile("a.xyz", "1 2 3\n")).info.format, "text xyz");
  EXPECT_EQ(ReadScan(WriteTempFile("b.xyz", "1 2 3 4 5 6\n")).info.format, "text xyzrgb");
  EXPECT_EQ(ReadScan(WriteTempFile("c.csv", "1 2 3\n")).info.format, "text csv");
  EXPECT_EQ(ReadScan(WriteTempFile("d.txt", "1,2,3\n")).info.format, "text csv");
  EXPECT_EQ(ReadScan(WriteTempFile("e.pts", "1 2 3 4\n")).info.format, "text pts");
}

TEST(TextReader, HeaderMapsColumnsByName) {
  const Scan s = ReadScan(WriteTempFile(
      "h.csv", "\xEF\xBB\xBF\"Red\",\"Green\",\"Blue\",time,Z,Y,X\r\n1,2,3,99.5,30,20,10\r\n"));
  ASSERT_EQ(s.cloud.size(), 1u);
  EXPECT_EQ(s.cloud.points[0].x, 10.f);
  EXPECT_EQ(s.cloud.points[0].y, 20.f);
  EXPECT_EQ(s.cloud.points[0].z, 30.f);
  EXPECT_EQ(s.cloud.points[0].r, 1);
  EXPECT_EQ(s.cloud.points[0].b, 3);
  // CloudCompare's "//X,Y,Z,..." comment header is used when it fits the rows.
  const Scan c = ReadScan(WriteTempFile("cc.txt", "//B,G,R,X,Y,Z\n7,8,9,1,2,3\n"));
  ASSERT_EQ(c.cloud.size(), 1u);
  EXPECT_EQ(c.cloud.points[0].x, 1.f);
  EXPECT_EQ(c.cloud.points[0].r, 9);
  EXPECT_EQ(c.cloud.points[0].b, 7);
  EXPECT_TRUE(c.info.warnings.empty());
}

TEST(TextReader, HeaderErrors) {
  ExpectInputError(WriteTempFile("a.txt", "x y intensity\n1 2 3\n"), "no Z column");
  ExpectInputError(WriteTempFile("b.txt", "x y z red green\n1 2 3 4 5\n"), "colour is incomplete");
  ExpectInputError(WriteTempFile("c.txt", "x y z\n1 2 3 4\n"), "names 3 columns, line 2 has 4");
  ExpectInputError(WriteTempFile("d.txt", "x y z\nfoo bar baz\n1 2 3\n"),
                   "line 2: not a number 'foo'");
}

TEST(TextReader, RowErrorsNameTheLine) {
  ExpectInputError(WriteTempFile("a.xyz", "1 2 3\n4 5 6\n7 8\n"),
                   "line 3: 2 columns, 3 expected (as in line 1)");
  ExpectInputError(WriteTempFile("b.xyz", "1 2 3\n4 five 6\n"), "line 2: not a number 'five'");
  ExpectInputError(WriteTempFile("c.csv", "1,2,3\n4,,6\n"), "line 2: empty field");
  ExpectInputError(WriteTempFile("d.xyz", "1 2\n3 4\n"), "line 1: 2 columns, at least 3");
  ExpectInputError(WriteTempFile("e.xyz", "# only a comment\n\n"), "no numeric rows");
  std::string wide;
  for (int i = 0; i < 5000; ++i) wide += "1 ";
  ExpectInputError(WriteTempFile("f.xyz", wide + "\n"), "line 1: more than 1024 columns");
}

TEST(TextReader, NanRowRejectedByDefaultDroppedOnRequest) {
  const std::string path = WriteTempFile("n.xyz", "1 2 3\nnan 0 0\n4 5 6\n");
  ExpectInputError(path, "point 1 has a non-finite coordinate (nan)");
  const Scan s = ReadScan(path, ReadOptions{.drop_invalid = true});
  ASSERT_EQ(s.cloud.size(), 2u);
  EXPECT_EQ(s.info.dropped, 1u);
  EXPECT_EQ(s.cloud.points[1].x, 4.f);
}

TEST(TextReader, ColourScales) {
  // 16-bit values (max > 255) are shifted by 8.
  const Scan a = ReadScan(WriteTempFile("a.xyz", "0 0 0 65535 256 0\n1 1 1 512 0 0\n"));
  EXPECT_EQ(a.cloud.points[0].r, 255);
  EXPECT_EQ(a.cloud.points[0].g, 1);
  EXPECT_EQ(a.cloud.points[1].r, 2);
  EXPECT_EQ(a.info.color_bits, 16);
  EXPECT_EQ(a.info.color_source, ColorSource::kRgb16);
  // Floats in [0, 1] are scaled by 255.
  const Scan b = ReadScan(WriteTempFile("b.xyz", "0 0 0 1.0 0.5 0\n1 1 1 0.2 0 0.1\n"));
  EXPECT_EQ(b.cloud.points[0].r, 255);
  EXPECT_EQ(b.cloud.points[0].g, 128);
  EXPECT_EQ(b.cloud.points[1].r, 51);
  EXPECT_EQ(b.info.color_source, ColorSource::kRgbFloat);
  // Six columns with negative values are normals, not colour.
  const Scan c = ReadScan(WriteTempFile("c.xyz", "0 0 0 0 0 1\n1 1 1 -0.5 0.5 0.7\n"));
  EXPECT_FALSE(c.info.has_color);
  EXPECT_TRUE(HasWarning(c, "columns 4-6 hold negative values"));
  EXPECT_EQ(c.info.color_source, ColorSource::kHeightRamp);
}

TEST(TextReader, ManyRowsAreFast) {
  // 200k rows of x y z r g b (~6 MB): parsing in place should take well under a second.
  std::string text;
  text.reserve(200000 * 40);
  char row[96];
  for (int i = 0; i < 200000; ++i) {
    const int n = std::snprintf(row, sizeof(row), "%.3f %.3f %.3f %d %d %d\n", i * 0.001,
                                -i * 0.002, 1.5 + i % 7, i % 256, (i / 3) % 256, 7);
    text.append(row, n);
  }
  const std::string path = WriteTempFile("big.xyz", text);
  const Scan s = ReadScan(path);
  ASSERT_EQ(s.cloud.size(), 200000u);
  EXPECT_EQ(s.cloud.points[199999].r, 199999 % 256);
  EXPECT_NEAR(s.cloud.WorldPosition(123456).y(), -246.912, 1e-4);
}

}  // namespace
}  // namespace autotour::io
