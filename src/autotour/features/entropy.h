#pragma once

// Photometric entropy of a rendered view and its derivatives with respect to the camera pose
// (paper Sec. 2.1-2.2, Eq. 1-2, 7-12, and Eq. 21-22 for the 5 operational DOF). docs/entropy.md
// has the derivations, the measurements behind the defaults and the timing.
//
// Histogram (Eq. 2). The luminance B (grey levels 0..255, after the Gaussian pre-blur of
// image_gradient.h) is scaled to bin units s = a B, a = (Nc - 1)/255 (as ViSP's MI tracker), so
// s is in [0, Nc - 1]. With the B-spline kernel phi (quadratic: support |t| < 3/2, C^1; cubic:
// support |t| < 2, C^2),
//     P_i = 1/N sum_u phi(i - s_u),          i = -1, 0, ..., Nc                       (Eq. 2)
// over the N pixels used (the image minus a border). The kernel spreads a value over 3 (quadratic)
// or 4 (cubic) neighbouring bins, so the histogram has Nc + 2 bins, -1 and Nc catching the spill
// of the extreme values; B-splines are a partition of unity, sum_i P_i = 1 exactly.
//     E = -sum_i P_i log2 P_i      (bits, 0 log 0 = 0)                                 (Eq. 1)
// Because of the spreading, a constant image does not have E = 0: its E is the entropy of the
// kernel's weights (1.061 bits quadratic, 1.252 bits cubic, value at a bin centre).
//
// Sign of the image derivative (the camera convention of camera/pose5.h). Under the twist
// xi = [v, w] (camera frame) a static point moves in the image as du/dt = L_u xi (L_u =
// InteractionMatrixUV at the pixel's depth, Eq. 9-10) and keeps its intensity, so after dt the
// pixel u shows what was at u - L_u xi dt:
//     I_new(u) = I_old(u - L_u xi dt)   =>   dI(u)/dxi = -nabla I(u) L_u = -L_I(u),
// the minus sign of photometric visual servoing (Collewet & Marchand's L_I = -nabla I L_x). The
// paper's Eq. 8 is written with +nabla I L_u; with L_u in ViSP's convention that is the derivative
// for the opposite sign of xi, and the re-rendered finite differences of entropy_test.cc confirm
// the minus sign used here. In bin units, per pixel: J_u = ds_u/dxi = -a nabla B(u) L_u (1 x 6).
// To second order (same argument, the pixel u showing the old image at the point's old position
// p(xi) = u - L_u xi + O(xi^2)): d2 s_u/dxi2 = a L_u^T nabla^2 B(u) L_u + a nabla B . d2p/dxi2.
//
// Derivatives (Eq. 7-8, 11-12), with w_i(s) = phi(i - s) and its s-derivatives w_i', w_i''
// (w_i' = -phi'(i - s), w_i'' = phi''(i - s): the phi', phi'' of Eq. 8 and 12):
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
// Accumulation (speed): two passes over the pixels, no allocation inside. Pass 1 builds the
// histogram, hence lambda_i = 1 + ln P_i. Pass 2 adds, per bin i, sum_u w_i'(s_u) J_u (6: dP_i,
// for the gradient and the first sum of Eq. 11), and, per pixel, the second sum of Eq. 11
// collapsed to scalar weights c1_u = sum_i lambda_i w_i'(s_u), c2_u = sum_i lambda_i w_i''(s_u):
//     sum_i lambda_i d2P_i/dxi2 = 1/N sum_u [ c2_u J_u^T J_u + c1_u d2s_u/dxi2 ],
// and since J_u = -a (B_u l_u + B_v l_v) and d2s_u = a (B_uu l_u^T l_u + B_uv (l_u^T l_v +
// l_v^T l_u) + B_vv l_v^T l_v) (l_u, l_v the rows of L_u), their sum is one symmetric matrix
// alpha l_u^T l_u + beta (l_u^T l_v + l_v^T l_u) + gamma l_v^T l_v (21 entries) per pixel.
//
// Depth for L_u: the pixel's rendered depth, background +inf (the translational columns of L_u
// vanish, DESIGN.md). Near a depth edge, the intensity gradient of the blurred image belongs to
// the edge, which moves with the nearer surface; L_u uses the nearest depth within
// occluder_radius pixels.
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

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/camera/se3.h"
#include "autotour/core/enum_names.h"
#include "autotour/features/image_gradient.h"
#include "autotour/render/frame.h"

