#include "autotour/synth/synthetic_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "tests/test_utils.h"

namespace autotour::synth {
namespace {

TEST(AddRectangle, CoversTheRectangleAtTheSpacing) {
  PointCloud c;
  AddRectangle({1, 2, 3}, Eigen::Vector3d::UnitX(), 2.0, Eigen::Vector3d::UnitZ(), 1.0, 0.05,
               Solid(Rgb(1, 0, 0)), 1, &c);
  EXPECT_EQ(c.size(), 40u * 20u);
  const BoundingBox b = ComputeBoundingBox(c);
  EXPECT_GE(b.min.x(), 1.0);
  EXPECT_LE(b.max.x(), 3.0);
  EXPECT_NEAR(b.min.y(), 2.0, 1e-6);
  EXPECT_NEAR(b.max.y(), 2.0, 1e-6);
  EXPECT_EQ(c.points[0].r, 255);
  EXPECT_EQ(c.points[0].g, 0);
}

TEST(MakeRoom, IsClosedDeterministicAndTextured) {
  RoomOptions o;
  const PointCloud a = MakeRoom(o), b = MakeRoom(o);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(Point)), 0);
  const BoundingBox box = ComputeBoundingBox(a);
  EXPECT_NEAR(box.min.z(), 0.0, 1e-6);
  EXPECT_NEAR(box.max.z(), o.height, 1e-6);
  EXPECT_NEAR(box.max.x(), o.length, 1e-6);
  EXPECT_NEAR(box.max.y(), o.width, 1e-6);
  // Enough distinct colours to be worth exploring (posters, books, floor).
  std::set<int> colours;
  for (const Point& p : a.points) colours.insert((p.r >> 3) << 10 | (p.g >> 3) << 5 | (p.b >> 3));
  EXPECT_GT(colours.size(), 400u);
}

// The stucco has the standard deviation asked, varies on the scale of 1/frequency (smooth from
// one centimetre to the next, not flat) and is deterministic for a seed.
TEST(NoiseTexture, HasTheDeviationAndScaleAsked) {
  const Texture tex = NoiseTexture(Rgb(0.5f, 0.5f, 0.5f), 0.1f, 4.0, 3);
  double sum = 0, sum2 = 0, step_change = 0;
  const int n = 500;  // 5 m x 5 m at 1 cm: 400 cells of the coarsest octave
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double y = tex(0.01 * i, 0.01 * j).x() - 0.5;
      sum += y;
      sum2 += y * y;
      if (i > 0)
        step_change += std::abs(y + 0.5 - tex(0.01 * (i - 1), 0.01 * j).x()) / (n * (n - 1.0));
    }
  }
  const double mean = sum / (n * n), stddev = std::sqrt(sum2 / (n * n) - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.02);
  EXPECT_NEAR(stddev, 0.1, 0.02);
  EXPECT_LT(step_change, 0.1 * stddev);   // smooth at 1 cm
  EXPECT_GT(step_change, 0.01 * stddev);  // but not flat
  EXPECT_EQ(tex(1.234, 0.567), NoiseTexture(Rgb(0.5f, 0.5f, 0.5f), 0.1f, 4.0, 3)(1.234, 0.567));
}

}  // namespace
}  // namespace autotour::synth
