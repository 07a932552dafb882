#include "autotour/features/entropy.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/error.h"
#include "autotour/features/entropy_test_views.h"
#include "autotour/io/image_io.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/splat_renderer.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::features {
namespace {

using entropy_views::Cosine;
using entropy_views::Format;
using entropy_views::HessianAgreement;
using entropy_views::kFiniteDiffPixels;
using entropy_views::kPlanePose;
using entropy_views::kPlanePose2;
using entropy_views::LoadScene;
using entropy_views::Plane;
using entropy_views::Scene;
using entropy_views::Steps;
using entropy_views::StepScaledCosine;
using entropy_views::StepsFor;
using entropy_views::ViewProbe;
using testing::EigenNear;
using testing::NumericJacobian;
using testing::TestRng;

const SplineOrder kOrders[] = {SplineOrder::kQuadratic, SplineOrder::kCubic};

EntropyOptions WithSpline(SplineOrder order, int bins = 32) {
  EntropyOptions o;
  o.spline = order;
  o.bins = bins;
  return o;
}

// Random intensities in [lo, hi] grey levels.
std::vector<double> RandomIntensities(std::size_t n, double lo = 10.0, double hi = 245.0) {
  std::uniform_real_distribution<double> d(lo, hi);
  std::vector<double> v(n);
  for (double& x : v) x = d(TestRng());
  return v;
}

// max |a - e| <= tol * max |e|: relative to the size of the expected vector.
::testing::AssertionResult RelativelyNear(const Eigen::MatrixXd& actual,
                                          const Eigen::MatrixXd& expected, double tol) {
  const double scale = expected.cwiseAbs().maxCoeff();
  const double diff = (actual - expected).cwiseAbs().maxCoeff();
  if (diff <= tol * scale) return ::testing::AssertionSuccess();
  Eigen::IOFormat fmt(10, 0, ", ", "\n", "[", "]");
  return ::testing::AssertionFailure()
         << "\nexpected:\n"
         << expected.format(fmt) << "\nactual:\n"
         << actual.format(fmt) << "\nmax |diff| " << diff << " > " << tol << " * " << scale;
}

// ---------------------------------------------------------------------------------------------
// The kernel and the histogram.

TEST(BSpline, PartitionOfUnityAndDerivativesMatchFiniteDiff) {
  for (const SplineOrder order : kOrders) {
    for (double s = 0.03; s < 1.0; s += 0.0625) {  // off the knots (phi'' jumps there)
      double sum = 0.0, dsum = 0.0, d2sum = 0.0;
      for (int i = -3; i <= 3; ++i) {
        sum += BSpline(order, i - s);
        dsum += BSplineDerivative(order, i - s);
        d2sum += BSplineSecondDerivative(order, i - s);
      }
      EXPECT_NEAR(sum, 1.0, 1e-15) << ToString(order) << " s " << s;
      EXPECT_NEAR(dsum, 0.0, 1e-15);
      EXPECT_NEAR(d2sum, 0.0, 1e-15);
    }
    // Derivatives against central differences, away from the knots (where phi'' jumps for the
    // quadratic).
    const double h = 1e-6;
    for (double t = -2.3; t < 2.3; t += 0.1037) {
      const double fd1 = (BSpline(order, t + h) - BSpline(order, t - h)) / (2 * h);
      const double fd2 =
          (BSplineDerivative(order, t + h) - BSplineDerivative(order, t - h)) / (2 * h);
      EXPECT_NEAR(BSplineDerivative(order, t), fd1, 1e-8) << ToString(order) << " t " << t;
      EXPECT_NEAR(BSplineSecondDerivative(order, t), fd2, 1e-7) << ToString(order) << " t " << t;
    }
  }
  EXPECT_DOUBLE_EQ(BSpline(SplineOrder::kQuadratic, 0.0), 0.75);
  EXPECT_DOUBLE_EQ(BSpline(SplineOrder::kCubic, 0.0), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(BSpline(SplineOrder::kCubic, 1.0), 1.0 / 6.0);
  EXPECT_EQ(BSpline(SplineOrder::kQuadratic, 1.5), 0.0);
  EXPECT_EQ(BSpline(SplineOrder::kCubic, 2.0), 0.0);
}

TEST(HistogramEntropy, OneHotIsZeroAndUniformIsLog2Bins) {
  for (const int nc : {2, 8, 32, 256}) {
    std::vector<double> one_hot(nc, 0.0);
    one_hot[nc / 2] = 1.0;
    EXPECT_EQ(HistogramEntropy(one_hot), 0.0);
    const std::vector<double> uniform(nc, 1.0 / nc);
    EXPECT_NEAR(HistogramEntropy(uniform), std::log2(nc), 1e-12) << nc;
  }
}

TEST(SplineEntropy, ConstantImageHasTheEntropyOfTheKernelWeights) {
  // A constant image is a one-hot histogram spread by the kernel: at a bin centre (grey level
  // 255 k / (Nc - 1)) E is -sum phi(j) log2 phi(j), not 0 (0 only for a plain histogram, above).
  const std::vector<double> image(500, 255.0 * 9 / 31);  // bin 9 of 32
  EXPECT_NEAR(SplineEntropy(image, WithSpline(SplineOrder::kQuadratic)),
              -(0.75 * std::log2(0.75) + 2 * 0.125 * std::log2(0.125)), 1e-6);  // 1.0613 bits
  EXPECT_NEAR(SplineEntropy(image, WithSpline(SplineOrder::kCubic)),
              -(2.0 / 3 * std::log2(2.0 / 3) + 2.0 / 6 * std::log2(1.0 / 6)), 1e-6);  // 1.2516 bits
  // Half-way between two bins the quadratic spreads it evenly over two bins: exactly 1 bit.
  const std::vector<double> half(500, 255.0 * 9.5 / 31);
  EXPECT_NEAR(SplineEntropy(half, WithSpline(SplineOrder::kQuadratic)), 1.0, 1e-5);
}

TEST(SplineEntropy, UniformHistogramIsAboutLog2Bins) {
  for (const SplineOrder order : kOrders) {
    for (const int nc : {8, 32, 64}) {
      // Equally many pixels at every bin centre: the interior bins get exactly 1/Nc, the kernel
      // spills phi(1)/Nc into bins -1 and Nc, so E exceeds log2(Nc) by a small edge term.
      std::vector<double> image;
      for (int k = 0; k < nc; ++k) image.insert(image.end(), 10, 255.0 * k / (nc - 1));
      std::vector<double> hist;
      const double e = SplineEntropy(image, WithSpline(order, nc), &hist);
      ASSERT_EQ(hist.size(), static_cast<std::size_t>(nc + 2));
      for (int i = 2; i < nc; ++i) EXPECT_NEAR(hist[i], 1.0 / nc, 1e-12) << i;
      const double spill = order == SplineOrder::kQuadratic ? 0.125 : 1.0 / 6.0;
      EXPECT_NEAR(hist[0], spill / nc, 1e-12);
      EXPECT_NEAR(hist[nc + 1], spill / nc, 1e-12);
      EXPECT_GT(e, std::log2(nc));
      EXPECT_LT(e - std::log2(nc), 2.5 / nc) << ToString(order) << " " << nc;  // 0.08 bits at 32
      double sum = 0.0;
      for (const double p : hist) sum += p;
      EXPECT_NEAR(sum, 1.0, 1e-12);
    }
  }
}

TEST(SplineEntropy, IntensityGradientMatchesFiniteDiff) {
  // dE/dI_u for every pixel against central differences of E: 1e-6 relative (to the largest
  // component), both kernels, few and many bins. Step 1e-4 grey levels: truncation ~(a h)^2 ~
  // 1e-10 relative, rounding ~1e-16 E / h ~ 1e-11 against derivatives of ~1e-3. For the quadratic
  // kernel, whose phi'' jumps at the half-integers, values within 1e-3 bin of a knot are avoided
  // (a difference across a knot is only first-order accurate).
  const double h = 1e-4;
  for (const SplineOrder order : kOrders) {
    for (const int nc : {8, 32, 64}) {
      const EntropyOptions o = WithSpline(order, nc);
      std::vector<double> image = RandomIntensities(256);
      for (double& v : image) {
        const double s = v * o.BinScale();
        if (order == SplineOrder::kQuadratic && std::abs(s - std::floor(s) - 0.5) < 1e-3) v += 0.01;
      }
      std::vector<double> dE_dI(image.size());
      SplineEntropyGradient(image, o, dE_dI);
      const Eigen::VectorXd analytic = Eigen::Map<Eigen::VectorXd>(dE_dI.data(), dE_dI.size());
      Eigen::VectorXd fd(image.size());
      for (std::size_t k = 0; k < image.size(); ++k) {
        const double saved = image[k];
        image[k] = saved + h;
        const double ep = SplineEntropy(image, o);
        image[k] = saved - h;
        const double em = SplineEntropy(image, o);
        image[k] = saved;
        fd[k] = (ep - em) / (2 * h);
      }
      EXPECT_TRUE(RelativelyNear(analytic, fd, 1e-6)) << ToString(order) << " bins " << nc;
    }
  }
}

// An image model I_u(xi) = I_u + J_u xi + 1/2 xi^T H_u xi (H empty: first order).
struct ImageModel {
  std::vector<double> intensity;
  std::vector<Vector6d> dI_dxi;
  std::vector<Matrix6d> d2I_dxi2;
  std::vector<double> At(const Vector6d& xi) const {
    std::vector<double> out(intensity.size());
    for (std::size_t k = 0; k < out.size(); ++k) {
      out[k] = intensity[k] + dI_dxi[k].dot(xi);
      if (!d2I_dxi2.empty()) out[k] += 0.5 * xi.dot(d2I_dxi2[k] * xi);
    }
    return out;
  }
  // The model expanded at xi0 (its value, gradient and Hessian there): the same function of xi0
  // + dxi, for differences of the analytic gradient.
  ImageModel Around(const Vector6d& xi0) const {
    ImageModel m = *this;
    m.intensity = At(xi0);
    if (!d2I_dxi2.empty()) {
      for (std::size_t k = 0; k < intensity.size(); ++k) m.dI_dxi[k] += d2I_dxi2[k] * xi0;
    }
    return m;
  }
  EntropyResult Evaluate(const EntropyOptions& o) const {
    return EntropyOfImageModel(intensity, dI_dxi, d2I_dxi2, o);
  }
};

ImageModel RandomImageModel(std::size_t n, bool second_order) {
  ImageModel m;
  std::uniform_real_distribution<double> d(20.0, 235.0), j(-30.0, 30.0), hh(-200.0, 200.0);
  for (std::size_t k = 0; k < n; ++k) {
    m.intensity.push_back(d(TestRng()));
    Vector6d g;
    for (int i = 0; i < 6; ++i) g[i] = j(TestRng());
    m.dI_dxi.push_back(g);
    if (second_order) {
      Matrix6d H;
      for (int i = 0; i < 36; ++i) H(i) = hh(TestRng());
      m.d2I_dxi2.push_back(0.5 * (H + H.transpose()));
    }
  }
  return m;
}

TEST(EntropyOfImageModel, GradientAndHessianMatchFiniteDiff) {
  // With the terms of its model (kFirstOrderImage for I + J xi, kSecondOrderImage for the
  // quadratic model) the Hessian is the exact Hessian of the model's entropy: central
  // differences of -E give the gradient, central differences of the analytic gradient (the
  // model re-expanded at xi +- h e_k) the Hessian.
  for (const SplineOrder order : kOrders) {
    for (const bool second : {false, true}) {
      const ImageModel m = RandomImageModel(400, second);
      EntropyOptions o = WithSpline(order, 16);
      o.hessian = second ? HessianTerms::kSecondOrderImage : HessianTerms::kFirstOrderImage;
      const EntropyResult r = m.Evaluate(o);
      // -E along xi; steps of 1e-3 move intensities by ~0.03 grey levels.
      const auto neg_e = [&](const Eigen::VectorXd& xi) {
        return Eigen::VectorXd::Constant(1, -SplineEntropy(m.At(xi), o));
      };
      // (Quadratic kernel: a difference across a knot of phi'' is only first-order accurate, so a
      // smaller step, which fewer pixels cross a knot with.)
      const double hg = order == SplineOrder::kQuadratic ? 1e-5 : 1e-3;
      const Eigen::MatrixXd g_fd = NumericJacobian(neg_e, Eigen::VectorXd::Zero(6), hg).transpose();
      EXPECT_TRUE(RelativelyNear(r.grad6, g_fd, 1e-5))
          << ToString(order) << " " << ToString(o.hessian);
      // For the quadratic kernel phi'' jumps at knots: a step small enough that few pixels
      // cross one.
      const double h = order == SplineOrder::kQuadratic ? 1e-5 : 1e-3;
      const auto grad = [&](const Eigen::VectorXd& xi) -> Eigen::VectorXd {
        return m.Around(xi).Evaluate(o).grad6;
      };
      const Eigen::MatrixXd H_fd = NumericJacobian(grad, Eigen::VectorXd::Zero(6), h);
      EXPECT_TRUE(RelativelyNear(r.hess6, H_fd, order == SplineOrder::kQuadratic ? 2e-3 : 1e-4))
          << ToString(order) << " " << ToString(o.hessian);
      EXPECT_EQ(r.hess6, r.hess6.transpose());
    }
  }
}

TEST(EntropyOfImageModel, SecondOrderHessianIsExactForATranslatedSmoothImage) {
  // A smooth image f translated by (du, dv) pixels, I(u, v) = f(u - du, v - dv), sampled at the
  // pixel centres: its exact derivatives are -f_u, -f_v and f_uu, f_uv, f_vv, so the second-order
  // image model is its Taylor expansion and kSecondOrderImage gives the exact Hessian of E(du, dv)
  // (central differences of E over exact re-samplings). kFirstOrderImage misses the phi' f''
  // term, which for a translation cancels most of the phi'' term: printed, for the record.
  const int w = 40, h = 30;
  auto f = [](double x, double y) {
    return 128 + 60 * std::sin(0.23 * x + 0.11 * y) * std::cos(0.07 * x - 0.19 * y) + 0.02 * x * y;
  };
  auto image = [&](double du, double dv) {
    std::vector<double> out;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) out.push_back(f(u - du, v - dv));
    }
    return out;
  };
  ImageModel m;
  m.intensity = image(0, 0);
  const double e = 1e-4;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      // Derivatives of f by central differences of the closed form (accurate to ~1e-8).
      const double fu = (f(u + e, v) - f(u - e, v)) / (2 * e),
                   fv = (f(u, v + e) - f(u, v - e)) / (2 * e);
      const double fuu = (f(u + e, v) - 2 * f(u, v) + f(u - e, v)) / (e * e);
      const double fvv = (f(u, v + e) - 2 * f(u, v) + f(u, v - e)) / (e * e);
      const double fuv =
          (f(u + e, v + e) - f(u + e, v - e) - f(u - e, v + e) + f(u - e, v - e)) / (4 * e * e);
      Vector6d g = Vector6d::Zero();
      g << -fu, -fv, 0, 0, 0, 0;
      Matrix6d H = Matrix6d::Zero();
      H(0, 0) = fuu;
      H(0, 1) = H(1, 0) = fuv;
      H(1, 1) = fvv;
      m.dI_dxi.push_back(g);
      m.d2I_dxi2.push_back(H);
    }
  }
  EntropyOptions o;
  o.hessian = HessianTerms::kSecondOrderImage;
  const EntropyResult r = m.Evaluate(o);
  const auto neg_e = [&](const Eigen::VectorXd& d) {
    return Eigen::VectorXd::Constant(1, -SplineEntropy(image(d[0], d[1]), o));
  };
  const double step = 1e-2;  // pixels
  const Eigen::MatrixXd H_fd = NumericJacobian(
      [&](const Eigen::VectorXd& d) {
        return Eigen::VectorXd(NumericJacobian(neg_e, d, step).transpose());
      },
      Eigen::VectorXd::Zero(2), step);
  const Eigen::Matrix2d analytic = r.hess6.topLeftCorner<2, 2>();
  EXPECT_TRUE(RelativelyNear(analytic, H_fd, 2e-3));
  o.hessian = HessianTerms::kFirstOrderImage;
  const Eigen::Matrix2d first = m.Evaluate(o).hess6.topLeftCorner<2, 2>();
  std::printf("d2(-E)/d(shift)2: finite differences [%s], second-order [%s], first-order [%s]\n",
              Format(Eigen::Map<const Eigen::VectorXd>(H_fd.data(), 4)).c_str(),
              Format(Eigen::Map<const Eigen::VectorXd>(analytic.data(), 4)).c_str(),
              Format(Eigen::Map<const Eigen::VectorXd>(first.data(), 4)).c_str());
}

