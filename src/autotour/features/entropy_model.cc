#include "autotour/features/entropy_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "autotour/core/error.h"

namespace autotour::features {

const char* ToString(HessianTerms terms) { return NameOf(kHessianTermsNames, terms); }

bool EntropyOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (bins < 2 || bins > 256) return fail("bins must be in [2, 256]");
  if (spline != SplineOrder::kQuadratic && spline != SplineOrder::kCubic) {
    return fail("spline must be quadratic or cubic");
  }
  if (hessian != HessianTerms::kProbability && hessian != HessianTerms::kFirstOrderImage &&
      hessian != HessianTerms::kSecondOrderImage) {
    return fail("unknown Hessian terms");
  }
  if (!Gradient().Check(why)) return false;
  if (border < -1) return fail("border must be >= 0 (or -1: automatic)");
  if (occluder_radius < -1 || occluder_radius > 16)
    return fail("occluder_radius must be in [-1, 16]");
  return true;
}

int EntropyOptions::Border() const {
  return border >= 0 ? border : std::max(1, static_cast<int>(std::ceil(3.0 * blur_sigma)));
}

int EntropyOptions::OccluderRadius() const {
  return occluder_radius >= 0 ? occluder_radius : static_cast<int>(std::ceil(2.0 * blur_sigma));
}

double HistogramEntropy(std::span<const double> p) {
  double e = 0.0;
  for (const double pi : p) {
    if (pi > 0.0) e -= pi * std::log2(pi);
  }
  return e;
}

void ChainToPose5(const TwistFromQDot& J_xi_q, EntropyResult* result) {
  // Eq. 22's chain rule: CamFromWorld(q + dq) ~ Exp(J dq)^-1 CamFromWorld(q), so the twist of a
  // step dq is J dq (pose5.h) and d(-E)/dq = grad6^T J.
  result->grad5 = J_xi_q.transpose() * result->grad6;
  result->hess5 = J_xi_q.transpose() * result->hess6 * J_xi_q;
}

namespace {
constexpr double kLn2 = std::numbers::ln2;
}  // namespace

namespace entropy_sums {

void LogTerms(const std::vector<double>& bins, int nc, std::int64_t n,
              std::vector<double>* lambda) {
  lambda->assign(nc + 2, 0.0);
  const double inv_n = 1.0 / static_cast<double>(std::max<std::int64_t>(n, 1));
  for (int b = 0; b < nc + 2; ++b) {
    const double p = bins[b * kStride + kP] * inv_n;
    if (p > 0.0) (*lambda)[b] = 1.0 + std::log(p);
  }
}

void Combine(const std::vector<double>& bins, int nc, std::int64_t n, bool derivatives,
             const double* hsum, EntropyResult* r) {
  r->pixels = n;
  r->histogram.resize(nc + 2);
  r->entropy = 0.0;
  r->grad6.setZero();
  r->hess6.setZero();
  r->grad5.setZero();
  r->hess5.setZero();
  if (n <= 0) {
    std::fill(r->histogram.begin(), r->histogram.end(), 0.0);
    return;
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  Vector6d grad = Vector6d::Zero();
  Matrix6d hess = Matrix6d::Zero();
  for (int b = 0; b < nc + 2; ++b) {
    const double* a = bins.data() + b * kStride;
    const double p = a[kP] * inv_n;
    r->histogram[b] = p;
    if (!(p > 0.0)) continue;        // empty bin: 0 log 0 = 0, and its sums are 0 too
    r->entropy -= p * std::log2(p);  // Eq. 1
    if (!derivatives) continue;
    const Vector6d dp = Eigen::Map<const Vector6d>(a) * inv_n;  // dP_i/dxi, Eq. 8
    grad += (1.0 + std::log(p)) * dp;                           // Eq. 7
    hess.noalias() += (dp / p) * dp.transpose();                // Eq. 11, first sum
  }
  if (derivatives && hsum != nullptr) {
    // Eq. 11, second sum: sum_i lambda_i d2P_i/dxi2 = 1/N sum_u [c2 J^T J + c1 d2s/dxi2].
    int k = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j) {
        const double v = hsum[k++] * inv_n;
        hess(i, j) += v;
        if (j != i) hess(j, i) += v;
      }
    }
  }
  // -E = 1/ln2 sum P ln P: the derivatives of the natural-log forms, in bits.
  r->grad6 = grad / kLn2;
  r->hess6 = 0.5 * (hess + hess.transpose()) / kLn2;
}

