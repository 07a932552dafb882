#include "autotour/features/entropy.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "autotour/core/error.h"

namespace autotour::features {

const char* ToString(SplineOrder order) {
  return order == SplineOrder::kQuadratic ? "quadratic" : "cubic";
}

const char* ToString(HessianTerms terms) {
  switch (terms) {
    case HessianTerms::kProbability: return "probability";
    case HessianTerms::kFirstOrderImage: return "first-order-image";
    case HessianTerms::kSecondOrderImage: return "second-order-image";
  }
  return "?";
}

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
  if (occluder_radius < -1 || occluder_radius > 16) return fail("occluder_radius must be in [-1, 16]");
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

// Per-bin sums, kStride doubles per bin (bin i at offset (i + 1) * kStride):
//   [0, 6)  sum_u w_i'(s_u) J_u      (N dP_i/dxi, Eq. 8; pass 2)
//   [6]     sum_u w_i(s_u)           (N P_i, Eq. 2; pass 1)
//   [7]     padding (the 8-wide loop of pass 2 adds 0 there: J[6] = J[7] = 0)
constexpr int kStride = 8;
constexpr int kP = 6;
// The per-pixel Hessian sum: the upper triangle of a symmetric 6 x 6, row by row (21 entries).
constexpr int kTriangle = 21;

// The B-spline weights w_i(s) = phi(i - s) of the bins a value s (bin units, in [0, Nc - 1])
// touches, and their derivatives with respect to s. Weights() returns the bin index i of w[0].
struct QuadraticKernel {
  static constexpr int kCount = 3;
  static int Weights(double s, int /*nc*/, double* w, double* dw, double* d2w) {
    const int c = static_cast<int>(s + 0.5);  // nearest bin (s >= 0)
    const double t = s - c;                     // in [-1/2, 1/2]
    w[0] = 0.5 * (0.5 - t) * (0.5 - t);
    w[1] = 0.75 - t * t;
    w[2] = 0.5 * (0.5 + t) * (0.5 + t);
    dw[0] = t - 0.5;
    dw[1] = -2.0 * t;
    dw[2] = t + 0.5;
    d2w[0] = 1.0;
    d2w[1] = -2.0;
    d2w[2] = 1.0;
    return c - 1;
  }
};

struct CubicKernel {
  static constexpr int kCount = 4;
  static int Weights(double s, int nc, double* w, double* dw, double* d2w) {
    // s = i0 + t, t in [0, 1]; at s = Nc - 1, i0 = Nc - 2 and t = 1 keep the bins in range.
    const int i0 = std::min(static_cast<int>(s), nc - 2);
    const double t = s - i0, t2 = t * t, t3 = t2 * t, u = 1.0 - t;
    w[0] = u * u * u / 6.0;
    w[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
    w[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
    w[3] = t3 / 6.0;
    dw[0] = -0.5 * u * u;
    dw[1] = 1.5 * t2 - 2.0 * t;
    dw[2] = -1.5 * t2 + t + 0.5;
    dw[3] = 0.5 * t2;
    d2w[0] = u;
    d2w[1] = 3.0 * t - 2.0;
    d2w[2] = 1.0 - 3.0 * t;
    d2w[3] = t;
    return i0 - 1;
  }
};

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

// lambda_i = 1 + ln P_i (0 for empty bins, whose sums are 0 too) from pass 1's counts.
void LogTerms(const std::vector<double>& bins, int nc, std::int64_t n, std::vector<double>* lambda) {
  lambda->assign(nc + 2, 0.0);
  const double inv_n = 1.0 / static_cast<double>(std::max<std::int64_t>(n, 1));
  for (int b = 0; b < nc + 2; ++b) {
    const double p = bins[b * kStride + kP] * inv_n;
    if (p > 0.0) (*lambda)[b] = 1.0 + std::log(p);
  }
}

// E (and, with derivatives, Eq. 7 and 11) from the per-bin sums and the per-pixel Hessian sum
// `hsum` (upper triangle of sum_u [c2 J^T J + c1 d2s/dxi2], or null for kProbability).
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
    if (!(p > 0.0)) continue;  // empty bin: 0 log 0 = 0, and its sums are 0 too
    r->entropy -= p * std::log2(p);  // Eq. 1
    if (!derivatives) continue;
    const Vector6d dp = Eigen::Map<const Vector6d>(a) * inv_n;  // dP_i/dxi, Eq. 8
    grad += (1.0 + std::log(p)) * dp;                          // Eq. 7
    hess.noalias() += (dp / p) * dp.transpose();               // Eq. 11, first sum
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
    AddGradient<Kernel>(ClampToBins(a * intensity[k], nc), J, nc, lambda.data(), bins->data(), &c1, &c2);
    if (terms == HessianTerms::kProbability) continue;
    int t = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j, ++t) {
        hsum[t] += c2 * J[i] * J[j] + (second ? c1 * a * d2I_dxi2[k](i, j) : 0.0);
      }
    }
  }
}