TEST(EntropyOfImageModel, ProbabilityHessianIsTheFirstSumOfEq11AndPositiveSemiDefinite) {
  for (const SplineOrder order : kOrders) {
    const ImageModel m = RandomImageModel(300, false);
    EntropyOptions o = WithSpline(order, 8);
    o.hessian = HessianTerms::kProbability;
    const std::vector<double> image = m.At(Vector6d::Zero());
    const EntropyResult r = m.Evaluate(o);
    // dP_i/dxi by central differences of the histogram, then sum_i dP dP^T / P / ln 2.
    const auto hist = [&](const Eigen::VectorXd& xi) {
      std::vector<double> p;
      SplineEntropy(m.At(xi), o, &p);
      return Eigen::VectorXd(Eigen::Map<Eigen::VectorXd>(p.data(), p.size()));
    };
    const Eigen::MatrixXd dP = NumericJacobian(hist, Eigen::VectorXd::Zero(6), 1e-3);  // (Nc+2) x 6
    const Eigen::VectorXd p = hist(Eigen::VectorXd::Zero(6));
    Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(6, 6);
    for (Eigen::Index i = 0; i < p.size(); ++i) {
      if (p[i] > 0) expected += dP.row(i).transpose() * dP.row(i) / p[i];
    }
    expected /= std::numbers::ln2;
    EXPECT_TRUE(RelativelyNear(r.hess6, expected, 1e-5)) << ToString(order);
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(r.hess6);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-12 * eig.eigenvalues().maxCoeff());
    // The gradient does not depend on the Hessian choice.
    o.hessian = HessianTerms::kFirstOrderImage;
    EXPECT_THAT(m.Evaluate(o).grad6, EigenNear(r.grad6, 1e-14));
  }
}

