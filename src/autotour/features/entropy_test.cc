#include "autotour/features/entropy.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/error.h"
#include "autotour/io/image_io.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/splat_renderer.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::features {
namespace {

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

// Space-separated coefficients, 4 significant digits.
std::string Format(const Eigen::VectorXd& v) {
  std::string out;
  char buf[32];
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s%.4g", k ? " " : "", v[k]);
    out += buf;
  }
  return out;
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
// re-rendered images (the ground truth for the sign and for the chain L_I = nabla I L_u).

// A scan with what the renderer needs, as `autotour render` sets it up.
struct Scene {
  PointCloud cloud;
  float spacing = 0.0f;
  CameraFrame frame;  // up +Z
  Intrinsics intrinsics = Intrinsics::FromFov(320, 240, 60);
};

// A 4 m x 3 m vertical painting (PosterTexture 4: fractal colour noise with a dark frame) in the
// plane x = 2.5, seen from the origin looking along +X (pan 0); sampled every 4 mm, i.e. ~2 points
// per pixel side at 2.5 m. `width`/`height` smaller than the view leave white background around.
Scene Plane(double width = 4.0, double height = 3.0, double spacing = 0.004) {
  Scene s;
  synth::AddRectangle(Eigen::Vector3d(2.5, width / 2, -height / 2), -Eigen::Vector3d::UnitY(),
                      width, Eigen::Vector3d::UnitZ(), height, spacing,
                      synth::PosterTexture(4, width, height, 11), 5, &s.cloud);
  s.spacing = static_cast<float>(EstimateSpacing(s.cloud).median);
  return s;
}

Scene LoadScene(const std::string& path) {
  Scene s;
  s.cloud = io::ReadScan(path).cloud;
  s.spacing = static_cast<float>(EstimateSpacing(s.cloud).median);
  return s;
}

// Renders and evaluates views of a scene with one set of entropy options.
class ViewProbe {
 public:
  ViewProbe(const Scene& scene, const EntropyOptions& options)
      : scene_(scene), evaluator_(options) {}

  double Entropy(const Rigid3& cam_from_world) {
    renderer_.Render(scene_.cloud, scene_.spacing, cam_from_world, scene_.intrinsics, &frame_);
    return evaluator_.Entropy(frame_);
  }
  double Entropy(const Pose5& q) { return Entropy(CamFromWorld(q, scene_.frame)); }

  EntropyResult Analytic(const Pose5& q) {
    renderer_.Render(scene_.cloud, scene_.spacing, CamFromWorld(q, scene_.frame), scene_.intrinsics,
                     &frame_);
    EntropyResult r;
    evaluator_.Evaluate(frame_, scene_.intrinsics, CameraTwistFromQDot(q, scene_.frame), &r);
    return r;
  }

  // d(-E)/dq by central differences over re-rendered views: steps h_t (scene units) for the
  // translations and h_r (radians) for pan and tilt.
  Vector5d FiniteDiffGrad5(const Pose5& q, double h_t, double h_r) {
    Vector5d g;
    for (int k = 0; k < 5; ++k) {
      const double h = k < 3 ? h_t : h_r;
      Vector5d dq = Vector5d::Zero();
      dq[k] = h;
      g[k] = -(Entropy(q + dq) - Entropy(q + (-dq))) / (2 * h);
    }
    return g;
  }

  // d(-E)/dxi by central differences along the twists (new_cam_from_world = Exp(xi)^-1 *
  // cam_from_world, camera/se3.h): steps h_v (scene units) and h_w (radians).
  Vector6d FiniteDiffGrad6(const Rigid3& cam_from_world, double h_v, double h_w) {
    Vector6d g;
    for (int k = 0; k < 6; ++k) {
      const double h = k < 3 ? h_v : h_w;
      Vector6d xi = Vector6d::Zero();
      xi[k] = h;
      g[k] = -(Entropy(Rigid3::Exp(xi).Inverse() * cam_from_world) -
               Entropy(Rigid3::Exp(-xi).Inverse() * cam_from_world)) /
             (2 * h);
    }
    return g;
  }

  const render::Frame& frame() const { return frame_; }

 private:
  const Scene& scene_;
  EntropyEvaluator evaluator_;
  render::SplatRenderer renderer_;
  render::Frame frame_;
};

double Cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.dot(b) / (a.norm() * b.norm());
}

