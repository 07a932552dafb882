#pragma once

// Reproducible random numbers: std::mt19937_64's sequence is fixed by the standard, its
// distributions are not (they differ between standard libraries), so draws that decide a tour
// (the frontier search, the automatic start) take the generator's bits directly.

#include <random>

namespace autotour {

// A uniform double in [0, 1) from the generator's top 53 bits.
inline double UniformUnit(std::mt19937_64* rng) { return static_cast<double>((*rng)() >> 11) * 0x1.0p-53; }

}  // namespace autotour