// ---------------------------------------------------------------------------------------------
// Rendered views: the analytic pose derivatives against central differences of E over
// re-rendered images (the ground truth for the sign and for the chain L_I = nabla I L_u;
// the views and the differences: entropy_test_views.h).

TEST(EntropyOptions, CheckRejectsBadValues) {
  std::string why;
  EXPECT_TRUE(EntropyOptions{}.Check(&why));
  EntropyOptions o;
  o.bins = 1;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("bins"), std::string::npos);
  o = {};
  o.blur_sigma = -1;
  EXPECT_FALSE(o.Check(&why));
  o = {};
  o.border = -2;
  EXPECT_FALSE(o.Check(&why));
  o = {};
  o.occluder_radius = 99;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(EntropyEvaluator{o}, InputError);
  EXPECT_DOUBLE_EQ(EntropyOptions{}.BinScale(), 15.0 / 255.0);
}

TEST(EntropyEvaluator, FramePassIsTheImageModelOfTheBlurredImage) {
  // The frame pass (blur, border, J and the Hessian sum written out through the rows of L_u,
  // occluder depth) against a plain reference: EntropyOfImageModel on the interior pixels of the
  // blurred image with dI/dxi = -nabla B L_u and d2I/dxi2 = L_u^T nabla^2 B L_u, L_u =
  // InteractionMatrixUV(u, v, Z), Z the nearest depth within the occluder radius.
  const Scene plane = Plane(1.6, 1.2);  // background around it: both depth cases
  for (const HessianTerms terms : {HessianTerms::kSecondOrderImage, HessianTerms::kFirstOrderImage,
                                   HessianTerms::kProbability}) {
    EntropyOptions o;
    o.hessian = terms;
    ViewProbe probe(plane, o);
    const EntropyResult r = probe.Analytic(kPlanePose);
    EntropyEvaluator ev(o);
    EntropyResult r2;
    ev.Evaluate(probe.frame(), plane.intrinsics, &r2);
    const ImageGradients& g = ev.gradients();
    const render::Frame& f = probe.frame();
    const int b = o.Border(), occ = o.OccluderRadius();
    std::vector<double> intensity;
    std::vector<Vector6d> dI_dxi;
    std::vector<Matrix6d> d2I_dxi2;
    for (int v = b; v < f.height - b; ++v) {
      for (int u = b; u < f.width - b; ++u) {
        float z = std::numeric_limits<float>::infinity();
        for (int dv = -occ; dv <= occ; ++dv) {
          for (int du = -occ; du <= occ; ++du) {
            const int uu = std::clamp(u + du, 0, f.width - 1),
                      vv = std::clamp(v + dv, 0, f.height - 1);
            z = std::min(z, f.depth[vv * f.width + uu]);
          }
        }
        const std::size_t k = static_cast<std::size_t>(v) * f.width + u;
        intensity.push_back(g.smoothed[k]);
        const Eigen::RowVector2d grad(g.du[k], g.dv[k]);
        const Eigen::Matrix<double, 2, 6> L = InteractionMatrixUV(plane.intrinsics, u, v, z);
        dI_dxi.push_back(-(grad * L).transpose());
        if (terms == HessianTerms::kSecondOrderImage) {
          Eigen::Matrix2d H2;
          H2 << g.duu[k], g.duv[k], g.duv[k], g.dvv[k];
          d2I_dxi2.push_back(L.transpose() * H2 * L);
        }
      }
    }
    EntropyOptions raw = o;
    raw.blur_sigma = 0.0;
    const EntropyResult expected = EntropyOfImageModel(intensity, dI_dxi, d2I_dxi2, raw);
    EXPECT_EQ(r.pixels, expected.pixels);
    EXPECT_NEAR(r.entropy, expected.entropy, 1e-12);
    // 1/Z is float in the evaluator: 1e-6 relative.
    EXPECT_TRUE(RelativelyNear(r.grad6, expected.grad6, 1e-6)) << ToString(terms);
    EXPECT_TRUE(RelativelyNear(r.hess6, expected.hess6, 1e-6)) << ToString(terms);
    EXPECT_EQ(r2.grad6, r.grad6);  // the same frame twice: the same numbers (buffers reused)
    EXPECT_NEAR(ev.Entropy(f), r.entropy, 1e-12);  // Entropy() is the function differentiated
  }
}