// The cosine after expressing each component per step (bits per step instead of bits per unit):
// translations and angles then weigh by the image motion they cause, not by their units.
double StepScaledCosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double h_t, double h_r,
                        int translations) {
  Eigen::VectorXd w(a.size());
  for (Eigen::Index k = 0; k < a.size(); ++k) w[k] = k < translations ? h_t : h_r;
  return Cosine(a.cwiseProduct(w), b.cwiseProduct(w));
}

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

// Median depth of the scene pixels of a frame (scene units; 1 if there are none).
double MedianDepth(const render::Frame& f) {
  std::vector<float> z;
  for (const float d : f.depth) {
    if (std::isfinite(d)) z.push_back(d);
  }
  if (z.empty()) return 1.0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

// Finite-difference steps for re-rendered views: kFiniteDiffPixels of image motion, i.e.
// h_r = px / fx radians and h_t = px Z / fx scene units at the median depth Z. Chosen from the
// measurement in docs/entropy.md: below ~1 px the differences are dominated by rendering noise
// (splats snapping to pixels), above ~6 px by the curvature of E.
constexpr double kFiniteDiffPixels = 3.0;

struct Steps {
  double h_t, h_r;
};
Steps StepsFor(const render::Frame& frame, const Intrinsics& K) {
  return {kFiniteDiffPixels * MedianDepth(frame) / K.fx, kFiniteDiffPixels / K.fx};
}

const Pose5 kPlanePose{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)};
const Pose5 kPlanePose2{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)};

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
  // 3 px, 0.914 at 6 px (DISABLED_EntropyStudy.SixDofSteps); hence its lower bound.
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

std::string ToText(const Eigen::MatrixXd& m, const Eigen::IOFormat& fmt) {
  std::ostringstream out;
  out << m.format(fmt);
  return out.str();
}