namespace autotour::features {

using Matrix5d = Eigen::Matrix<double, 5, 5>;
// d(twist)/d(q): the robot Jacobian cJc of CameraTwistFromQDot (6 x 5, columns in q order).
using TwistFromQDot = Eigen::Matrix<double, 6, 5>;

// The B-spline kernel phi of the histogram (Eq. 2), by polynomial degree. kQuadratic is the
// paper's "second order B-spline" and ViSP's BSPLINE_THIRD_ORDER (ViSP counts coefficients).
enum class SplineOrder { kQuadratic = 2, kCubic = 3 };

// Names of the splines (config "entropy.spline", probe --spline; core/enum_names.h).
inline constexpr EnumName<SplineOrder> kSplineOrderNames[] = {{SplineOrder::kQuadratic, "quadratic"},
                                                              {SplineOrder::kCubic, "cubic"}};
// Name of a spline ("quadratic", "cubic").
const char* ToString(SplineOrder order);
inline std::optional<SplineOrder> ParseSplineOrder(std::string_view name) { return ValueOf(kSplineOrderNames, name); }

// phi(t) (centred B-spline of the degree `order`, integral 1, support |t| < (degree + 1)/2).
double BSpline(SplineOrder order, double t);
// phi'(t) = d phi / dt.
double BSplineDerivative(SplineOrder order, double t);
// phi''(t) (for the quadratic, piecewise constant: -2 for |t| < 1/2, 1 for 1/2 < |t| < 3/2).
double BSplineSecondDerivative(SplineOrder order, double t);

// Which terms of Eq. 11-12 the Hessian keeps (see the top of this file).
enum class HessianTerms {
  kProbability,       // sum_i dP_i^T dP_i / P_i only: positive semi-definite
  kFirstOrderImage,   // Eq. 11 with Eq. 12 minus the phi' H_I term
  kSecondOrderImage,  // Eq. 11 with Eq. 12, H_I reduced to L_u^T nabla^2 I L_u (default)
};

// Names of the Hessian choices (config "entropy.hessian", probe --hessian; core/enum_names.h).
inline constexpr EnumName<HessianTerms> kHessianTermsNames[] = {
    {HessianTerms::kProbability, "probability"},
    {HessianTerms::kFirstOrderImage, "first-order-image"},
    {HessianTerms::kSecondOrderImage, "second-order-image"}};
// Name of a Hessian choice ("probability", "first-order-image", "second-order-image").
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

// Evaluates the entropy of rendered pinhole views and its derivatives, reusing its buffers (one
// evaluator per thread; not thread-safe).
class EntropyEvaluator {
 public:
  // Throws InputError(why, "entropy options") when options.Check fails.
  explicit EntropyEvaluator(EntropyOptions options = {});

  // E only (blur, border, spline histogram): the function the derivatives below differentiate.
  double Entropy(const render::Frame& frame);

  // E, grad6 and hess6 of a pinhole frame rendered with `intrinsics` (sizes must match; the
  // frame needs luminance and depth). grad5/hess5 are left zero.
  void Evaluate(const render::Frame& frame, const Intrinsics& intrinsics, EntropyResult* result);

  // As above, then ChainToPose5(J_xi_q) (J_xi_q = CameraTwistFromQDot(q, camera frame)).
  void Evaluate(const render::Frame& frame, const Intrinsics& intrinsics,
                const TwistFromQDot& J_xi_q, EntropyResult* result);

  const EntropyOptions& options() const { return options_; }
  // The blurred image and its derivatives of the last Evaluate (for inspection and plots).
  const ImageGradients& gradients() const { return gradients_; }

 private:
  EntropyOptions options_;
  ImageGradientFilter filter_;
  ImageGradients gradients_;
  std::vector<float> inv_depth_;         // 1/Z per pixel (0 on background), then window-maximised
  std::vector<float> inv_depth_tmp_;     // separable max filter pass
  std::vector<double> x_of_u_, y_of_v_;  // normalised image coordinates of columns and rows
  std::vector<double> bins_;             // per-bin sums, in interleaved copies (see entropy.cc)
  std::vector<double> row_;              // one row of per-pixel arrays (pass 2)
  std::vector<double> log_terms_;        // lambda_i = 1 + ln P_i per bin
};

}  // namespace autotour::features