TEST(EntropyEvaluator, HessiansAreSymmetricAndFiveDofIsTheChainRule) {
  const Scene plane = Plane();
  ViewProbe probe(plane, EntropyOptions{});
  const EntropyResult r = probe.Analytic(kPlanePose);
  EXPECT_EQ(r.hess6, r.hess6.transpose());
  EXPECT_THAT(r.hess5, EigenNear(Matrix5d(r.hess5.transpose()), 1e-14));
  const TwistFromQDot J = CameraTwistFromQDot(kPlanePose, plane.frame);
  EXPECT_THAT(r.grad5, EigenNear(Vector5d(J.transpose() * r.grad6), 1e-14));
  EXPECT_THAT(r.hess5, EigenNear(Matrix5d(J.transpose() * r.hess6 * J), 1e-14));
  EXPECT_GT(r.grad6.norm(), 0.0);
  EXPECT_EQ(r.histogram.size(), static_cast<std::size_t>(EntropyOptions{}.bins + 2));
}

TEST(EntropyEvaluator, BackgroundOnlyViewHasZeroEntropyDerivatives) {
  // All white, depth +inf: one bin, no gradient anywhere.
  render::Frame f;
  const Intrinsics K = Intrinsics::FromFov(64, 48, 60);
  f.Resize(64, 48);
  std::fill(f.luminance.begin(), f.luminance.end(), 255.0f);
  std::fill(f.depth.begin(), f.depth.end(), std::numeric_limits<float>::infinity());
  EntropyEvaluator ev;
  EntropyResult r;
  ev.Evaluate(f, K, &r);
  // White is the top bin centre: E is the kernel's own entropy at an end bin.
  EXPECT_NEAR(r.entropy, -(2.0 / 3 * std::log2(2.0 / 3) + 2.0 / 6 * std::log2(1.0 / 6)), 1e-9);
  // (The float blur of a constant is constant to ~1e-5 grey levels.)
  EXPECT_THAT(r.grad6, EigenNear(Vector6d::Zero(), 1e-9));
  EXPECT_THAT(r.hess6, EigenNear(Matrix6d::Zero(), 1e-9));
}

