#pragma once

// The entropy model: from the spline histogram of an image to its entropy and the derivatives of
// -E with respect to a camera twist (paper Sec. 2.1-2.2, Eq. 1-2, 7-8, 11-12, and Eq. 21-22 for
// the 5 operational DOF), given per-pixel image derivatives. EntropyEvaluator (entropy.h) feeds it
// rendered views; EntropyOfImageModel below feeds it given derivatives. docs/entropy.md has the
// derivations, the measurements behind the defaults and the timing.
//
// Histogram (Eq. 2). The luminance B (grey levels 0..255, after the Gaussian pre-blur of
// image_gradient.h) is scaled to bin units s = a B, a = (Nc - 1)/255 (as ViSP's MI tracker), so
// s is in [0, Nc - 1]. With the B-spline kernel phi (bspline.h; quadratic: support |t| < 3/2,
// C^1; cubic: support |t| < 2, C^2),
//     P_i = 1/N sum_u phi(i - s_u),          i = -1, 0, ..., Nc                       (Eq. 2)
// over the N pixels used (the image minus a border). The kernel spreads a value over 3 (quadratic)
// or 4 (cubic) neighbouring bins, so the histogram has Nc + 2 bins, -1 and Nc catching the spill
// of the extreme values; B-splines are a partition of unity, sum_i P_i = 1 exactly.
//     E = -sum_i P_i log2 P_i      (bits, 0 log 0 = 0)                                 (Eq. 1)
// Because of the spreading, a constant image does not have E = 0: its E is the entropy of the
// kernel's weights (1.061 bits quadratic, 1.252 bits cubic, value at a bin centre).
//
// Derivatives (Eq. 7-8, 11-12), with w_i(s) = phi(i - s) and its s-derivatives w_i', w_i''
// (w_i' = -phi'(i - s), w_i'' = phi''(i - s): the phi', phi'' of Eq. 8 and 12) and, per pixel,
// J_u = ds_u/dxi = a dI_u/dxi (1 x 6; for a rendered view, entropy.h gives dI_u/dxi):
//     dP_i/dxi     = 1/N sum_u w_i'(s_u) J_u                                          (Eq. 8)
//     d2P_i/dxi2   = 1/N sum_u [ w_i''(s_u) J_u^T J_u + w_i'(s_u) d2s_u/dxi2 ]        (Eq. 12)
//     d(-E)/dxi    = 1/ln2 sum_i (1 + ln P_i) dP_i/dxi                                (Eq. 7)
//     d2(-E)/dxi2  = 1/ln2 sum_i [ dP_i/dxi^T dP_i/dxi / P_i + (1 + ln P_i) d2P_i/dxi2 ] (Eq. 11)
//
// Hessian terms kept (HessianTerms), measured in docs/entropy.md against finite differences of
// the gradient over re-rendered views:
//   kSecondOrderImage (default): both sums of Eq. 11, and in Eq. 12 the phi'' L_I^T L_I term and
//     the image part L_u^T nabla^2 I L_u of the paper's H_I; it drops nabla I . d2p/dxi2 (the
//     paper's nabla_u I H_u + nabla_v I H_v: the curvature of the pixel motion itself, which
//     needs the depth gradient for the translations, ~ feature size / focal length relative to
//     the image term). Why the image term matters: for an image translation the two terms of
//     Eq. 12 cancel up to boundary terms (sum_u d2/du2 phi(s(u)) telescopes), and each alone is
//     one to two orders of magnitude larger than their sum.
//   kFirstOrderImage: Eq. 12 without H_I (ViSP's MI default, HESSIAN_0): the exact Hessian of
//     the entropy of the first-order image model I(xi) = I + dI/dxi xi; it measured 9-130x too
//     large on rendered views (the uncancelled phi'' term), the default 1-20x.
//   kProbability: the first sum of Eq. 11 only, positive semi-definite (ViSP's
//     HESSIAN_NONSECOND): a metric for gradient-like steps, not a curvature.
//
// Accumulation: two passes over the pixels. Pass 1 builds the histogram, hence
// lambda_i = 1 + ln P_i (LogTerms). Pass 2 adds, per bin i, sum_u w_i'(s_u) J_u (6: dP_i, for the
// gradient and the first sum of Eq. 11), and, per pixel, the second sum of Eq. 11 collapsed to
// scalar weights c1_u = sum_i lambda_i w_i'(s_u), c2_u = sum_i lambda_i w_i''(s_u):
//     sum_i lambda_i d2P_i/dxi2 = 1/N sum_u [ c2_u J_u^T J_u + c1_u d2s_u/dxi2 ].
// Combine turns the per-bin sums and that per-pixel sum into E, Eq. 7 and Eq. 11.
//
// 5 DOF (Eq. 21-22): with J = cJc = CameraTwistFromQDot(q) (CamFromWorld(q + dq) ~
// Exp(J dq)^-1 CamFromWorld(q)),
//     d(-E)/dq = J^T d(-E)/dxi,        d2(-E)/dq2 = J^T d2(-E)/dxi2 J,
// the second dropping sum_k d(-E)/dxi_k d2xi_k/dq2 (the curvature of the pan/tilt
// parametrisation), which vanishes where the gradient does.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/camera/se3.h"
#include "autotour/core/enum_names.h"
#include "autotour/features/bspline.h"
#include "autotour/features/image_gradient.h"

