#include "autotour/tour/report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <regex>

#include "autotour/io/image_io.h"
#include "autotour/tour/svg_plot.h"
#include "autotour/tour/tour_test_utils.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(Base64, MatchesRfc4648Vectors) {
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64(std::string("\xff\xfe\x00", 3)), "//4A");
}

TEST(EncodePng, RoundTripsThroughTheReader) {
  const render::Frame f = testing::SyntheticFrame(3, 33, 17);
  const std::string bytes = EncodePng(f.width, f.height, 3, f.rgb.data());
  const std::string path = autotour::testing::WriteTempFile("x.png", bytes);
  const io::PngImage png = io::ReadPng(path);
  EXPECT_EQ(png.width, 33);
  EXPECT_EQ(png.height, 17);
  EXPECT_EQ(png.pixels, f.rgb);
}

TEST(Thumbnail, DownscalesByAnIntegerFactor) {
  const render::Frame f = testing::SyntheticFrame(0, 700, 300);
  const Thumbnail t = MakeThumbnail(5, f, 320);
  EXPECT_EQ(t.step, 5);
  EXPECT_EQ(t.width, 233);  // factor 3
  EXPECT_EQ(t.height, 100);
  EXPECT_EQ(t.rgb.size(), 233u * 100 * 3);
  EXPECT_EQ(t.rgb[0], 255);  // the white background row
}

TEST(TopDownMap, DensePlacesAreDarker) {
  PointCloud cloud;
  cloud.origin = {1000, 2000, 0};
  for (int i = 0; i < 1000; ++i)
    cloud.points.push_back({0.0f, 0.0f, 0.001f * i, 1, 2, 3, 0});  // a pillar
  cloud.points.push_back({10.0f, 5.0f, 0.0f, 1, 2, 3, 0});
  const TopDownMap map = ComputeTopDownMap(cloud, CameraFrame{}, 100);
  EXPECT_EQ(map.width, 100);
  EXPECT_EQ(map.height, 50);
  EXPECT_NEAR(map.a_min, 1000.0, 1e-9);
  EXPECT_NEAR(map.b_min, 2000.0, 1e-9);
  const auto at = [&](int i, int j) {
    return map.grey[static_cast<std::size_t>(j) * map.width + i];
  };
  EXPECT_LT(at(0, map.height - 1), at(map.width - 1, 0));  // pillar (bottom-left) darker
  EXPECT_LT(at(map.width - 1, 0), 255);                    // the lone point is visible
  EXPECT_EQ(at(50, 25), 255);                              // nothing there: white
}

// The coverage tint: a column of voxels all seen is green, one never seen red, an empty cell
// transparent; rows run from the largest b down, as the density map's.
TEST(CoverageOverlay, SeenIsGreenUnseenRedNothingClear) {
  const std::vector<Eigen::Vector3d> seen = {{0, 0, 0}, {0, 0, 1}}, unseen = {{4, 2, 0}};
  const CoverageOverlay o = ComputeCoverageOverlay(seen, unseen, CameraFrame{}, 1.0);
  ASSERT_EQ(o.width, 5);
  ASSERT_EQ(o.height, 3);
  EXPECT_NEAR(o.a_min, -0.5, 1e-12);
  EXPECT_NEAR(o.b_max(), 2.5, 1e-12);
  const auto px = [&](int i, int j) {
    return &o.rgba[4 * (static_cast<std::size_t>(j) * o.width + i)];
  };
  const std::uint8_t* green = px(0, 2);  // (a, b) = (0, 0): bottom-left
  const std::uint8_t* red = px(4, 0);    // (4, 2): top-right
  EXPECT_GT(green[1], green[0]);
  EXPECT_GT(red[0], red[1]);
  EXPECT_GT(green[3], 0);
  EXPECT_GT(red[3], 0);
  EXPECT_EQ(px(2, 1)[3], 0);
}

TEST(NiceTicks, CoverTheRangeWithRoundSteps) {
  const std::vector<double> t = NiceTicks(0.13, 9.7, 5);
  ASSERT_GE(t.size(), 4u);
  EXPECT_DOUBLE_EQ(t.front(), 2.0);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 2.0);
  EXPECT_LE(t.back(), 9.7);
  EXPECT_EQ(NiceTicks(1, 1, 5).size(), 1u);
  EXPECT_EQ(FormatTick(2.5), "2.5");
  EXPECT_EQ(FormatTick(3.0), "3");
}

