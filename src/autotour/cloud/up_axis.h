#pragma once

// The up axis of a scan that does not say (`--up auto`; issue 19): the normal of its dominant
// horizontal planes. Floors, ceilings, table tops, seats and roofs share one normal; walls,
// cupboard fronts and facades have theirs perpendicular to it.
//
// Method. Sample points spread over the scan, fit a plane to each one's neighbourhood (principal
// component analysis of the points within a radius: the normal is the eigenvector of the
// smallest eigenvalue; a neighbourhood is planar when that eigenvalue is at most `planarity` of
// the total), then find the directions most planar normals point along (axial modes: n and -n are
// the same plane), strongest first, each refined as the principal axis of its normals. The modes
// of a built scene form a Manhattan frame: up is one of them, the others are wall normals.
//
// Which mode is up, and its sign. Along each mode's axis, its planes are counted at the two ends
// of the scan's extent (the lowest and highest 10 %) and between them. The floor is the end
// holding at least twice the other's planes (a ceiling may be missing, vaults are not planar);
// where neither does (a closed room: floor and ceiling), the side of the planes between them
// (tables, seats, counters, shelves stand on the floor); where nothing decides, the +Z sign.
// A mode's score is
//     support x floor x floor / (floor + opposite) x (1 + |axis_z| / 4)
// (support: its share of the planar patches; floor, opposite: the shares of its planes at the two
// ends): a strong family of planes gathered at one end. The last factor is a mild prior for the
// +Z convention of most formats and tools, which decides a long nave whose side walls outweigh
// its floor. A single depth image in its camera's frame (every point within a cone ahead of the
// origin: a Kinect's PCD) is -Y up by the camera convention, refined by the floor's mode.
// An estimate within snap_deg (5) of a coordinate axis becomes that axis: most files have one as
// their up, and the planes' scatter is a few degrees. Measured on the shared scans and the sample
// room: the known up exactly (the kitchen, not axis-aligned, within 2 degrees; docs/control.md,
// "The up axis").

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "autotour/cloud/point_cloud.h"

namespace autotour {

struct UpOptions {
  int samples = 20000;         // points whose neighbourhood gets a plane fit
  double radius = 0.0;         // neighbourhood radius, scene units; 0 = 1 % of the box diagonal
  int min_neighbours = 8;      // fewer: the sample is skipped
  double planarity = 0.05;     // smallest eigenvalue / trace at most this: a planar patch
  double mode_angle_deg = 10;  // a normal within this of a mode supports it
  int max_modes = 4;
  // Every point within this half angle of the +Z axis from the origin: a single depth image in
  // its camera's frame (up = -Y).
  double depth_view_half_angle_deg = 40;
  // An estimate within this of a coordinate axis becomes that axis (0: never).
  double snap_deg = 5;
  std::uint64_t seed = 1;
  bool Check(std::string* why) const;
};

// One axial mode of the planar normals.
struct UpMode {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit; the sign EstimateUp chose for up
  double support = 0;     // fraction of the planar samples within mode_angle_deg
  double low_plane = 0;   // fraction of its samples in the lowest 10 % of the height range
  double high_plane = 0;  // ... in the highest 10 %
  // Median height of its planes between the two ends, 0 (floor) to 1 (top); -1: too few.
  double interior = -1;
  int levels = 0;     // distinct plane heights (radius bins holding >= 2 % of its samples)
  double extent = 0;  // of the points along the axis, scene units
  double score = 0;   // what EstimateUp ranks the modes by
};

struct UpEstimate {
  bool found = false;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  std::string method;           // "planes" or "depth view" (empty: not found)
  bool depth_view = false;      // the points lie in a depth camera's view from the origin
  bool snapped = false;         // within snap_deg of a coordinate axis: that axis
  int samples = 0, planar = 0;  // samples fitted, of which planar
  std::vector<UpMode> modes;    // best first
  // The best mode's score over the runner-up's ("planes"; +inf when alone): near 1 the choice is
  // uncertain (a closed box turned arbitrarily: its floor differs from its walls by area and
  // furniture only), and EstimateUp's callers say so.
  double margin = std::numeric_limits<double>::infinity();
};

// Estimates the up axis of `cloud` (at least a few hundred points spread over surfaces). Not
// found (up = +Z) when too few planar patches are found.
UpEstimate EstimateUp(const PointCloud& cloud, const UpOptions& options = {});

}  // namespace autotour
