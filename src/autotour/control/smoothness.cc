#include "autotour/control/smoothness.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "autotour/camera/pose5.h"

namespace autotour::control {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Turn-backs of a sequence of points: (pairs counted, fraction turning back, median angle).
struct TurnBacks {
  int pairs = 0;
  double fraction = 0.0, median_deg = 0.0;
};

TurnBacks CountTurnBacks(const std::vector<Eigen::Vector3d>& points, double min_move) {
  TurnBacks t;
  if (points.size() < 3) return t;
  std::vector<Eigen::Vector3d> moves;
  std::vector<double> lengths;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    moves.push_back(points[i + 1] - points[i]);
    if (moves.back().norm() > 0) lengths.push_back(moves.back().norm());
  }
  if (lengths.empty()) return t;
  const double threshold = min_move * Median(lengths);
  std::vector<double> angles;
  int back = 0;
  for (std::size_t i = 0; i + 1 < moves.size(); ++i) {
    const double a = moves[i].norm(), b = moves[i + 1].norm();
    if (!(a > threshold) || !(b > threshold)) continue;
    const double angle = MoveAngle(moves[i], moves[i + 1]);
    angles.push_back(RadToDeg(angle));
    back += angle > 0.5 * M_PI;
  }
  t.pairs = static_cast<int>(angles.size());
  if (t.pairs > 0) {
    t.fraction = static_cast<double>(back) / t.pairs;
    t.median_deg = Median(angles);
  }
  return t;
}

}  // namespace

double MoveAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (!(na > 0) || !(nb > 0)) return std::numeric_limits<double>::quiet_NaN();
  // atan2 of |a x b| and a.b: accurate at every angle (acos loses it near 0 and pi).
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

void SmoothnessTracker::Add(const Eigen::Vector3d& eye, const Eigen::Vector3d& forward,
                            double flow_cosine) {
  eyes_.push_back(eye);
  forwards_.push_back(forward);
  flow_cosines_.push_back(flow_cosine);
}

SmoothnessFigures SmoothnessTracker::Figures() const {
  SmoothnessFigures f;
  const TurnBacks eye = CountTurnBacks(eyes_, min_move_),
                  view = CountTurnBacks(forwards_, min_move_);
  f.eye_pairs = eye.pairs;
  f.eye_turn_back = eye.fraction;
  f.eye_angle_median_deg = eye.median_deg;
  f.view_pairs = view.pairs;
  f.view_turn_back = view.fraction;
  f.view_angle_median_deg = view.median_deg;
  std::vector<double> cosines;
  int negative = 0;
  for (double c : flow_cosines_) {
    if (!std::isfinite(c)) continue;
    cosines.push_back(c);
    negative += c < 0.0;
  }
  f.flow_pairs = static_cast<int>(cosines.size());
  if (f.flow_pairs > 0) {
    f.flow_cosine_median = Median(cosines);
    f.flow_cosine_negative = static_cast<double>(negative) / f.flow_pairs;
  }
  return f;
}

}  // namespace autotour::control