// The re-rendered ground truth. Every test prints analytic and finite-difference gradients.
void ExpectGrad5MatchesReRendered(const Scene& scene, const Pose5& q, double min_cosine,
                                  const std::string& what) {
  ViewProbe probe(scene, EntropyOptions{});
  const EntropyResult r = probe.Analytic(q);
  const Steps h = StepsFor(probe.frame(), scene.intrinsics);
  const Vector5d fd = probe.FiniteDiffGrad5(q, h.h_t, h.h_r);
  const double c = Cosine(r.grad5, fd);
  std::printf(
      "%s: E %.4f bits, steps %.4g / %.4g rad (%.0f px): cosine %.4f (step-scaled %.4f)\n"
      "  analytic d(-E)/dq [%s]\n  re-rendered      [%s]\n",
      what.c_str(), r.entropy, h.h_t, h.h_r, kFiniteDiffPixels, c,
      StepScaledCosine(r.grad5, fd, h.h_t, h.h_r, 3), Format(r.grad5).c_str(), Format(fd).c_str());
  EXPECT_GE(c, min_cosine) << what;
}

TEST(EntropyPoseDerivative, PlaneGrad5MatchesReRenderedFiniteDiff) {
  const Scene plane = Plane();
  ExpectGrad5MatchesReRendered(plane, kPlanePose, 0.95, "plane, facing");
  ExpectGrad5MatchesReRendered(plane, kPlanePose2, 0.95, "plane, oblique, edge in view");
}

