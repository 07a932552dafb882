#include "autotour/cloud/spacing.h"

#include <gtest/gtest.h>

#include "tests/test_utils.h"

namespace autotour {
namespace {

PointCloud Grid(int nx, int ny, float step) {
  PointCloud c;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) c.points.push_back(Point{i * step, j * step, 0.f, 0, 0, 0, 0});
  return c;
}

TEST(EstimateSpacing, RegularGridGivesItsStep) {
  const SpacingEstimate e = EstimateSpacing(Grid(300, 200, 0.01f));
  EXPECT_NEAR(e.median, 0.01, 1e-6);
  EXPECT_NEAR(e.p90, 0.01, 1e-6);
  EXPECT_EQ(e.queries, 2000);
}

TEST(EstimateSpacing, RandomPlaneMatchesTheory) {
  // Poisson points of density rho on a plane: mean NN distance 1/(2 sqrt(rho)), median
  // sqrt(ln 2 / (pi rho)).
  PointCloud c;
  std::uniform_real_distribution<float> u(0.f, 10.f);
  auto& rng = testing::TestRng();
  const int n = 400000;
  for (int i = 0; i < n; ++i) c.points.push_back(Point{u(rng), u(rng), 5.f, 0, 0, 0, 0});
  const double rho = n / 100.0;
  const SpacingEstimate e = EstimateSpacing(c);
  EXPECT_NEAR(e.median, std::sqrt(std::log(2.0) / (M_PI * rho)), 0.05 * e.median);
}

TEST(EstimateSpacing, DegenerateClouds) {
  EXPECT_EQ(EstimateSpacing(PointCloud{}).median, 0.0);
  PointCloud same;
  for (int i = 0; i < 10; ++i) same.points.push_back(Point{1, 2, 3, 0, 0, 0, 0});
  EXPECT_EQ(EstimateSpacing(same).median, 0.0);
  PointCloud two;
  two.points.push_back(Point{0, 0, 0, 0, 0, 0, 0});
  two.points.push_back(Point{3, 4, 0, 0, 0, 0, 0});
  EXPECT_NEAR(EstimateSpacing(two).median, 5.0, 1e-6);
}

}  // namespace
}  // namespace autotour