void CheckOptions(const EntropyOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "entropy options");
}

}  // namespace entropy_sums

namespace {

using entropy_sums::CheckOptions;
using entropy_sums::Combine;
using entropy_sums::kP;
using entropy_sums::kStride;
using entropy_sums::kTriangle;
using entropy_sums::LogTerms;

double ClampToBins(double s, int nc) { return std::clamp(s, 0.0, static_cast<double>(nc - 1)); }

// Pass 1: adds one value s (bin units) to the histogram.
template <class Kernel>
inline void AddValue(double s, int nc, double* bins) {
  double w[4], dw[4], d2w[4];
  double* a = bins + (Kernel::Weights(s, nc, w, dw, d2w) + 1) * kStride + kP;
  for (int b = 0; b < Kernel::kCount; ++b) a[b * kStride] += w[b];
}

// Pass 2, the per-bin part: adds w_i'(s) J (J[6] = J[7] = 0) to the bins of s and returns the
// scalar weights c1 = sum_i lambda_i w_i'(s), c2 = sum_i lambda_i w_i''(s).
template <class Kernel>
inline void AddGradient(double s, const double* J, int nc, const double* lambda, double* bins,
                        double* c1, double* c2) {
  double w[4], dw[4], d2w[4];
  const int first = Kernel::Weights(s, nc, w, dw, d2w) + 1;
  double* a = bins + first * kStride;
  double s1 = 0.0, s2 = 0.0;
  for (int b = 0; b < Kernel::kCount; ++b, a += kStride) {
    const double dwb = dw[b];
    for (int k = 0; k < 8; ++k) a[k] += dwb * J[k];
    s1 += lambda[first + b] * dwb;
    s2 += lambda[first + b] * d2w[b];
  }
  *c1 = s1;
  *c2 = s2;
}

template <class Kernel>
void HistogramOf(std::span<const double> intensity, int nc, double a, std::vector<double>* bins) {
  bins->assign(static_cast<std::size_t>(nc + 2) * kStride, 0.0);
  for (const double v : intensity) AddValue<Kernel>(ClampToBins(a * v, nc), nc, bins->data());
}

template <class Kernel>
void IntensityGradient(std::span<const double> intensity, int nc, double a,
                       const std::vector<double>& lambda, std::span<double> dE_dI) {
  // dE/dI_u = -d(-E)/dI_u = -a/(N ln2) sum_i (1 + ln P_i) w_i'(s_u)   (Eq. 7-8 per pixel).
  const double scale = -a / (static_cast<double>(intensity.size()) * kLn2);
  for (std::size_t k = 0; k < intensity.size(); ++k) {
    double w[4], dw[4], d2w[4];
    const int first = Kernel::Weights(ClampToBins(a * intensity[k], nc), nc, w, dw, d2w) + 1;
    double sum = 0.0;
    for (int b = 0; b < Kernel::kCount; ++b) sum += lambda[first + b] * dw[b];
    dE_dI[k] = scale * sum;
  }
}

// Pass 2 of EntropyOfImageModel: generic per-sample J (and second derivatives).
template <class Kernel>
void ModelSums(std::span<const double> intensity, std::span<const Vector6d> dI_dxi,
               std::span<const Matrix6d> d2I_dxi2, int nc, double a, HessianTerms terms,
               const std::vector<double>& lambda, std::vector<double>* bins, double* hsum) {
  double J[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const bool second = terms == HessianTerms::kSecondOrderImage && !d2I_dxi2.empty();
  for (std::size_t k = 0; k < intensity.size(); ++k) {
    for (int i = 0; i < 6; ++i) J[i] = a * dI_dxi[k][i];  // ds/dxi = a dI/dxi
    double c1, c2;
    AddGradient<Kernel>(ClampToBins(a * intensity[k], nc), J, nc, lambda.data(), bins->data(), &c1,
                        &c2);
    if (terms == HessianTerms::kProbability) continue;
    int t = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j, ++t) {
        hsum[t] += c2 * J[i] * J[j] + (second ? c1 * a * d2I_dxi2[k](i, j) : 0.0);
      }
    }
  }
}

}  // namespace