// The frame pass: per pixel s = a B, the rows l_u, l_v of L_u, J = -a (B_u l_u + B_v l_v), and
// the Hessian sum alpha l_u^T l_u + beta (l_u^T l_v + l_v^T l_u) + gamma l_v^T l_v.
struct FrameInputs {
  const float* smoothed;
  const float* du;
  const float* dv;
  const float* duu;  // null unless kSecondOrderImage
  const float* duv;
  const float* dvv;
  const float* inv_depth;
  const double* x_of_u;
  const double* y_of_v;
  const double* lambda;
  int width, height, border, nc;
  double a, fx, fy;
};

template <class Kernel, HessianTerms kTerms>
void FrameSums(const FrameInputs& in, double* bins, double* hsum) {
  double J[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  alignas(64) double h[24] = {};
  const double a = in.a, a2 = a * a, top = static_cast<double>(in.nc - 1);
  for (int v = in.border; v < in.height - in.border; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * in.width;
    const double y = in.y_of_v[v], one_y2 = 1.0 + y * y;
    for (int u = in.border; u < in.width - in.border; ++u) {
      const std::size_t k = row + u;
      const double x = in.x_of_u[u], iz = in.inv_depth[k];
      // Rows of L_u = diag(fx, fy) L_x(x, y, Z) (pose5.h, Eq. 9-10).
      const double lu[6] = {-in.fx * iz, 0.0, in.fx * x * iz, in.fx * x * y, -in.fx * (1.0 + x * x), in.fx * y};
      const double lv[6] = {0.0, -in.fy * iz, in.fy * y * iz, in.fy * one_y2, -in.fy * x * y, -in.fy * x};
      const double gu = in.du[k], gv = in.dv[k];
      for (int i = 0; i < 6; ++i) J[i] = -a * (gu * lu[i] + gv * lv[i]);  // ds/dxi, sign: entropy.h
      double c1, c2;
      AddGradient<Kernel>(std::clamp(a * in.smoothed[k], 0.0, top), J, in.nc, in.lambda, bins, &c1, &c2);
      if constexpr (kTerms != HessianTerms::kProbability) {
        double alpha = c2 * a2 * gu * gu, beta = c2 * a2 * gu * gv, gamma = c2 * a2 * gv * gv;
        if constexpr (kTerms == HessianTerms::kSecondOrderImage) {
          alpha += c1 * a * in.duu[k];
          beta += c1 * a * in.duv[k];
          gamma += c1 * a * in.dvv[k];
        }
        double m[6], n[6];
        for (int i = 0; i < 6; ++i) {
          m[i] = alpha * lu[i] + beta * lv[i];
          n[i] = beta * lu[i] + gamma * lv[i];
        }
        int t = 0;
        for (int i = 0; i < 6; ++i) {
          for (int j = i; j < 6; ++j, ++t) h[t] += lu[i] * m[j] + lv[i] * n[j];
        }
      }
    }
  }
  for (int t = 0; t < kTriangle; ++t) hsum[t] = h[t];
}

// Separable maximum over a (2r + 1)^2 window, clamped at the image edges, in place via tmp.
void MaxFilter(int width, int height, int r, std::vector<float>* data, std::vector<float>* tmp) {
  if (r <= 0) return;
  tmp->resize(data->size());
  float* d = data->data();
  float* t = tmp->data();
  for (int v = 0; v < height; ++v) {
    const float* src = d + static_cast<std::size_t>(v) * width;
    float* dst = t + static_cast<std::size_t>(v) * width;
    for (int u = 0; u < width; ++u) {
      float m = src[u];
      const int lo = std::max(0, u - r), hi = std::min(width - 1, u + r);
      for (int j = lo; j <= hi; ++j) m = std::max(m, src[j]);
      dst[u] = m;
    }
  }
  for (int v = 0; v < height; ++v) {
    float* dst = d + static_cast<std::size_t>(v) * width;
    const int lo = std::max(0, v - r), hi = std::min(height - 1, v + r);
    std::copy(t + static_cast<std::size_t>(lo) * width, t + static_cast<std::size_t>(lo + 1) * width, dst);
    for (int j = lo + 1; j <= hi; ++j) {
      const float* src = t + static_cast<std::size_t>(j) * width;
      for (int u = 0; u < width; ++u) dst[u] = std::max(dst[u], src[u]);
    }
  }
}

void CheckOptions(const EntropyOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why, "entropy options");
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
    ModelSums<QuadraticKernel>(intensity, dI_dxi, d2I_dxi2, nc, a, options.hessian, lambda, &bins, hsum);
  } else {
    HistogramOf<CubicKernel>(intensity, nc, a, &bins);
    LogTerms(bins, nc, n, &lambda);
    ModelSums<CubicKernel>(intensity, dI_dxi, d2I_dxi2, nc, a, options.hessian, lambda, &bins, hsum);
  }
  EntropyResult r;
  Combine(bins, nc, n, true, options.hessian == HessianTerms::kProbability ? nullptr : hsum, &r);
  return r;
}

