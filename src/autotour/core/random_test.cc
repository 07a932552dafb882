#include "autotour/core/random.h"

#include <gtest/gtest.h>

namespace autotour {
namespace {

TEST(UniformUnitCube, DrawsZThenYThenXWhateverTheCompiler) {
  std::mt19937_64 a(42), b(42);
  const Eigen::Vector3d u = UniformUnitCube(&a);
  const double z = UniformUnit(&b);
  const double y = UniformUnit(&b);
  const double x = UniformUnit(&b);
  EXPECT_EQ(u, Eigen::Vector3d(x, y, z));
  EXPECT_TRUE((u.array() >= 0.0).all() && (u.array() < 1.0).all());
  EXPECT_EQ(a(), b());  // three draws, no more
}

}  // namespace
}  // namespace autotour
