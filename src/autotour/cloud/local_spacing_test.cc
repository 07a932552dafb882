#include "autotour/cloud/local_spacing.h"

#include <gtest/gtest.h>

#include "tests/test_utils.h"

namespace autotour {
namespace {

TEST(SpacingCode, RoundTripsWithinHalfAStep) {
  for (double s : {1e-5, 0.001, 0.0085, 0.02, 0.3, 1.33, 250.0}) {
    const double back = DecodeSpacing(EncodeSpacing(s));
    EXPECT_NEAR(std::log2(back / s), 0.0, 1.0 / 16 + 1e-9) << s;
  }
  EXPECT_EQ(EncodeSpacing(0.0), 0);
  EXPECT_EQ(DecodeSpacing(0), 0.0);
}

TEST(AssignLocalSpacing, FollowsDensityAcrossRegions) {
  // Two planes: one sampled every 1 cm, one every 3 cm. Per-point spacing must track each.
  PointCloud c;
  for (int j = 0; j < 300; ++j)
    for (int i = 0; i < 300; ++i) c.points.push_back(Point{i * 0.01f, j * 0.01f, 0.f, 0, 0, 0, 0});
  for (int j = 0; j < 100; ++j)
    for (int i = 0; i < 100; ++i)
      c.points.push_back(Point{10.f + i * 0.03f, j * 0.03f, 0.f, 0, 0, 0, 0});
  AssignLocalSpacing(0.01, &c);
  // Median point is in the dense plane (90 % of the points): calibrated to 1 cm there.
  EXPECT_NEAR(DecodeSpacing(c.points[150 * 300 + 150].spacing_code), 0.01, 0.0015);
  EXPECT_NEAR(DecodeSpacing(c.points[90000 + 50 * 100 + 50].spacing_code), 0.03, 0.0045);
}

}  // namespace
}  // namespace autotour