namespace autotour::features {

using Matrix5d = Eigen::Matrix<double, 5, 5>;
// d(twist)/d(q): the robot Jacobian cJc of CameraTwistFromQDot (6 x 5, columns in q order).
using TwistFromQDot = Eigen::Matrix<double, 6, 5>;

// Which terms of Eq. 11-12 the Hessian keeps (see the top of this file).
enum class HessianTerms {
  kProbability,       // sum_i dP_i^T dP_i / P_i only: positive semi-definite
  kFirstOrderImage,   // Eq. 11 with Eq. 12 minus the phi' H_I term
  kSecondOrderImage,  // Eq. 11 with Eq. 12, H_I reduced to L_u^T nabla^2 I L_u (default)
};

// Name of a Hessian choice ("probability", "first-order-image", "second-order-image").
// Names of the Hessian choices (config "entropy.hessian", probe --hessian; core/enum_names.h).
inline constexpr EnumName<HessianTerms> kHessianTermsNames[] = {
    {HessianTerms::kProbability, "probability"},
    {HessianTerms::kFirstOrderImage, "first-order-image"},
    {HessianTerms::kSecondOrderImage, "second-order-image"}};
const char* ToString(HessianTerms terms);
inline std::optional<HessianTerms> ParseHessianTerms(std::string_view name) {
  return ValueOf(kHessianTermsNames, name);
}

struct EntropyOptions {
  // Nc: number of histogram bins over 0..255 (Eq. 2), in [2, 256]. ViSP's MI uses 8. 16: a
  // high-contrast edge (white background against a dark surface) spans fewer bins per pixel than
  // with 32, whose analytic gradient then loses the re-rendered one (pan sweep correlation 0.05
  // against 0.89 at 16, docs/entropy.md), while 8 bins blunt the texture (single-view cosines
  // down to 0.87).
  int bins = 16;
  // Histogram kernel. Cubic (C^2, its Hessian term continuous in the image): the quadratic
  // (C^1) reversed the gradient on one measured view at 32 bins, and is slightly worse at 16.
  SplineOrder spline = SplineOrder::kCubic;
  // Gaussian pre-blur of the luminance, pixels (0 = none), applied before both the histogram and
  // the gradient, and the derivative stencil (image_gradient.h). sigma = 2: at 1 the analytic
  // gradient loses the re-rendered one on silhouettes and on the scans' translations; at 0 it
  // points the wrong way (splat edges).
  double blur_sigma = 2.0;
  GradientFilter filter = GradientFilter::kGaussianDerivative;
  // Hessian terms (see the top of this file).
  HessianTerms hessian = HessianTerms::kSecondOrderImage;
  // Pixels left out at each image side (histogram and derivatives), -1 = the blur kernel's
  // radius max(1, ceil(3 sigma)): there the blur and the gradient see the clamped image edge, not
  // the scene beyond it. 2 border < min(width, height).
  int border = -1;
  // L_u uses the nearest depth within this many pixels (square window), 0 = the pixel's own,
  // -1 = ceil(2 blur_sigma). The blurred image of an occlusion edge (a silhouette against the
  // white background, or a near surface over a far one) spreads ~2 sigma to each side and moves
  // with the nearer surface.
  int occluder_radius = -1;