// The Hessian (terms kept: first-order image model) against central differences of the analytic
// gradient over re-rendered views, per column of the 5-DOF Hessian.
double HessianAgreement(const Scene& scene, const Pose5& q, const EntropyOptions& o,
                        const std::string& what, double* magnitude_ratio = nullptr) {
  ViewProbe probe(scene, o);
  const EntropyResult r = probe.Analytic(q);
  const Steps h = StepsFor(probe.frame(), scene.intrinsics);
  // Differences at the chosen step and at twice it (how well defined the "truth" is).
  auto fd_hessian = [&](double scale) {
    Matrix5d m;
    for (int k = 0; k < 5; ++k) {
      Vector5d dq = Vector5d::Zero();
      dq[k] = scale * (k < 3 ? h.h_t : h.h_r);
      m.col(k) = (probe.Analytic(q + dq).grad5 - probe.Analytic(q + (-dq)).grad5) / (2 * dq[k]);
    }
    return Matrix5d(0.5 * (m + m.transpose()));
  };
  const Matrix5d fd = fd_hessian(1.0), fd2 = fd_hessian(2.0);
  // Compare in step-scaled units (H_ij h_i h_j), where translations and angles weigh alike.
  Vector5d w;
  w << h.h_t, h.h_t, h.h_t, h.h_r, h.h_r;
  const Matrix5d a = w.asDiagonal() * r.hess5 * w.asDiagonal();
  const Matrix5d b = w.asDiagonal() * fd * w.asDiagonal();
  const Matrix5d b2 = w.asDiagonal() * fd2 * w.asDiagonal();
  const double c = a.cwiseProduct(b).sum() / (a.norm() * b.norm());
  const double c_truth = b2.cwiseProduct(b).sum() / (b2.norm() * b.norm());
  Eigen::IOFormat fmt(3, 0, " ", "\n", "  [", "]");
  std::printf("%s: finite-difference Hessians at %g and %g px agree to cosine %.3f\n", what.c_str(),
              kFiniteDiffPixels, 2 * kFiniteDiffPixels, c_truth);
  std::printf(
      "%s (%s, bins %d, blur %.1f): Hessian cosine %.3f, |analytic| / |fd| = %.2f, "
      "|analytic - fd| / |fd| = %.3f (step-scaled)\n",
      what.c_str(), ToString(o.hessian), o.bins, o.blur_sigma, c, a.norm() / b.norm(),
      (a - b).norm() / b.norm());
  if (magnitude_ratio != nullptr) *magnitude_ratio = a.norm() / b.norm();
  if (std::getenv("AUTOTOUR_PRINT_HESSIANS") != nullptr) {
    std::printf("  analytic:\n%s\n  fd of the analytic gradient:\n%s\n",
                ToText(r.hess5, fmt).c_str(), ToText(fd, fmt).c_str());
  }
  return c;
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

namespace autotour::features {
namespace {

// ---------------------------------------------------------------------------------------------
// Studies behind docs/entropy.md (run by hand: --gtest_also_run_disabled_tests
// --gtest_filter='*Study*'; CSVs go to $AUTOTOUR_STUDY_DIR, default /tmp). Not assertions.

std::string StudyDir() {
  const char* d = std::getenv("AUTOTOUR_STUDY_DIR");
  return d != nullptr ? d : "/tmp";
}

struct StudyView {
  std::string name;
  const Scene* scene;
  Pose5 q;
};

TEST(DISABLED_EntropyStudy, CosineAgainstStepAndSettings) {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = testing::SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  std::ofstream csv(StudyDir() + "/entropy_cosine.csv");
  csv << "view,setting,bins,spline,blur,filter,occluder,step_px,h_t,h_r,cosine,scaled_cosine,E\n";
  struct Setting {
    std::string name;
    EntropyOptions o;
  };
  std::vector<Setting> settings;
  auto add = [&](const std::string& name, int bins, SplineOrder sp, double blur, int occ) {
    EntropyOptions o;
    o.bins = bins;
    o.spline = sp;
    o.blur_sigma = blur;
    o.occluder_radius = occ;
    settings.push_back({name, o});
  };
  add("default", EntropyOptions{}.bins, EntropyOptions{}.spline, EntropyOptions{}.blur_sigma,
      EntropyOptions{}.occluder_radius);
  for (const GradientFilter filter :
       {GradientFilter::kCentral, GradientFilter::kGaussianDerivative}) {
    for (const int bins : {8, 16, 32, 64}) {
      for (const double blur : {1.0, 1.5, 2.0, 3.0}) {
        add("grid", bins, SplineOrder::kCubic, blur, 2);
        settings.back().o.filter = filter;
      }
    }
  }
  for (const int bins : {8, 16, 32}) {
    add("grid", bins, SplineOrder::kQuadratic, 2.0, 2);
    add("grid", bins, SplineOrder::kCubic, 0.0, 2);
  }
  for (const int occ : {0, 1, 3, 4, 6}) add("occluder", 16, SplineOrder::kCubic, 2.0, occ);
  const char* only = std::getenv("AUTOTOUR_STUDY_VIEW");
  const char* only_setting = std::getenv("AUTOTOUR_STUDY_SETTING");
  for (const StudyView& view : views) {
    if (only != nullptr && view.name != only) continue;
    for (const Setting& setting : settings) {
      // AUTOTOUR_STUDY_SETTING=",a,b," runs only the settings named a and b.
      if (only_setting != nullptr &&
          std::string(only_setting).find("," + setting.name + ",") == std::string::npos) {
        continue;
      }
      ViewProbe probe(*view.scene, setting.o);
      const EntropyResult r = probe.Analytic(view.q);
      const double z = MedianDepth(probe.frame()), fx = view.scene->intrinsics.fx;
      const std::vector<double> steps = setting.name == "default"
                                            ? std::vector<double>{0.25, 0.5, 1, 2, 3, 4, 6, 8, 12}
                                            : std::vector<double>{2, 4};
      for (const double px : steps) {
        const double h_t = px * z / fx, h_r = px / fx;
        const Vector5d fd = probe.FiniteDiffGrad5(view.q, h_t, h_r);
        const double c = Cosine(r.grad5, fd), cs = StepScaledCosine(r.grad5, fd, h_t, h_r, 3);
        std::printf(
            "%-17s %-10s %2d %-9s %.1f %-8.8s occ %d px %5.2f  cos %.4f scaled %.4f  E %.4f  "
            "analytic [%s] fd [%s]\n",
            view.name.c_str(), setting.name.c_str(), setting.o.bins, ToString(setting.o.spline),
            setting.o.blur_sigma, ToString(setting.o.filter), setting.o.occluder_radius, px, c, cs,
            r.entropy, Format(r.grad5).c_str(), Format(fd).c_str());
        csv << view.name << "," << setting.name << "," << setting.o.bins << ","
            << ToString(setting.o.spline) << "," << setting.o.blur_sigma << ","
            << ToString(setting.o.filter) << "," << setting.o.occluder_radius << "," << px << ","
            << h_t << "," << h_r << "," << c << "," << cs << "," << r.entropy << "\n";
      }
    }
  }
}

// The Hessian choices against differences of the analytic gradient over re-rendered views.
TEST(DISABLED_EntropyStudy, Hessians) {
  const Scene plane = Plane();
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = testing::SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  for (const StudyView& view : views) {
    for (const double blur : {2.0, 3.0}) {
      for (const HessianTerms t : {HessianTerms::kSecondOrderImage, HessianTerms::kFirstOrderImage,
                                   HessianTerms::kProbability}) {
        EntropyOptions o;
        o.blur_sigma = blur;
        o.hessian = t;
        HessianAgreement(*view.scene, view.q, o, view.name);
      }
    }
  }
}

// E along a pan sweep and along a sideways translation, for several settings.
TEST(DISABLED_EntropyStudy, Sweeps) {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}}};
  Scene lion, cathedral;
  if (const auto dir = testing::SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
  }
  const char* only = std::getenv("AUTOTOUR_STUDY_VIEW");
  std::ofstream csv(StudyDir() + "/entropy_sweeps.csv");
  csv << "view,setting,sweep,offset,E,dEdq_analytic\n";
  struct Setting {
    std::string name;
    int bins;
    SplineOrder spline;
    double blur;
  };
  // The default, then one parameter changed at a time (the names docs/entropy.md's script reads).
  const std::vector<Setting> settings = {
      {"default", 16, SplineOrder::kCubic, 2.0},         {"bins8", 8, SplineOrder::kCubic, 2.0},
      {"bins24", 24, SplineOrder::kCubic, 2.0},          {"bins32", 32, SplineOrder::kCubic, 2.0},
      {"quadratic16", 16, SplineOrder::kQuadratic, 2.0}, {"blur1_16", 16, SplineOrder::kCubic, 1.0},
      {"blur0_16", 16, SplineOrder::kCubic, 0.0}};
  const char* only_setting = std::getenv("AUTOTOUR_STUDY_SETTING");
  for (const StudyView& view : views) {
    if (only != nullptr && view.name != only) continue;
    for (const Setting& st : settings) {
      // AUTOTOUR_STUDY_SETTING=",a,b," runs only the settings named a and b.
      if (only_setting != nullptr &&
          std::string(only_setting).find("," + st.name + ",") == std::string::npos)
        continue;
      EntropyOptions o;
      o.bins = st.bins;
      o.spline = st.spline;
      o.blur_sigma = st.blur;
      ViewProbe probe(*view.scene, o);
      // Pan: +-10 degrees in 0.05 degree steps (0.24 px of image motion per step).
      for (int k = -200; k <= 200; ++k) {
        Vector5d dq = Vector5d::Zero();
        dq[3] = DegToRad(0.05 * k);
        const EntropyResult r = probe.Analytic(view.q + dq);
        csv << view.name << "," << st.name << ",pan_deg," << 0.05 * k << "," << r.entropy << ","
            << -r.grad5[3] * kRadPerDeg << "\n";
      }
      // Sideways along the camera's right axis: +-0.4 m in 4 mm steps.
      const CameraAxes axes = AxesInWorld(view.q, view.scene->frame);
      for (int k = -100; k <= 100; ++k) {
        Pose5 q = view.q;
        q.eye += axes.right * (0.004 * k);
        const EntropyResult r = probe.Analytic(q);
        const Vector5d& g = r.grad5;
        csv << view.name << "," << st.name << ",right_m," << 0.004 * k << "," << r.entropy << ","
            << -(g.head<3>().dot(axes.right)) << "\n";
      }
      std::printf("%s %s done\n", view.name.c_str(), st.name.c_str());
      std::fflush(stdout);
    }
  }
}