TEST(DecimateMinMax, KeepsEverySpike) {
  std::vector<double> x, y;
  for (int i = 0; i < 10000; ++i) {
    x.push_back(i);
    y.push_back(i == 4321 ? 100.0 : i == 777 ? -50.0 : 0.0);
  }
  std::vector<double> xs, ys;
  DecimateMinMax(x, y, 100, &xs, &ys);
  EXPECT_LE(xs.size(), 200u);
  EXPECT_DOUBLE_EQ(*std::max_element(ys.begin(), ys.end()), 100.0);
  EXPECT_DOUBLE_EQ(*std::min_element(ys.begin(), ys.end()), -50.0);
  EXPECT_TRUE(std::is_sorted(xs.begin(), xs.end()));
}

TEST(LinePlot, DrawsSeriesBandsAndReferenceLines) {
  PlotSpec p;
  p.title = "Entropy <bits>";
  p.series.push_back({{0, 1, 2, 3}, {1, 2, 1.5, 3}, "#123456", "E"});
  p.bands.push_back({1, 2, "#eeeeee"});
  p.lines.push_back({2.5, "#ff0000", "target"});
  const std::string svg = RenderLinePlot(p);
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("Entropy &lt;bits&gt;"));
  EXPECT_EQ(Count(svg, "class=\"series\""), 1);
  EXPECT_EQ(Count(svg, "class=\"band\""), 1);
  EXPECT_EQ(Count(svg, "class=\"ref\""), 1);
  // An empty plot says so instead of failing.
  EXPECT_THAT(RenderLinePlot(PlotSpec{}), HasSubstr("no data"));
}

TEST(Report, IsOneOfflineFileWithThePlots) {
  std::vector<control::StepRecord> records;
  for (int k = 0; k < 40; ++k) records.push_back(testing::SyntheticRecord(k));
  PointCloud cloud;
  for (int i = 0; i < 500; ++i)
    cloud.points.push_back({std::cos(0.1f * i) * 3, std::sin(0.1f * i) * 3, 1, 9, 9, 9, 0});
  const TopDownMap map = ComputeTopDownMap(cloud, CameraFrame{}, 64);
  ReportInput input;
  input.records = records;
  input.summary = {{"steps", 40},
                   {"planned_steps", 50},
                   {"termination", "steps"},
                   {"interrupted", false},
                   {"finished", true},
                   {"scene", {{"path", "a&b.ply"}}},
                   {"options", {{"controller", {{"flow", 3}}}}}};
  input.thumbnails = {MakeThumbnail(0, testing::SyntheticFrame(0)),
                      MakeThumbnail(39, testing::SyntheticFrame(39))};
  input.map = &map;
  const CoverageOverlay coverage =
      ComputeCoverageOverlay({{0, 0, 0}}, {{1, 1, 0}}, CameraFrame{}, 0.5);
  input.coverage = &coverage;
  input.flow_target = 3.0;
  const std::string html = RenderReportHtml(input);
  EXPECT_EQ(Count(html, "class=\"coverage\""), 1);
  EXPECT_THAT(html, HasSubstr("<!DOCTYPE html>"));
  for (const char* id :
       {"entropy-plot", "flow-plot", "smoothness-plot", "coverage-plot", "obstacles-plot",
        "obstacle-cost-plot", "step-plot", "topdown", "frames", "summary", "options"}) {
    EXPECT_THAT(html, HasSubstr(std::string("id=\"") + id + "\"")) << id;
  }
  // Phases: steps 8-15 and 24-31 are minimisation, shaded in each plot that has data (six: the
  // smoothness plot is empty here, the records' flow_cosine being undefined).
  EXPECT_EQ(Count(html, "class=\"band\""), 2 * 6);
  EXPECT_EQ(Count(html, "class=\"ref\""), 2);   // the flow target, the smoothness plot's 0
  EXPECT_GE(Count(html, "class=\"path\""), 5);  // max, min, max, min, max runs
  EXPECT_EQ(Count(html, "class=\"density\""), 1);
  EXPECT_EQ(Count(html, "src=\"data:image/png;base64,"),
            2);  // the thumbnails (the map images use href)
  EXPECT_THAT(html, HasSubstr("a&amp;b.ply"));
  EXPECT_THAT(html, HasSubstr("controller.flow"));
  // Offline: no scripts, no external resources (xmlns is a name, not a fetch).
  EXPECT_THAT(html, Not(HasSubstr("<script")));
  EXPECT_THAT(html, Not(HasSubstr("<link")));
  EXPECT_FALSE(std::regex_search(html, std::regex("(src|href)=\"(https?:)?//")));
  EXPECT_FALSE(std::regex_search(html, std::regex("url\\(")));
}

TEST(Report, EmptyTourStillRenders) {
  ReportInput input;
  const std::string html = RenderReportHtml(input);
  EXPECT_THAT(html, HasSubstr("no data"));
  EXPECT_THAT(html, HasSubstr("No frames recorded"));
}

}  // namespace
}  // namespace autotour::tour
