#pragma once

// Test-only helpers shared by the reader tests: PDAL's utm17 reference points, the InputError
// expectation and the warnings test.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <string>

#include "autotour/core/error.h"
#include "autotour/io/read_scan.h"

namespace autotour::io::reader_testing {

// The x y z of PDAL's utm17.las, one row per point (EXPECTATIONS.md, "Reference values").
inline constexpr std::array<std::array<double, 3>, 10> kUtm17 = {{{289814.15, 4320978.61, 170.76},
                                                                  {289814.64, 4320978.84, 170.76},
                                                                  {289815.12, 4320979.06, 170.75},
                                                                  {289815.60, 4320979.28, 170.74},
                                                                  {289816.08, 4320979.50, 170.68},
                                                                  {289816.56, 4320979.71, 170.66},
                                                                  {289817.03, 4320979.92, 170.63},
                                                                  {289817.53, 4320980.16, 170.62},
                                                                  {289818.01, 4320980.38, 170.61},
                                                                  {289818.50, 4320980.59, 170.58}}};

// Checks that `scan` holds exactly the utm17 points. The stored float offsets must equal the
// double reference minus the origin, rounded once to float: that only holds if the text was
// parsed as double (a float parse would be off by up to 0.25 m in y).
inline void ExpectUtm17(const Scan& scan) {
  ASSERT_EQ(scan.cloud.size(), kUtm17.size());
  const Eigen::Vector3d& o = scan.cloud.origin;
  for (std::size_t i = 0; i < kUtm17.size(); ++i) {
    const Point& p = scan.cloud.points[i];
    EXPECT_EQ(p.x, static_cast<float>(kUtm17[i][0] - o.x())) << "point " << i;
    EXPECT_EQ(p.y, static_cast<float>(kUtm17[i][1] - o.y())) << "point " << i;
    EXPECT_EQ(p.z, static_cast<float>(kUtm17[i][2] - o.z())) << "point " << i;
    // World position: float offsets of a few hundred units keep ~3e-5 of precision.
    const Eigen::Vector3d w = scan.cloud.WorldPosition(i);
    EXPECT_NEAR(w.x(), kUtm17[i][0], 3e-5);
    EXPECT_NEAR(w.y(), kUtm17[i][1], 3e-5);
    EXPECT_NEAR(w.z(), kUtm17[i][2], 3e-5);
  }
}

// Expects ReadScan(path) to throw an InputError whose message contains `needle`.
inline void ExpectInputError(const std::string& path, const std::string& needle,
                             const ReadOptions& options = {}) {
  try {
    ReadScan(path, options);
    ADD_FAILURE() << "no InputError for " << path << " (expected '" << needle << "')";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find(needle), std::string::npos)
        << "message '" << e.message() << "' does not contain '" << needle << "'";
    EXPECT_EQ(e.where(), path);
  }
}

// True when one of the scan's warnings contains `needle`.
inline bool HasWarning(const Scan& scan, const std::string& needle) {
  return std::any_of(scan.info.warnings.begin(), scan.info.warnings.end(),
                     [&](const std::string& w) { return w.find(needle) != std::string::npos; });
}

}  // namespace autotour::io::reader_testing
