#pragma once

// The automatic start (`explore --start auto`, the default; issue 19): a pose in free space inside
// the scan whose view is rich. Candidate eyes are drawn uniformly in the scan's box (by a
// generator seeded with `seed`: the same scan and seed give the same start) and kept when
//   - they are at least `clearance` safety distances from every point (obstacles.h), and
//   - they are inside the scan's occupied volume along the up axis: above the lowest surface
//     voxel of their column (not under a floor), and below its highest one (under a ceiling or a
//     roof) or, where that is lower, at most `band` above the lowest (open scans: the ground, a
//     room without its ceiling) (columns of four voxels of the coverage map, coverage.h).
// Each kept eye looks in `pans` directions at each tilt of `tilts_deg`; a view counts when the
// scan covers at least `min_coverage` of it; the start is the view of highest entropy (Eq. 1).

#include <cstdint>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"

namespace autotour::control {

struct AutoStartOptions {
  int eyes = 32;  // candidate eyes kept (drawn until found, at most 100x as many)
  int pans = 8;   // views per eye and tilt
  // Their tilts: slightly down (floors and tables in view), and more (an aerial scan's ground).
  std::vector<double> tilts_deg = {-10.0, -30.0};
  double clearance = 2.0;     // safety distances from every point
  double min_coverage = 0.8;  // the scan covers at least this much of a view
  // Above the lowest voxel of a column, at most max(its highest voxel - clearance, the lowest +
  // band), scene units; 0 = 25 % of the scan's diagonal.
  double band = 0.0;
  std::uint64_t seed = 1;
  bool Check(std::string* why) const;
};

struct StartChoice {
  bool found = false;
  Pose5 pose;
  double entropy = 0.0;         // bits, of the chosen view
  double coverage = 0.0;        // of the chosen view
  int eyes = 0;                 // candidate eyes kept
  int drawn = 0;                // eyes drawn
  int views = 0;                // views scored
  double entropy_median = 0.0;  // of the views scored (how much better the choice is)
  // No view was covered min_coverage: the start is the most covered view (at least 5 %) instead
  // (a small or sparse scan).
  bool relaxed = false;
};

}  // namespace autotour::control
