#include "autotour/features/entropy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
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

// Per-bin sums, kStride doubles per bin (bin i at offset (i + 1) * kStride):
//   [0, 6)  sum_u w_i'(s_u) J_u      (N dP_i/dxi, Eq. 8; pass 2)
//   [6]     sum_u w_i(s_u)           (N P_i, Eq. 2; pass 1)
//   [7]     padding (the 8-wide loop of pass 2 adds 0 there: J[6] = J[7] = 0)
constexpr int kStride = 8;
// One bin's sums as a vector (GCC/Clang vector extension: one 512-bit or two 256-bit adds).
typedef double Vector8 __attribute__((vector_size(64)));
constexpr int kP = 6;
// The per-pixel Hessian sum: the upper triangle of a symmetric 6 x 6, row by row (21 entries).
constexpr int kTriangle = 21;

// The B-spline weights w_i(s) = phi(i - s) of the bins a value s (bin units, in [0, Nc - 1])
// touches, and their derivatives with respect to s. Weights() returns the bin index i of w[0].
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
void LogTerms(const std::vector<double>& bins, int nc, std::int64_t n,
              std::vector<double>* lambda) {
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

// Consecutive pixels mostly fall in the same bins; adding them into one set of bin sums makes
// every add wait for the previous one (store-to-load latency). kCopies interleaved copies of the
// sums (pixel k into copy k % kCopies), added together at the end, break that chain.
constexpr int kCopies = 4;

// Adds copies 1..kCopies-1 of `copies` (each `size` doubles) into copy 0.
void ReduceCopies(std::size_t size, double* copies) {
  for (int c = 1; c < kCopies; ++c) {
    const double* src = copies + c * size;
    for (std::size_t i = 0; i < size; ++i) copies[i] += src[i];
  }
}

// Per-row kernels of pass 2 (below). Each is a function with restrict-qualified parameters, kept
// out of line: GCC vectorises these loops only when it knows the arrays (all in one scratch
// buffer) do not overlap, which it forgets once they are inlined into the row loop. (One call
// per row: the call costs nothing next to the ~300 pixels of work.)

// s = clamp(a B, 0, Nc - 1) and the gradient, in double.
[[gnu::noinline]] void RowValues(int n, const float* __restrict b, const float* __restrict du,
                                 const float* __restrict dv, double a, double top,
                                 double* __restrict s, double* __restrict gu,
                                 double* __restrict gv) {
  for (int i = 0; i < n; ++i) {
    s[i] = std::min(std::max(a * static_cast<double>(b[i]), 0.0), top);
    gu[i] = du[i];
    gv[i] = dv[i];
  }
}

// J = ds/dxi = -a (B_u l_u + B_v l_v) with the rows of L_u = diag(fx, fy) L_x (pose5.h, Eq. 9-10)
// written out, l_u = fx [-z, 0, x z, x y, -(1 + x^2), y], l_v = fy [0, -z, y z, 1 + y^2, -x y,
// -x] (z = 1/Z), so that no row of L_u is stored: one array per component of J.
[[gnu::noinline]] void RowJacobian(int n, double a, double fx, double fy, double y,
                                   const double* __restrict x_of_u, const float* __restrict inv_z,
                                   const double* __restrict gu, const double* __restrict gv,
                                   double* __restrict j0, double* __restrict j1,
                                   double* __restrict j2, double* __restrict j3,
                                   double* __restrict j4, double* __restrict j5) {
  const double one_y2 = 1.0 + y * y;
  for (int i = 0; i < n; ++i) {
    const double x = x_of_u[i], z = inv_z[i];
    const double bu = a * fx * gu[i], bv = a * fy * gv[i];  // a B_u fx, a B_v fy
    j0[i] = bu * z;
    j1[i] = bv * z;
    j2[i] = -(bu * x + bv * y) * z;
    j3[i] = -(bu * x * y + bv * one_y2);
    j4[i] = bu * (1.0 + x * x) + bv * x * y;
    j5[i] = -(bu * y - bv * x);
  }
}

// The first bin and the s-derivatives of the weights of every pixel of the row.
template <class Kernel>
[[gnu::noinline]] void RowWeights(int n, int stride, int nc, const double* __restrict s,
                                  double* __restrict first, double* __restrict dw_out,
                                  double* __restrict d2w_out) {
  const double top = nc - 1;
  for (int i = 0; i < n; ++i) {
    double w[4], dw[4], d2w[4];
    first[i] = Kernel::WeightsD(s[i], top, w, dw, d2w) + 1.0;
    for (int b = 0; b < Kernel::kCount; ++b) {
      dw_out[b * stride + i] = dw[b];
      d2w_out[b * stride + i] = d2w[b];
    }
  }
}

// alpha, beta, gamma: c2 a^2 (B_u^2, B_u B_v, B_v^2) [+ c1 a (B_uu, B_uv, B_vv)].
template <bool kSecond>
[[gnu::noinline]] void RowCoefficients(int n, double a, const double* __restrict gu,
                                       const double* __restrict gv, const double* __restrict c1,
                                       const double* __restrict c2, const float* __restrict duu,
                                       const float* __restrict duv, const float* __restrict dvv,
                                       double* __restrict alpha, double* __restrict beta,
                                       double* __restrict gamma) {
  const double a2 = a * a;
  for (int i = 0; i < n; ++i) {
    const double w = c2[i] * a2;
    alpha[i] = w * gu[i] * gu[i];
    beta[i] = w * gu[i] * gv[i];
    gamma[i] = w * gv[i] * gv[i];
    if constexpr (kSecond) {
      const double w1 = c1[i] * a;
      alpha[i] += w1 * duu[i];
      beta[i] += w1 * duv[i];
      gamma[i] += w1 * dvv[i];
    }
  }
}

// The Hessian sum of a row, sum_u alpha l_u^T l_u + beta (l_u^T l_v + l_v^T l_u) + gamma l_v^T
// l_v, by moments. Within a row y is constant and every entry of l_u, l_v is a combination of
// the five monomials mu = [1, x, x^2, z, x z] of the pixel (z = 1/Z): l_u = fx Cu mu,
// l_v = fy Cv mu with 6 x 5 coefficient matrices that depend on y only (RowHessian below). So the
// row's sum is fx^2 Cu A Cu^T + fx fy (Cu B Cv^T + Cv B Cu^T) + fy^2 Cv G Cv^T, where A, B, G are
// the symmetric 5 x 5 moments sum_u {alpha, beta, gamma} mu mu^T: 45 sums per pixel instead of the
// 21-entry outer products of 6-vectors.
constexpr int kMonomialPairs = 15;  // upper triangle of mu mu^T, row by row

// Adds the moments of n pixels to m[0..45): m[w * 15 + p] += weight_w(u) * (mu mu^T)_p(u) for the
// weights w = alpha, beta, gamma. Eight pixels at a time in vector registers (the arrays hold a
// multiple of 8 entries; the weights of the padding are 0).
[[gnu::noinline]] void RowMoments(int n, const double* __restrict x_of_u,
                                  const double* __restrict inv_z, const double* __restrict alpha,
                                  const double* __restrict beta, const double* __restrict gamma,
                                  double* __restrict m) {
  typedef double V __attribute__((vector_size(64)));
  for (int w = 0; w < 3; ++w) {
    const double* weight = w == 0 ? alpha : w == 1 ? beta : gamma;
    V acc[kMonomialPairs];
    for (V& v : acc) v = V{};
    for (int i = 0; i < n; i += 8) {
      V x, z, c;
      std::memcpy(&x, x_of_u + i, sizeof x);
      std::memcpy(&z, inv_z + i, sizeof z);
      std::memcpy(&c, weight + i, sizeof c);
      const V x2 = x * x, xz = x * z;
      const V mu[5] = {V{} + 1.0, x, x2, z, xz};
      int p = 0;
      for (int r = 0; r < 5; ++r) {
        const V cr = c * mu[r];
        for (int k = r; k < 5; ++k) acc[p++] += cr * mu[k];
      }
    }
    for (int p = 0; p < kMonomialPairs; ++p) {
      double sum = 0.0;
      for (int k = 0; k < 8; ++k) sum += acc[p][k];
      m[w * kMonomialPairs + p] += sum;
    }
  }
}

// Adds a row's moments (RowMoments) to the upper triangle of *h: the matrices Cu, Cv of
// l_u = fx Cu mu, l_v = fy Cv mu for mu = [1, x, x^2, z, x z] at this row's y.
void RowHessian(const double* m, double y, double fx, double fy, Matrix6d* h) {
  using Matrix65 = Eigen::Matrix<double, 6, 5>;
  using Matrix5 = Eigen::Matrix<double, 5, 5>;
  Matrix65 cu = Matrix65::Zero(), cv = Matrix65::Zero();
  cu(0, 3) = -1.0;                   // -z
  cu(2, 4) = 1.0;                    // x z
  cu(3, 1) = y;                      // x y
  cu(4, 0) = -1.0, cu(4, 2) = -1.0;  // -(1 + x^2)
  cu(5, 0) = y;                      // y
  cv(1, 3) = -1.0;                   // -z
  cv(2, 3) = y;                      // y z
  cv(3, 0) = 1.0 + y * y;            // 1 + y^2
  cv(4, 1) = -y;                     // -x y
  cv(5, 1) = -1.0;                   // -x
  Matrix5 mom[3];
  for (int w = 0; w < 3; ++w) {
    int p = 0;
    for (int r = 0; r < 5; ++r) {
      for (int k = r; k < 5; ++k, ++p) {
        mom[w](r, k) = mom[w](k, r) = m[w * kMonomialPairs + p];
      }
    }
  }
  const Matrix65 ua = fx * cu, vb = fy * cv;
  const Matrix6d cross = ua * mom[1] * vb.transpose();
  *h += ua * mom[0] * ua.transpose() + cross + cross.transpose() + vb * mom[2] * vb.transpose();
}

// Pass 2 over the interior, one row at a time in structure-of-arrays form so that the per-pixel
// algebra vectorises along the row: (A) J per pixel; (B) the bin weights, the per-bin sums of
// w_i' J and the scalars c1, c2 (scalar: scattered into bins); (C) alpha, beta, gamma; (D) their
// moments (RowMoments), turned into the row's Hessian sum at the end of the row (RowHessian).
// `bins` holds kCopies copies.
template <class Kernel, HessianTerms kTerms>
void FrameSums(const FrameInputs& in, std::vector<double>* scratch, double* bins, Matrix6d* hsum) {
  // A row is processed in chunks of at most kChunk pixels so that the row arrays stay in the L1
  // cache: m is their stride (a multiple of 8: RowMoments reads 8 at a time), n the pixel count
  // of the chunk.
  constexpr int kChunk = 64;
  const int row_n = in.width - 2 * in.border;
  const int m = std::min(kChunk, (row_n + 7) / 8 * 8);
  const std::size_t copy_size = static_cast<std::size_t>(in.nc + 2) * kStride;
  // Row arrays: J (m x 6, column-major), then s, c1, c2, gu, gv, alpha, beta, gamma, the first
  // bin, the kCount weights w' and w'', and x and 1/Z padded to a multiple of 8.
  scratch->resize(static_cast<std::size_t>(m) * (6 + 11 + 2 * Kernel::kCount));
  double* const JJ = scratch->data();
  double* const S = JJ + 6 * m;
  double* const C1 = S + m;
  double* const C2 = C1 + m;
  double* const GU = C2 + m;
  double* const GV = GU + m;
  double* const AL = GV + m;
  double* const BE = AL + m;
  double* const GA = BE + m;
  double* const F = GA + m;
  double* const XS = F + m;
  double* const IZ = XS + m;
  double* const DW = IZ + m;
  double* const D2W = DW + Kernel::kCount * m;
  Matrix6d h = Matrix6d::Zero();
  const double a = in.a, top = static_cast<double>(in.nc - 1), fx = in.fx, fy = in.fy;
  const double* xs0 = in.x_of_u + in.border;
  double moments[3 * kMonomialPairs];
  for (int v = in.border; v < in.height - in.border; ++v) {
    const double y = in.y_of_v[v];
    std::fill(moments, moments + 3 * kMonomialPairs, 0.0);
    for (int c0 = 0; c0 < row_n; c0 += m) {
      const int n = std::min(m, row_n - c0);
      const std::size_t row = static_cast<std::size_t>(v) * in.width + in.border + c0;
      const float* B = in.smoothed + row;
      const float* gu = in.du + row;
      const float* gv = in.dv + row;
      const float* iz = in.inv_depth + row;
      const double* xs = xs0 + c0;
      // (A) J = ds/dxi = -a (B_u l_u + B_v l_v) (the sign: entropy.h).
      RowValues(n, B, gu, gv, a, top, S, GU, GV);
      RowJacobian(n, a, fx, fy, y, xs, iz, GU, GV, JJ, JJ + m, JJ + 2 * m, JJ + 3 * m, JJ + 4 * m,
                  JJ + 5 * m);
      RowWeights<Kernel>(n, m, in.nc, S, F, DW, D2W);
      // (B) Per-bin sums of w_i' J (pixel i into copy i % kCopies) and c1, c2: a scattered loop;
      // each bin's 8 doubles (J padded with two zeros) are added as one vector.
      for (int i = 0; i < n; ++i) {
        const int first = static_cast<int>(F[i]);
        double* bin = bins + (i % kCopies) * copy_size + first * kStride;
        const Vector8 J = {JJ[i],         JJ[m + i],     JJ[2 * m + i], JJ[3 * m + i],
                           JJ[4 * m + i], JJ[5 * m + i], 0.0,           0.0};
        double s1 = 0.0, s2 = 0.0;
        for (int b = 0; b < Kernel::kCount; ++b, bin += kStride) {
          const double d = DW[b * m + i];
          Vector8 acc;
          std::memcpy(&acc, bin, sizeof acc);
          acc += d * J;
          std::memcpy(bin, &acc, sizeof acc);
          s1 += in.lambda[first + b] * d;
          s2 += in.lambda[first + b] * D2W[b * m + i];
        }
        C1[i] = s1;
        C2[i] = s2;
      }
      if constexpr (kTerms != HessianTerms::kProbability) {
        // (C) The coefficients of l_u^T l_u, l_u^T l_v + l_v^T l_u, l_v^T l_v.
        constexpr bool kSecond = kTerms == HessianTerms::kSecondOrderImage;
        RowCoefficients<kSecond>(n, a, GU, GV, C1, C2, kSecond ? in.duu + row : nullptr,
                                 kSecond ? in.duv + row : nullptr, kSecond ? in.dvv + row : nullptr,
                                 AL, BE, GA);
        // (D) Their moments; the padding up to a multiple of 8 has zero weights.
        const int n8 = (n + 7) / 8 * 8;
        std::copy(xs, xs + n, XS);
        std::copy(iz, iz + n, IZ);
        for (int i = n; i < n8; ++i) {
          XS[i] = IZ[i] = 0.0;
          AL[i] = BE[i] = GA[i] = 0.0;
        }
        RowMoments(n8, XS, IZ, AL, BE, GA, moments);
      }
    }
    if constexpr (kTerms != HessianTerms::kProbability) RowHessian(moments, y, fx, fy, &h);
  }
  ReduceCopies(copy_size, bins);
  *hsum = h;
}

// Separable maximum over a (2r + 1)^2 window, clamped at the image edges, in place via tmp.
// Offset by offset over whole runs, so that the loops vectorise.
void MaxFilter(int width, int height, int r, std::vector<float>* data, std::vector<float>* tmp) {
  if (r <= 0) return;
  tmp->resize(data->size());
  float* d = data->data();
  float* t = tmp->data();
  for (int v = 0; v < height; ++v) {
    const float* src = d + static_cast<std::size_t>(v) * width;
    float* dst = t + static_cast<std::size_t>(v) * width;
    std::copy(src, src + width, dst);
    for (int j = 1; j <= r; ++j) {
      // dst[u] = max(dst[u], src[u + j], src[u - j]) where those exist (the clamped index
      // repeats an edge pixel, already in the window).
      for (int u = 0; u + j < width; ++u) dst[u] = std::max(dst[u], src[u + j]);
      for (int u = j; u < width; ++u) dst[u] = std::max(dst[u], src[u - j]);
    }
  }
  for (int v = 0; v < height; ++v) {
    float* dst = d + static_cast<std::size_t>(v) * width;
    const int lo = std::max(0, v - r), hi = std::min(height - 1, v + r);
    std::copy(t + static_cast<std::size_t>(lo) * width,
              t + static_cast<std::size_t>(lo + 1) * width, dst);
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

EntropyEvaluator::EntropyEvaluator(EntropyOptions options)
    : options_(options), filter_([&] {
        CheckOptions(options);
        return options.Gradient();
      }()) {}

namespace {

// s = clamp(a B, 0, Nc - 1) for a row (restrict: see the row kernels of pass 2).
[[gnu::noinline]] void RowBinValues(int n, const float* __restrict b, double a, double top,
                                    double* __restrict s) {
  for (int i = 0; i < n; ++i) s[i] = std::min(std::max(a * static_cast<double>(b[i]), 0.0), top);
}

// The first bin (plus one) and the weights w0..w3 of every pixel of a row, written out per kernel
// (the formulas of Kernel::WeightsD), one restrict pointer per weight so that the loop vectorises.
template <class Kernel>
[[gnu::noinline]] void RowHistogramWeights(int n, const double* __restrict s, double top,
                                           double* __restrict first, double* __restrict w0,
                                           double* __restrict w1, double* __restrict w2,
                                           double* __restrict w3) {
  for (int i = 0; i < n; ++i) {
    if constexpr (Kernel::kCount == 4) {
      constexpr double k6 = 1.0 / 6.0;
      const double i0 = std::min(std::floor(s[i]), top - 1.0);
      const double t = s[i] - i0, t2 = t * t, t3 = t2 * t, u = 1.0 - t;
      first[i] = i0;  // (i0 - 1) + 1
      w0[i] = u * u * u * k6;
      w1[i] = (3.0 * t3 - 6.0 * t2 + 4.0) * k6;
      w2[i] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * k6;
      w3[i] = t3 * k6;
    } else {
      const double c = std::floor(s[i] + 0.5);
      const double t = s[i] - c;
      first[i] = c;  // (c - 1) + 1
      w0[i] = 0.5 * (0.5 - t) * (0.5 - t);
      w1[i] = 0.75 - t * t;
      w2[i] = 0.5 * (0.5 + t) * (0.5 + t);
      w3[i] = 0.0;
    }
  }
}

// Pass 1 over the interior of a blurred frame, into kCopies interleaved copies (see kCopies),
// reduced into the first. Per row: the bin weights of every pixel first (a loop that vectorises),
// then the scattered adds.
template <class Kernel>
void FrameHistogram(const std::vector<float>& smoothed, int w, int h, int border, int nc, double a,
                    std::vector<double>* bins, std::vector<double>* scratch) {
  const std::size_t copy_size = static_cast<std::size_t>(nc + 2) * kStride;
  bins->assign(kCopies * copy_size, 0.0);
  const double top = nc - 1;
  const int n = w - 2 * border;
  scratch->resize(static_cast<std::size_t>(n) * 6);
  double* const W = scratch->data();  // 4 arrays of weights (the quadratic uses 3)
  double* const F = W + 4 * n;        // first bin (as a double, exact)
  double* const S = F + n;            // s = a B in bin units
  for (int v = border; v < h - border; ++v) {
    const float* row = smoothed.data() + static_cast<std::size_t>(v) * w + border;
    RowBinValues(n, row, a, top, S);
    RowHistogramWeights<Kernel>(n, S, top, F, W, W + n, W + 2 * n, W + 3 * n);
    for (int i = 0; i < n; ++i) {
      double* p = bins->data() + (i % kCopies) * copy_size + static_cast<int>(F[i]) * kStride + kP;
      for (int b = 0; b < Kernel::kCount; ++b) p[b * kStride] += W[b * n + i];
    }
  }
  ReduceCopies(copy_size, bins->data());
}

}  // namespace

double EntropyEvaluator::Entropy(const render::Frame& frame) {
  const int w = frame.width, h = frame.height, border = options_.Border(), nc = options_.bins;
  AT_CHECK(frame.luminance.size() == frame.pixels());
  AT_CHECK_MSG(2 * border < std::min(w, h), "entropy border leaves no pixel");
  filter_.Blur(frame.luminance.data(), w, h, &gradients_.smoothed);
  if (options_.spline == SplineOrder::kQuadratic) {
    FrameHistogram<QuadraticKernel>(gradients_.smoothed, w, h, border, nc, options_.BinScale(),
                                    &bins_, &row_);
  } else {
    FrameHistogram<CubicKernel>(gradients_.smoothed, w, h, border, nc, options_.BinScale(), &bins_,
                                &row_);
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
  AT_CHECK_MSG(w == intrinsics.width && h == intrinsics.height,
               "frame and intrinsics differ in size");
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
  if (quadratic)
    FrameHistogram<QuadraticKernel>(gradients_.smoothed, w, h, border, nc, a, &bins_, &row_);
  else
    FrameHistogram<CubicKernel>(gradients_.smoothed, w, h, border, nc, a, &bins_, &row_);
  LogTerms(bins_, nc, n, &log_terms_);
  // Pass 2 adds the per-bin sums of w' J into the copies: clear copies 1.. (copy 0 keeps the
  // counts N P_i of pass 1 in its slot kP, which pass 2 adds 0 to).
  const std::size_t copy_size = static_cast<std::size_t>(nc + 2) * kStride;
  std::fill(bins_.begin() + copy_size, bins_.end(), 0.0);
  // Pass 2: dP_i per bin and the per-pixel Hessian sum.
  const bool second = options_.hessian == HessianTerms::kSecondOrderImage;
  const FrameInputs in{gradients_.smoothed.data(),
                       gradients_.du.data(),
                       gradients_.dv.data(),
                       second ? gradients_.duu.data() : nullptr,
                       second ? gradients_.duv.data() : nullptr,
                       second ? gradients_.dvv.data() : nullptr,
                       inv_depth_.data(),
                       x_of_u_.data(),
                       y_of_v_.data(),
                       log_terms_.data(),
                       w,
                       h,
                       border,
                       nc,
                       a,
                       intrinsics.fx,
                       intrinsics.fy};
  Matrix6d hess_sum = Matrix6d::Zero();
  using T = HessianTerms;
  switch (options_.hessian) {
    case T::kProbability:
      if (quadratic)
        FrameSums<QuadraticKernel, T::kProbability>(in, &row_, bins_.data(), &hess_sum);
      else
        FrameSums<CubicKernel, T::kProbability>(in, &row_, bins_.data(), &hess_sum);
      break;
    case T::kFirstOrderImage:
      if (quadratic)
        FrameSums<QuadraticKernel, T::kFirstOrderImage>(in, &row_, bins_.data(), &hess_sum);
      else
        FrameSums<CubicKernel, T::kFirstOrderImage>(in, &row_, bins_.data(), &hess_sum);
      break;
    case T::kSecondOrderImage:
      if (quadratic)
        FrameSums<QuadraticKernel, T::kSecondOrderImage>(in, &row_, bins_.data(), &hess_sum);
      else
        FrameSums<CubicKernel, T::kSecondOrderImage>(in, &row_, bins_.data(), &hess_sum);
      break;
  }
  double hsum[kTriangle];
  int t = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) hsum[t++] = hess_sum(i, j);  // FrameSums fills the upper triangle
  }
  Combine(bins_, nc, n, true, options_.hessian == T::kProbability ? nullptr : hsum, result);
}

void EntropyEvaluator::Evaluate(const render::Frame& frame, const Intrinsics& intrinsics,
                                const TwistFromQDot& J_xi_q, EntropyResult* result) {
  Evaluate(frame, intrinsics, result);
  ChainToPose5(J_xi_q, result);
}

}  // namespace autotour::features