EntropyEvaluator::EntropyEvaluator(EntropyOptions options)
    : options_(options), filter_([&] {
        CheckOptions(options);
        return options.Gradient();
      }()) {}

namespace {

// Pass 1 over the interior of a blurred frame.
template <class Kernel>
void FrameHistogram(const std::vector<float>& smoothed, int w, int h, int border, int nc, double a,
                    std::vector<double>* bins) {
  bins->assign(static_cast<std::size_t>(nc + 2) * kStride, 0.0);
  const double top = nc - 1;
  for (int v = border; v < h - border; ++v) {
    const float* row = smoothed.data() + static_cast<std::size_t>(v) * w;
    for (int u = border; u < w - border; ++u) {
      AddValue<Kernel>(std::clamp(a * row[u], 0.0, top), nc, bins->data());
    }
  }
}

}  // namespace

double EntropyEvaluator::Entropy(const render::Frame& frame) {
  const int w = frame.width, h = frame.height, border = options_.Border(), nc = options_.bins;
  AT_CHECK(frame.luminance.size() == frame.pixels());
  AT_CHECK_MSG(2 * border < std::min(w, h), "entropy border leaves no pixel");
  filter_.Blur(frame.luminance.data(), w, h, &gradients_.smoothed);
  if (options_.spline == SplineOrder::kQuadratic) {
    FrameHistogram<QuadraticKernel>(gradients_.smoothed, w, h, border, nc, options_.BinScale(), &bins_);
  } else {
    FrameHistogram<CubicKernel>(gradients_.smoothed, w, h, border, nc, options_.BinScale(), &bins_);
  }
  const double inv_n = 1.0 / (static_cast<double>(w - 2 * border) * (h - 2 * border));
  double e = 0.0;
  for (int b = 0; b < nc + 2; ++b) {
    const double p = bins_[b * kStride + kP] * inv_n;
    if (p > 0.0) e -= p * std::log2(p);  // Eq. 1
  }
  return e;
}