// A textured rectangle on white background (a silhouette), drawn with exact area coverage so that
// E is a continuous function of the sub-pixel shift delta; the mean over one pixel of shift of the
// analytic dE/ddelta (through grad6 and L_u at depth 2) against (E(1) - E(0)), per filter.
TEST(DISABLED_EntropyStudy, SilhouetteModel) {
  const int w = 160, h = 120;
  const Intrinsics K = Intrinsics::FromFov(w, h, 60);
  const double z = 2.0;
  auto coverage = [](double lo, double hi, double u) {  // of [u - 1/2, u + 1/2] by [lo, hi]
    return std::clamp(std::min(hi, u + 0.5) - std::max(lo, u - 0.5), 0.0, 1.0);
  };
  auto frame_at = [&](double delta, render::Frame* f) {
    f->Resize(w, h);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const double x = u - delta;  // the content moves by +delta
        const double c = coverage(40.3, 120.7, x) * coverage(30.6, 90.2, v);
        const double tex =
            90 + 50 * std::sin(0.21 * x + 0.13 * v) + 30 * std::sin(0.05 * x * x / 40 - 0.31 * v);
        const std::size_t k = static_cast<std::size_t>(v) * w + u;
        f->luminance[k] = static_cast<float>(c * tex + (1 - c) * 255.0);
        f->depth[k] = c > 0 ? static_cast<float>(z) : std::numeric_limits<float>::infinity();
      }
    }
  };
  for (const int bins : {16, 32}) {
    for (const double sigma : {1.0, 1.5, 2.0, 3.0}) {
      for (const GradientFilter filter :
           {GradientFilter::kCentral, GradientFilter::kGaussianDerivative}) {
        EntropyOptions o;
        o.bins = bins;
        o.blur_sigma = sigma;
        o.filter = filter;
        EntropyEvaluator ev(o);
        render::Frame f;
        // Instantaneous dE/ddelta: analytic vs central differences (step 1e-3 px) at 40 phases.
        const int n = 40;
        double ss_fd = 0, ss_err = 0, dot = 0, ss_an = 0;
        for (int k = 0; k < n; ++k) {
          const double d = (k + 0.5) / n;
          frame_at(d, &f);
          EntropyResult r;
          ev.Evaluate(f, K, &r);
          // A shift +delta of the content is a camera velocity v_x = -delta z / fx.
          const double an = r.grad6[0] * z / K.fx;
          frame_at(d + 1e-3, &f);
          const double ep = ev.Entropy(f);
          frame_at(d - 1e-3, &f);
          const double fd = (ep - ev.Entropy(f)) / 2e-3;
          ss_fd += fd * fd;
          ss_an += an * an;
          ss_err += (an - fd) * (an - fd);
          dot += an * fd;
        }
        std::printf(
            "bins %2d sigma %.1f %-20s rms dE/ddelta: fd %.5f analytic %.5f error %.5f  cosine "
            "%.3f\n",
            bins, sigma, ToString(filter), std::sqrt(ss_fd / n), std::sqrt(ss_an / n),
            std::sqrt(ss_err / n), dot / std::sqrt(ss_fd * ss_an));
      }
    }
  }
}