double SplineEntropy(std::span<const double> intensity, const EntropyOptions& options,
                     std::vector<double>* histogram) {
  CheckOptions(options);
  std::vector<double> bins;
  const int nc = options.bins;
  if (options.spline == SplineOrder::kQuadratic) {
    HistogramOf<QuadraticKernel>(intensity, nc, options.BinScale(), &bins);
  } else {
    HistogramOf<CubicKernel>(intensity, nc, options.BinScale(), &bins);
  }
  EntropyResult r;
  Combine(bins, nc, static_cast<std::int64_t>(intensity.size()), false, nullptr, &r);
  if (histogram != nullptr) *histogram = std::move(r.histogram);
  return r.entropy;
}

double SplineEntropyGradient(std::span<const double> intensity, const EntropyOptions& options,
                             std::span<double> dE_dI) {
  AT_CHECK(dE_dI.size() == intensity.size());
  CheckOptions(options);
  std::vector<double> bins, lambda;
  const int nc = options.bins;
  const double a = options.BinScale();
  const auto n = static_cast<std::int64_t>(intensity.size());
  EntropyResult r;
  if (options.spline == SplineOrder::kQuadratic) {
    HistogramOf<QuadraticKernel>(intensity, nc, a, &bins);
    LogTerms(bins, nc, n, &lambda);
    IntensityGradient<QuadraticKernel>(intensity, nc, a, lambda, dE_dI);
  } else {
    HistogramOf<CubicKernel>(intensity, nc, a, &bins);
    LogTerms(bins, nc, n, &lambda);
    IntensityGradient<CubicKernel>(intensity, nc, a, lambda, dE_dI);
  }
  Combine(bins, nc, n, false, nullptr, &r);
  return r.entropy;
}

EntropyResult EntropyOfImageModel(std::span<const double> intensity,
                                  std::span<const Vector6d> dI_dxi,
                                  std::span<const Matrix6d> d2I_dxi2,
                                  const EntropyOptions& options) {
  CheckOptions(options);
  AT_CHECK(dI_dxi.size() == intensity.size());
  AT_CHECK(d2I_dxi2.empty() || d2I_dxi2.size() == intensity.size());
  std::vector<double> bins, lambda;
  double hsum[kTriangle] = {};
  const int nc = options.bins;
  const double a = options.BinScale();
  const auto n = static_cast<std::int64_t>(intensity.size());
  if (options.spline == SplineOrder::kQuadratic) {
    HistogramOf<QuadraticKernel>(intensity, nc, a, &bins);
    LogTerms(bins, nc, n, &lambda);
    ModelSums<QuadraticKernel>(intensity, dI_dxi, d2I_dxi2, nc, a, options.hessian, lambda, &bins,
                               hsum);
  } else {
    HistogramOf<CubicKernel>(intensity, nc, a, &bins);
    LogTerms(bins, nc, n, &lambda);
    ModelSums<CubicKernel>(intensity, dI_dxi, d2I_dxi2, nc, a, options.hessian, lambda, &bins,
                           hsum);
  }
  EntropyResult r;
  Combine(bins, nc, n, true, options.hessian == HessianTerms::kProbability ? nullptr : hsum, &r);
  return r;
}

}  // namespace autotour::features