TEST(EntropyPoseDerivative, PlaneGrad6MatchesReRenderedFiniteDiff) {
  // Along the six twist directions (new_cam_from_world = Exp(xi)^-1 cam_from_world, se3.h). The
  // facing view is near a stationary point of E in some directions (|grad| 0.25 against 8 for the
  // oblique one), where a 3 px difference already sees the curvature: 0.978 at 1 px, 0.946 at
  // 3 px, 0.914 at 6 px (bench/entropy_studies six-dof-steps); hence its lower bound.
  const Scene plane = Plane();
  for (const auto& [q, min_cosine] : {std::pair{kPlanePose2, 0.95}, std::pair{kPlanePose, 0.9}}) {
    ViewProbe probe(plane, EntropyOptions{});
    const EntropyResult r = probe.Analytic(q);
    const Steps h = StepsFor(probe.frame(), plane.intrinsics);
    const Vector6d fd = probe.FiniteDiffGrad6(CamFromWorld(q, plane.frame), h.h_t, h.h_r);
    const double c = Cosine(r.grad6, fd);
    std::printf(
        "plane 6 DOF: cosine %.4f (step-scaled %.4f)\n  analytic d(-E)/dxi [%s]\n"
        "  re-rendered        [%s]\n",
        c, StepScaledCosine(r.grad6, fd, h.h_t, h.h_r, 3), Format(r.grad6).c_str(),
        Format(fd).c_str());
    EXPECT_GE(c, min_cosine);
  }
}