// Writes the plane study views as PNGs (to look at them).
TEST(DISABLED_EntropyStudy, PlaneViews) {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  const std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  for (const StudyView& v : views) {
    render::SplatRenderer renderer;
    render::Frame f;
    renderer.Render(v.scene->cloud, v.scene->spacing, CamFromWorld(v.q, v.scene->frame),
                    v.scene->intrinsics, &f);
    io::WritePng(StudyDir() + "/view_" + v.name + ".png", f.width, f.height, 3, f.rgb.data());
  }
}

// Candidate defaults, with the analytic and finite-difference gradients both averaged over 4
// base poses a fraction of a pixel apart (removes part of the rendering noise from the truth).
TEST(DISABLED_EntropyStudy, Candidates) {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = testing::SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  struct Candidate {
    std::string name;
    int bins;
    SplineOrder spline;
    double blur;
    GradientFilter filter;
    int border = -1;
    int occluder = -1;
  };
  const GradientFilter dog = GradientFilter::kGaussianDerivative;
  const std::vector<Candidate> candidates = {
      {"16/cubic/1.5", 16, SplineOrder::kCubic, 1.5, dog},
      {"16/cubic/2", 16, SplineOrder::kCubic, 2.0, dog},
      {"16/cubic/2/central", 16, SplineOrder::kCubic, 2.0, GradientFilter::kCentral},
      {"16/quadratic/2", 16, SplineOrder::kQuadratic, 2.0, dog},
      {"8/cubic/2", 8, SplineOrder::kCubic, 2.0, dog},
      {"32/cubic/2", 32, SplineOrder::kCubic, 2.0, dog},
      {"32/cubic/1", 32, SplineOrder::kCubic, 1.0, dog},
      {"16/cubic/3", 16, SplineOrder::kCubic, 3.0, dog},
      {"32/cubic/2/border2", 32, SplineOrder::kCubic, 2.0, dog, 2},
      {"32/cubic/2/border0", 32, SplineOrder::kCubic, 2.0, dog, 0},
      {"16/cubic/2/border2", 16, SplineOrder::kCubic, 2.0, dog, 2},
      {"32/cubic/2/occ0", 32, SplineOrder::kCubic, 2.0, dog, 2, 0},
      {"32/cubic/2/occ2", 32, SplineOrder::kCubic, 2.0, dog, 2, 2},
      {"32/cubic/2/occ6", 32, SplineOrder::kCubic, 2.0, dog, 2, 6},
      {"32/quadratic/2", 32, SplineOrder::kQuadratic, 2.0, dog},
      {"64/cubic/2", 64, SplineOrder::kCubic, 2.0, dog}};
  // AUTOTOUR_STUDY_CANDIDATES=",16/cubic/2,32/cubic/2," runs only those.
  const char* only = std::getenv("AUTOTOUR_STUDY_CANDIDATES");
  std::ofstream csv(StudyDir() + "/entropy_candidates.csv");
  csv << "view,candidate,step_px,cosine,scaled_cosine\n";
  for (const StudyView& view : views) {
    for (const Candidate& c : candidates) {
      if (only != nullptr && std::string(only).find("," + c.name + ",") == std::string::npos)
        continue;
      EntropyOptions o;
      o.bins = c.bins;
      o.spline = c.spline;
      o.blur_sigma = c.blur;
      o.filter = c.filter;
      o.border = c.border;
      o.occluder_radius = c.occluder;
      ViewProbe probe(*view.scene, o);
      const double fx = view.scene->intrinsics.fx;
      probe.Analytic(view.q);
      const double z = MedianDepth(probe.frame());
      for (const double px : {2.0, 4.0, 8.0}) {
        const double h_t = px * z / fx, h_r = px / fx;
        Vector5d an = Vector5d::Zero(), fd = Vector5d::Zero();
        for (int j = 0; j < 4; ++j) {
          Vector5d dq;
          dq << 0.3 * (j - 1.5) * z / fx, 0.2 * j * z / fx, 0.0, 0.25 * (j % 2) / fx,
              0.25 * (j / 2) / fx;
          an += probe.Analytic(view.q + dq).grad5;
          fd += probe.FiniteDiffGrad5(view.q + dq, h_t, h_r);
        }
        const double cs = Cosine(an, fd), css = StepScaledCosine(an, fd, h_t, h_r, 3);
        std::printf("%-17s %-20s px %4.1f cos %.3f scaled %.3f\n", view.name.c_str(),
                    c.name.c_str(), px, cs, css);
        csv << view.name << "," << c.name << "," << px << "," << cs << "," << css << "\n";
      }
    }
  }
}

TEST(DISABLED_EntropyStudy, SixDofSteps) {
  const Scene plane = Plane();
  for (const Pose5& q : {kPlanePose, kPlanePose2}) {
    ViewProbe probe(plane, EntropyOptions{});
    const EntropyResult r = probe.Analytic(q);
    for (const double px : {1.0, 2.0, 3.0, 4.0, 6.0}) {
      const double z = MedianDepth(probe.frame());
      const double h_t = px * z / plane.intrinsics.fx, h_r = px / plane.intrinsics.fx;
      const Vector6d fd = probe.FiniteDiffGrad6(CamFromWorld(q, plane.frame), h_t, h_r);
      std::printf("6 DOF px %.0f: cosine %.4f scaled %.4f  [%s] vs [%s]\n", px, Cosine(r.grad6, fd),
                  StepScaledCosine(r.grad6, fd, h_t, h_r, 3), Format(r.grad6).c_str(),
                  Format(fd).c_str());
    }
  }
}
}  // namespace
}  // namespace autotour::features
