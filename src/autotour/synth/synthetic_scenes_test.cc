#include <set>
#include <cstring>
#include "autotour/synth/synthetic_scenes.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace autotour::synth
