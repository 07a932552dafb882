#pragma once

// The B-spline kernel phi of the entropy's histogram (paper Eq. 2; entropy_model.h has the
// histogram itself) and its derivatives, as functions of one argument (BSpline*, for tests and
// plots) and as the weights of the few bins one value touches (QuadraticKernel, CubicKernel: what
// the histogram passes of entropy_model.cc and entropy.cc add up).
//
// phi is the centred B-spline of a polynomial degree: quadratic (support |t| < 3/2, C^1) or cubic
// (support |t| < 2, C^2), integral 1. A value s in bin units gives the bin i the weight
//     w_i(s) = phi(i - s),   w_i'(s) = -phi'(i - s),   w_i''(s) = phi''(i - s)
// (the phi, phi', phi'' of Eq. 2, 8 and 12), non-zero on 3 (quadratic) or 4 (cubic) neighbouring
// bins. B-splines are a partition of unity: sum_i w_i(s) = 1 exactly, sum_i w_i'(s) = 0.

#include <algorithm>
#include <cmath>
#include <optional>
#include <string_view>

#include "autotour/core/enum_names.h"

namespace autotour::features {

// The B-spline kernel phi of the histogram (Eq. 2), by polynomial degree. kQuadratic is the
// paper's "second order B-spline" and ViSP's BSPLINE_THIRD_ORDER (ViSP counts coefficients).
enum class SplineOrder { kQuadratic = 2, kCubic = 3 };

// Name of a spline ("quadratic", "cubic").
// Names of the splines (config "entropy.spline", probe --spline; core/enum_names.h).
inline constexpr EnumName<SplineOrder> kSplineOrderNames[] = {
    {SplineOrder::kQuadratic, "quadratic"}, {SplineOrder::kCubic, "cubic"}};
const char* ToString(SplineOrder order);
inline std::optional<SplineOrder> ParseSplineOrder(std::string_view name) {
  return ValueOf(kSplineOrderNames, name);
}

// phi(t) (centred B-spline of the degree `order`, integral 1, support |t| < (degree + 1)/2).
double BSpline(SplineOrder order, double t);
// phi'(t) = d phi / dt.
double BSplineDerivative(SplineOrder order, double t);
// phi''(t) (for the quadratic, piecewise constant: -2 for |t| < 1/2, 1 for 1/2 < |t| < 3/2).
double BSplineSecondDerivative(SplineOrder order, double t);

// The B-spline weights w_i(s) = phi(i - s) of the bins a value s (bin units, in [0, Nc - 1])
// touches, and their derivatives with respect to s. Weights() returns the bin index i of w[0].
// Inline: the pixel loops of the histogram passes call them per pixel.
struct QuadraticKernel {
  static constexpr int kCount = 3;
  // The three weights and their first and second derivatives at offset t in [-1/2, 1/2] from
  // the nearest bin (shared by both variants below).
  static void Pieces(double t, double* w, double* dw, double* d2w) {
    w[0] = 0.5 * (0.5 - t) * (0.5 - t);
    w[1] = 0.75 - t * t;
    w[2] = 0.5 * (0.5 + t) * (0.5 + t);
    dw[0] = t - 0.5;
    dw[1] = -2.0 * t;
    dw[2] = t + 0.5;
    d2w[0] = 1.0;
    d2w[1] = -2.0;
    d2w[2] = 1.0;
  }
  static int Weights(double s, int /*nc*/, double* w, double* dw, double* d2w) {
    const int c = static_cast<int>(s + 0.5);  // nearest bin (s >= 0)
    Pieces(s - c, w, dw, d2w);                // t in [-1/2, 1/2]
    return c - 1;
  }
  // The same with the first bin as a double (floor instead of an integer conversion, so that a
  // loop over pixels vectorises).
  static double WeightsD(double s, double /*top*/, double* w, double* dw, double* d2w) {
    const double c = std::floor(s + 0.5);
    Pieces(s - c, w, dw, d2w);
    return c - 1.0;
  }
};

struct CubicKernel {
  static constexpr int kCount = 4;
  // The four weights and their derivatives at t in [0, 1] past bin i0 (shared by both variants).
  static void Pieces(double t, double* w, double* dw, double* d2w) {
    constexpr double k6 = 1.0 / 6.0;  // (a multiplication: no division in the pixel loops)
    const double t2 = t * t, t3 = t2 * t, u = 1.0 - t;
    w[0] = u * u * u * k6;
    w[1] = (3.0 * t3 - 6.0 * t2 + 4.0) * k6;
    w[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * k6;
    w[3] = t3 * k6;
    dw[0] = -0.5 * u * u;
    dw[1] = 1.5 * t2 - 2.0 * t;
    dw[2] = -1.5 * t2 + t + 0.5;
    dw[3] = 0.5 * t2;
    d2w[0] = u;
    d2w[1] = 3.0 * t - 2.0;
    d2w[2] = 1.0 - 3.0 * t;
    d2w[3] = t;
  }
  static int Weights(double s, int nc, double* w, double* dw, double* d2w) {
    // s = i0 + t, t in [0, 1]; at s = Nc - 1, i0 = Nc - 2 and t = 1 keep the bins in range.
    const int i0 = std::min(static_cast<int>(s), nc - 2);
    Pieces(s - i0, w, dw, d2w);
    return i0 - 1;
  }
  // The same with the first bin as a double (top = Nc - 1; see QuadraticKernel::WeightsD).
  static double WeightsD(double s, double top, double* w, double* dw, double* d2w) {
    const double i0 = std::min(std::floor(s), top - 1.0);
    Pieces(s - i0, w, dw, d2w);
    return i0 - 1.0;
  }
};

}  // namespace autotour::features