TEST(EntropyPoseDerivative, SignOfTheGradientIsTheDirectionOfIncreasingEntropy) {
  // Stepping along -grad(-E) (the ascent direction of E), scaled to ~3 px of image motion,
  // raises E in the re-rendered view; the opposite step lowers it.
  const Scene plane = Plane();
  for (const Pose5& q : {kPlanePose, kPlanePose2}) {
    ViewProbe probe(plane, EntropyOptions{});
    const EntropyResult r = probe.Analytic(q);
    const Steps h = StepsFor(probe.frame(), plane.intrinsics);
    Vector5d d = -r.grad5;
    d.head<3>() *= h.h_t * h.h_t;  // a step of about h in each scaled coordinate
    d.tail<2>() *= h.h_r * h.h_r;
    d /= std::sqrt((d.head<3>() / h.h_t).squaredNorm() + (d.tail<2>() / h.h_r).squaredNorm());
    const double e0 = probe.Entropy(q), up = probe.Entropy(q + d), down = probe.Entropy(q + (-d));
    std::printf("E %.5f, along the ascent direction %+.5f, against it %+.5f (predicted %+.5f)\n",
                e0, up - e0, down - e0, -r.grad5.dot(d));
    EXPECT_GT(up, e0);
    EXPECT_LT(down, e0);
  }
}

