#pragma once

// Reproducible random numbers: std::mt19937_64's sequence is fixed by the standard, its
// distributions are not (they differ between standard libraries), so draws that decide a tour
// (the frontier search, the automatic start) take the generator's bits directly.

#include <Eigen/Core>
#include <random>

namespace autotour {

// A uniform double in [0, 1) from the generator's top 53 bits.
inline double UniformUnit(std::mt19937_64* rng) {
  return static_cast<double>((*rng)() >> 11) * 0x1.0p-53;
}

// A point uniform in [0, 1)^3, its coordinates drawn in the order z, y, x. The order is written
// out because it must not be left to the compiler: the arguments of Vector3d(UniformUnit(..),
// UniformUnit(..), UniformUnit(..)) are evaluated in an unspecified order (GCC right to left,
// clang left to right), so such a line draws other points, hence other tours, with each compiler.
// z first keeps the points that GCC builds have always drawn.
inline Eigen::Vector3d UniformUnitCube(std::mt19937_64* rng) {
  const double z = UniformUnit(rng);
  const double y = UniformUnit(rng);
  const double x = UniformUnit(rng);
  return {x, y, z};
}

}  // namespace autotour
