#include "autotour/features/entropy.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "autotour/core/error.h"
#include "autotour/features/max_filter.h"

namespace autotour::features {
namespace {

using entropy_sums::kP;
using entropy_sums::kStride;
using entropy_sums::kTriangle;

// The two passes below hold 512-bit vectors (GCC's vector extension): one zmm register each with
// AVX-512, two ymm with AVX2, where RowMoments' 15 accumulators no longer fit the 16 registers
// and the bins' vectors are assembled through the stack (2.8x slower in entropy_bench at
// x86-64-v3 than at -march=native on an AVX-512 CPU). So on x86-64 GCC, when the baseline is
// below AVX-512, they are compiled twice (target_clones) and the CPU picks at load time. The
// arithmetic is the same lane for lane in both clones (no FP contraction in ISO C++ mode), so the
// results are the same bits whichever runs. Clones hold no Eigen vector code of their own
// (Eigen's kernels are chosen by preprocessor macros, which a target attribute does not set).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__AVX512F__)
#define AUTOTOUR_AVX512_CLONES __attribute__((target_clones("avx512f", "default")))
#else
#define AUTOTOUR_AVX512_CLONES
#endif

// One bin's sums (entropy_sums::kStride doubles) as a vector (GCC/Clang vector extension: one
// 512-bit or two 256-bit adds).
typedef double Vector8 __attribute__((vector_size(64)));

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
[[gnu::noinline]] AUTOTOUR_AVX512_CLONES void RowMoments(int n, const double* __restrict x_of_u,
                                                         const double* __restrict inv_z,
                                                         const double* __restrict alpha,
                                                         const double* __restrict beta,
                                                         const double* __restrict gamma,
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
AUTOTOUR_AVX512_CLONES void FrameSums(const FrameInputs& in, std::vector<double>* scratch,
                                      double* bins, Matrix6d* hsum) {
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

}  // namespace

EntropyEvaluator::EntropyEvaluator(EntropyOptions options)
    : options_(options), filter_([&] {
        entropy_sums::CheckOptions(options);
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
  entropy_sums::LogTerms(bins_, nc, n, &log_terms_);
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
  entropy_sums::Combine(bins_, nc, n, true, options_.hessian == T::kProbability ? nullptr : hsum,
                        result);
}

void EntropyEvaluator::Evaluate(const render::Frame& frame, const Intrinsics& intrinsics,
                                const TwistFromQDot& J_xi_q, EntropyResult* result) {
  Evaluate(frame, intrinsics, result);
  ChainToPose5(J_xi_q, result);
}

}  // namespace autotour::features