TEST(EntropyPoseDerivative, PlaneHessianAgainstReRenderedFiniteDiffOfTheGradient) {
  // On rendered views the Hessian of Eq. 11 is the curvature at the sub-pixel scale; what a step
  // of a few pixels sees can be much smaller where high-contrast edges are in view
  // (docs/entropy.md tabulates six views). Asserted on the facing plane, where the differences at
  // 3 and 6 px agree (cosine 0.97): the kept terms (with the phi' L_u^T nabla^2 I L_u term) give
  // the measured curvature in shape and size, where Eq. 12 without H_I is ~50 times too large.
  const Scene plane = Plane();
  EntropyOptions second, first;
  first.hessian = HessianTerms::kFirstOrderImage;
  double ratio_second = 0, ratio_first = 0;
  EXPECT_GE(HessianAgreement(plane, kPlanePose, second, "plane, facing", &ratio_second), 0.9);
  HessianAgreement(plane, kPlanePose, first, "plane, facing", &ratio_first);
  EXPECT_GT(ratio_second, 0.5);
  EXPECT_LT(ratio_second, 2.0);
  EXPECT_GT(ratio_first, 10.0);
}

TEST(EntropyPoseDerivative, ScanGrad5MatchesReRenderedFiniteDiff) {
  AT_SHARED_DATA_OR_SKIP(path, "statue_lion_takanawa/lion_takanawa.ply");
  const Scene lion = LoadScene(path);
  // The statue against the white background (half of the view is background).
  ExpectGrad5MatchesReRendered(lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)},
                               0.8, "lion, front");
  ExpectGrad5MatchesReRendered(lion,
                               Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)},
                               0.8, "lion, three-quarter");
}

TEST(EntropyPoseDerivative, CathedralGrad5MatchesReRenderedFiniteDiff) {
  AT_SHARED_DATA_OR_SKIP(path, "cathedral_sibenik/sibenik.ply");
  const Scene cathedral = LoadScene(path);  // 6 M points, a few seconds
  ExpectGrad5MatchesReRendered(cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)},
                               0.8, "cathedral, nave start");
  ExpectGrad5MatchesReRendered(cathedral,
                               Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)},
                               0.8, "cathedral, aisle");
}

}  // namespace
}  // namespace autotour::features
