#include "autotour/features/bspline.h"

#include <cmath>

namespace autotour::features {

const char* ToString(SplineOrder order) { return NameOf(kSplineOrderNames, order); }

double BSpline(SplineOrder order, double t) {
  const double a = std::abs(t);
  if (order == SplineOrder::kQuadratic) {
    if (a < 0.5) return 0.75 - a * a;
    if (a < 1.5) return 0.5 * (1.5 - a) * (1.5 - a);
    return 0.0;
  }
  if (a < 1.0) return 2.0 / 3.0 - a * a + 0.5 * a * a * a;
  if (a < 2.0) return (2.0 - a) * (2.0 - a) * (2.0 - a) / 6.0;
  return 0.0;
}

double BSplineDerivative(SplineOrder order, double t) {
  const double a = std::abs(t), sign = t < 0 ? -1.0 : 1.0;
  if (order == SplineOrder::kQuadratic) {
    if (a < 0.5) return -2.0 * t;
    if (a < 1.5) return -sign * (1.5 - a);
    return 0.0;
  }
  if (a < 1.0) return sign * (-2.0 * a + 1.5 * a * a);
  if (a < 2.0) return -sign * 0.5 * (2.0 - a) * (2.0 - a);
  return 0.0;
}

double BSplineSecondDerivative(SplineOrder order, double t) {
  const double a = std::abs(t);
  if (order == SplineOrder::kQuadratic) {
    if (a < 0.5) return -2.0;
    if (a < 1.5) return 1.0;
    return 0.0;
  }
  if (a < 1.0) return -2.0 + 3.0 * a;
  if (a < 2.0) return 2.0 - a;
  return 0.0;
}

}  // namespace autotour::features