  // True when usable (bins in [2, 256], sigma in [0, 10], border >= -1, occluder_radius in
  // [-1, 16]); otherwise false with the reason in *why.
  bool Check(std::string* why) const;
  // a = (Nc - 1)/255: bin units per grey level.
  double BinScale() const { return (bins - 1) / 255.0; }
  // The border and the occluder radius in pixels after resolving -1.
  int Border() const;
  int OccluderRadius() const;
  // The gradient options implied (blur_sigma, filter, second derivatives if the Hessian needs
  // them).
  GradientOptions Gradient() const {
    return {blur_sigma, filter, hessian == HessianTerms::kSecondOrderImage};
  }
};

// Entropy and its derivatives at one view. grad/hess are of -E (what Eq. 6 and 17 minimise),
// in bits per unit twist ([v, w] in the camera frame: scene units, radians) and per unit q
// (q = (tx, ty, tz, pan, tilt): scene units, radians).
struct EntropyResult {
  double entropy = 0.0;     // E (Eq. 1), bits, of the pre-blurred image over the used pixels
  std::int64_t pixels = 0;  // N: pixels used
  // P_i of Eq. 2 for i = -1 .. Nc: histogram[i + 1] (Nc + 2 entries, sum 1).
  std::vector<double> histogram;
  Vector6d grad6 = Vector6d::Zero();  // d(-E)/dxi (Eq. 7)
  Matrix6d hess6 = Matrix6d::Zero();  // d2(-E)/dxi2 (Eq. 11, the terms of options.hessian)
  Vector5d grad5 = Vector5d::Zero();  // d(-E)/dq = cJc^T grad6 (set by the 5-DOF overloads)
  Matrix5d hess5 = Matrix5d::Zero();  // cJc^T hess6 cJc
};

// E = -sum p log2 p of a normalised histogram (Eq. 1), bits; zero entries contribute 0.
double HistogramEntropy(std::span<const double> p);

// The spline-histogram entropy (Eq. 1-2) of raw intensities (grey levels, clamped to 0..255),
// every sample used, no blur (options.bins and options.spline only). Fills *histogram (Nc + 2
// entries, see EntropyResult) when given.
double SplineEntropy(std::span<const double> intensity, const EntropyOptions& options,
                     std::vector<double>* histogram = nullptr);

// As SplineEntropy, and writes dE/dI_u for every sample (bits per grey level; dE_dI.size() ==
// intensity.size()): dE/dI_u = -a/(N ln2) sum_i (1 + ln P_i) w_i'(s_u).
double SplineEntropyGradient(std::span<const double> intensity, const EntropyOptions& options,
                             std::span<double> dE_dI);

// E and the derivatives of -E at xi = 0 of the image model I_u(xi) = I_u + dI_dxi[u] xi +
// 1/2 xi^T d2I_dxi2[u] xi (raw intensities, every sample used, no blur; grey levels per unit
// twist and per unit twist squared): the same accumulation as EntropyEvaluator, on given
// per-pixel image derivatives. d2I_dxi2 may be empty (a first-order model). The Hessian holds the
// terms of options.hessian (kSecondOrderImage uses d2I_dxi2); with all the model's terms it is
// the exact Hessian of the model's entropy.
EntropyResult EntropyOfImageModel(std::span<const double> intensity,
                                  std::span<const Vector6d> dI_dxi,
                                  std::span<const Matrix6d> d2I_dxi2,
                                  const EntropyOptions& options);

// Sets grad5 = J^T grad6 and hess5 = J^T hess6 J (Eq. 22's chain rule; J = cJc, see the top).
void ChainToPose5(const TwistFromQDot& J_xi_q, EntropyResult* result);

namespace entropy_sums {

// The accumulation shared by the image model (entropy_model.cc) and EntropyEvaluator
// (entropy.cc): the layout of the per-bin sums, pass 1's log terms and the final combination.

// Per-bin sums, kStride doubles per bin (bin i at offset (i + 1) * kStride):
//   [0, 6)  sum_u w_i'(s_u) J_u      (N dP_i/dxi, Eq. 8; pass 2)
//   [6]     sum_u w_i(s_u)           (N P_i, Eq. 2; pass 1)
//   [7]     padding (the 8-wide loop of pass 2 adds 0 there: J[6] = J[7] = 0)
constexpr int kStride = 8;
constexpr int kP = 6;
// The per-pixel Hessian sum: the upper triangle of a symmetric 6 x 6, row by row (21 entries).
constexpr int kTriangle = 21;

// lambda_i = 1 + ln P_i (0 for empty bins, whose sums are 0 too) from pass 1's counts.
void LogTerms(const std::vector<double>& bins, int nc, std::int64_t n, std::vector<double>* lambda);

// E (and, with derivatives, Eq. 7 and 11) from the per-bin sums and the per-pixel Hessian sum
// `hsum` (upper triangle of sum_u [c2 J^T J + c1 d2s/dxi2], or null for kProbability).
void Combine(const std::vector<double>& bins, int nc, std::int64_t n, bool derivatives,
             const double* hsum, EntropyResult* r);

// Throws InputError(why, "entropy options") when options.Check fails.
void CheckOptions(const EntropyOptions& options);

}  // namespace entropy_sums

}  // namespace autotour::features
