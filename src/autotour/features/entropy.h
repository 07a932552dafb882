#pragma once

// Photometric entropy of a rendered view and its derivatives with respect to the camera pose
// (paper Sec. 2.1-2.2, Eq. 1-2, 7-12, and Eq. 21-22 for the 5 operational DOF): EntropyEvaluator
// turns a rendered frame into the per-pixel image derivatives that the entropy model consumes.
// The model itself (histogram Eq. 2, entropy Eq. 1, derivatives Eq. 7-8, 11-12, the Hessian terms
// kept, the 5-DOF chain rule Eq. 21-22) is in entropy_model.h, the B-spline kernel in bspline.h;
// this header includes both, so that its users see the whole interface. docs/entropy.md has the
// derivations, the measurements behind the defaults and the timing.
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
// Accumulation (speed): the two passes of entropy_model.h, no allocation inside. Pass 1 builds
// the histogram, hence lambda_i = 1 + ln P_i. Pass 2 adds, per bin i, sum_u w_i'(s_u) J_u (6:
// dP_i, for the gradient and the first sum of Eq. 11), and, per pixel, the second sum of Eq. 11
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

#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/features/bspline.h"
#include "autotour/features/entropy_model.h"
#include "autotour/features/image_gradient.h"
#include "autotour/render/frame.h"

namespace autotour::features {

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
