#pragma once

// How smooth a tour is, as a viewer sees it (docs/control.md, "Smooth motion"): a camera that
// moves forth and back from frame to frame shakes, whatever its mean speed. From the poses of a
// tour and the cosines of its successive optical-flow fields:
//
//   eye turn-backs   the fraction of pairs of consecutive eye moves m_k = eye_{k+1} - eye_k,
//                    m_{k+1} that make an angle above 90 degrees, among the pairs whose two moves
//                    are both longer than `min_move` (20 %) of the tour's median move;
//   view turn-backs  the same for the moves of the view direction (the forward axis, a unit
//                    vector): the view swings back;
//   flow coherence   the cosine between the flow fields of successive steps (reprojected from
//                    the rendered depth, control::FlowFieldCosine): its median and the fraction
//                    below 0 (the image moves back).

#include <Eigen/Core>
#include <vector>

namespace autotour::control {

struct SmoothnessFigures {
  int eye_pairs = 0;                  // pairs of consecutive eye moves counted
  double eye_turn_back = 0.0;         // fraction of them turning back (> 90 degrees)
  double eye_angle_median_deg = 0.0;  // median angle between them, degrees
  int view_pairs = 0;
  double view_turn_back = 0.0;
  double view_angle_median_deg = 0.0;
  int flow_pairs = 0;  // successive flow fields compared
  double flow_cosine_median = 1.0;
  double flow_cosine_negative = 0.0;  // fraction of them below 0
};

// The angle (radians) between two moves, NaN when either is zero.
double MoveAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Accumulates a tour step by step (the eye and forward axis of each pose, in order, and the
// flow-field cosine of each step with the previous one, NaN where there is none).
class SmoothnessTracker {
 public:
  // The fraction of the median move below which a move is too short to count.
  explicit SmoothnessTracker(double min_move = 0.2) : min_move_(min_move) {}
  void Add(const Eigen::Vector3d& eye, const Eigen::Vector3d& forward, double flow_cosine);
  SmoothnessFigures Figures() const;
  int size() const { return static_cast<int>(eyes_.size()); }

 private:
  double min_move_;
  std::vector<Eigen::Vector3d> eyes_, forwards_;
  std::vector<double> flow_cosines_;
};

}  // namespace autotour::control