void EntropyEvaluator::Evaluate(const render::Frame& frame, const Intrinsics& intrinsics,
                                EntropyResult* result) {
  const int w = frame.width, h = frame.height, border = options_.Border(), nc = options_.bins;
  AT_CHECK_MSG(w == intrinsics.width && h == intrinsics.height, "frame and intrinsics differ in size");
  AT_CHECK(frame.luminance.size() == frame.pixels() && frame.depth.size() == frame.pixels());
  AT_CHECK_MSG(2 * border < std::min(w, h), "entropy border leaves no pixel");
  filter_.Compute(frame.luminance.data(), w, h, &gradients_);
  // 1/Z (0 on background, +inf depth), then the nearest depth within occluder_radius.
  inv_depth_.resize(frame.pixels());
  for (std::size_t k = 0; k < frame.pixels(); ++k) {
    const float z = frame.depth[k];
    inv_depth_[k] = (z > 0.0f && std::isfinite(z)) ? 1.0f / z : 0.0f;
  }
  MaxFilter(w, h, options_.OccluderRadius(), &inv_depth_, &inv_depth_tmp_);
  x_of_u_.resize(w);
  y_of_v_.resize(h);
  for (int u = 0; u < w; ++u) x_of_u_[u] = (u - intrinsics.cx) / intrinsics.fx;
  for (int v = 0; v < h; ++v) y_of_v_[v] = (v - intrinsics.cy) / intrinsics.fy;
  const double a = options_.BinScale();
  const auto n = static_cast<std::int64_t>(w - 2 * border) * (h - 2 * border);
  const bool quadratic = options_.spline == SplineOrder::kQuadratic;
  // Pass 1: the histogram, then lambda_i = 1 + ln P_i.
  if (quadratic) FrameHistogram<QuadraticKernel>(gradients_.smoothed, w, h, border, nc, a, &bins_);
  else FrameHistogram<CubicKernel>(gradients_.smoothed, w, h, border, nc, a, &bins_);
  LogTerms(bins_, nc, n, &log_terms_);
  // Pass 2: dP_i per bin and the per-pixel Hessian sum.
  const bool second = options_.hessian == HessianTerms::kSecondOrderImage;
  const FrameInputs in{gradients_.smoothed.data(), gradients_.du.data(), gradients_.dv.data(),
                       second ? gradients_.duu.data() : nullptr,
                       second ? gradients_.duv.data() : nullptr,
                       second ? gradients_.dvv.data() : nullptr, inv_depth_.data(), x_of_u_.data(),
                       y_of_v_.data(), log_terms_.data(), w, h, border, nc, a, intrinsics.fx,
                       intrinsics.fy};
  double hsum[kTriangle] = {};
  using T = HessianTerms;
  switch (options_.hessian) {
    case T::kProbability:
      if (quadratic) FrameSums<QuadraticKernel, T::kProbability>(in, bins_.data(), hsum);
      else FrameSums<CubicKernel, T::kProbability>(in, bins_.data(), hsum);
      break;
    case T::kFirstOrderImage:
      if (quadratic) FrameSums<QuadraticKernel, T::kFirstOrderImage>(in, bins_.data(), hsum);
      else FrameSums<CubicKernel, T::kFirstOrderImage>(in, bins_.data(), hsum);
      break;
    case T::kSecondOrderImage:
      if (quadratic) FrameSums<QuadraticKernel, T::kSecondOrderImage>(in, bins_.data(), hsum);
      else FrameSums<CubicKernel, T::kSecondOrderImage>(in, bins_.data(), hsum);
      break;
  }
  Combine(bins_, nc, n, true, options_.hessian == T::kProbability ? nullptr : hsum, result);
}

void EntropyEvaluator::Evaluate(const render::Frame& frame, const Intrinsics& intrinsics,
                                const TwistFromQDot& J_xi_q, EntropyResult* result) {
  Evaluate(frame, intrinsics, result);
  ChainToPose5(J_xi_q, result);
}

}  // namespace autotour::features
