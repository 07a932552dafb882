#include "autotour/features/image_gradient.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numeric>
#include <random>
#include <vector>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour::features {
namespace {

// Samples f at the pixel centres (u, v) of a width x height image.
std::vector<float> Sample(int width, int height, const std::function<double(double, double)>& f) {
  std::vector<float> image(static_cast<std::size_t>(width) * height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u)
      image[static_cast<std::size_t>(v) * width + u] = static_cast<float>(f(u, v));
  }
  return image;
}

// Largest error of the filter's (du, dv) against the analytic gradient over the pixels at least
// `margin` from every edge.
double MaxGradientError(const ImageGradients& g, int margin,
                        const std::function<double(double, double)>& fu,
                        const std::function<double(double, double)>& fv) {
  double worst = 0.0;
  for (int v = margin; v < g.height - margin; ++v) {
    for (int u = margin; u < g.width - margin; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * g.width + u;
      worst = std::max(worst, std::abs(g.du[k] - fu(u, v)));
      worst = std::max(worst, std::abs(g.dv[k] - fv(u, v)));
    }
  }
  return worst;
}

const GradientFilter kFilters[] = {GradientFilter::kCentral, GradientFilter::kSobel,
                                   GradientFilter::kScharr, GradientFilter::kGaussianDerivative};

TEST(ImageGradient, LinearRampHasItsExactSlope) {
  const int w = 48, h = 36;
  const auto ramp = [](double u, double v) { return 40.0 + 3.0 * u - 2.0 * v; };
  const std::vector<float> image = Sample(w, h, ramp);
  for (const GradientFilter filter : kFilters) {
    for (const double sigma : {0.0, 1.0, 2.0}) {
      ImageGradientFilter f({sigma, filter});
      ImageGradients g;
      f.Compute(image.data(), w, h, &g);
      // Interior: the normalised symmetric kernels keep a ramp unchanged, differences are exact.
      const int margin = static_cast<int>(f.kernel().size() / 2) + 1;
      EXPECT_LT(
          MaxGradientError(
              g, margin, [](double, double) { return 3.0; }, [](double, double) { return -2.0; }),
          2e-4)
          << ToString(filter) << " sigma " << sigma;
      if (sigma == 0.0) {
        // Without blur the one-sided differences at the edges are exact for a ramp too (Sobel and
        // Scharr smooth across with clamped indices, which keeps a constant slope; the Gaussian
        // derivative falls back to the central difference).
        EXPECT_LT(
            MaxGradientError(
                g, 0, [](double, double) { return 3.0; }, [](double, double) { return -2.0; }),
            2e-4)
            << ToString(filter);
      }
    }
  }
}

TEST(ImageGradient, QuadraticHasItsExactGradientInTheInterior) {
  const int w = 40, h = 30;
  // f = c + a u^2 + b u v + d v^2: central differences of a quadratic are exact, the across
  // smoothing of Sobel/Scharr averages a linear function (exact), a symmetric normalised blur
  // adds a constant (the kernel's variance times a + d), and the odd derivative-of-Gaussian
  // kernel with sum o D_o = 1 maps u^2 to 2u exactly (sum o^2 D_o = 0).
  const double a = 0.04, b = 0.03, d = -0.025;
  const auto f = [&](double u, double v) { return 60.0 + a * u * u + b * u * v + d * v * v; };
  const auto fu = [&](double u, double v) { return 2 * a * u + b * v; };
  const auto fv = [&](double u, double v) { return b * u + 2 * d * v; };
  const std::vector<float> image = Sample(w, h, f);
  for (const GradientFilter filter : kFilters) {
    for (const double sigma : {0.0, 1.0, 1.5}) {
      ImageGradientFilter flt({sigma, filter, /*second_derivatives=*/true});
      ImageGradients g;
      flt.Compute(image.data(), w, h, &g);
      const int margin = static_cast<int>(flt.kernel().size() / 2) + 1;
      // Tolerance: float rounding of values up to ~150 grey levels.
      EXPECT_LT(MaxGradientError(g, margin, fu, fv), 1e-4)
          << ToString(filter) << " sigma " << sigma;
      // Second derivatives: 2a, b, 2d everywhere in the interior.
      ASSERT_EQ(g.duu.size(), image.size());
      for (int v = margin; v < h - margin; ++v) {
        for (int u = margin; u < w - margin; ++u) {
          const std::size_t k = static_cast<std::size_t>(v) * w + u;
          ASSERT_NEAR(g.duu[k], 2 * a, 2e-4)
              << ToString(filter) << " sigma " << sigma << " " << u << "," << v;
          ASSERT_NEAR(g.duv[k], b, 2e-4) << ToString(filter) << " sigma " << sigma;
          ASSERT_NEAR(g.dvv[k], 2 * d, 2e-4) << ToString(filter) << " sigma " << sigma;
        }
      }
    }
  }
  // Without the option the second derivatives are not computed.
  ImageGradientFilter first_only({1.0, GradientFilter::kGaussianDerivative, false});
  ImageGradients g1;
  first_only.Compute(image.data(), w, h, &g1);
  EXPECT_TRUE(g1.duu.empty());
}

TEST(ImageGradient, GaussianKernelIsNormalisedSymmetricWithTheRequestedWidth) {
  // (For sigma < 1 a sampled Gaussian is markedly narrower than sigma: 0.215 px^2 at 0.5.)
  for (const double sigma : {1.0, 1.5, 2.5}) {
    ImageGradientFilter f({sigma, GradientFilter::kCentral});
    const std::vector<float>& k = f.kernel();
    const std::vector<float>& d = f.derivative_kernel();
    const int r = static_cast<int>(k.size() / 2);
    EXPECT_EQ(r, static_cast<int>(std::ceil(3 * sigma)));
    ASSERT_EQ(d.size(), k.size());
    double slope = 0.0;
    for (int i = -r; i <= r; ++i) {
      EXPECT_EQ(d[i + r], -d[r - i]);  // odd
      slope += i * d[i + r];
    }
    EXPECT_NEAR(slope, 1.0, 1e-6);  // a unit ramp has slope 1
    EXPECT_NEAR(std::accumulate(k.begin(), k.end(), 0.0), 1.0, 1e-6);
    double var = 0.0;
    for (int i = -r; i <= r; ++i) {
      EXPECT_EQ(k[i + r], k[r - i]);
      var += k[i + r] * i * i;
    }
    // Truncation at 3 sigma removes 0.3 % of the mass: the variance is within 3 % of sigma^2.
    EXPECT_NEAR(var, sigma * sigma, 0.03 * sigma * sigma) << sigma;
  }
  ImageGradientFilter none({0.0, GradientFilter::kCentral});
  EXPECT_EQ(none.kernel(), std::vector<float>{1.0f});
  EXPECT_TRUE(none.derivative_kernel().empty());
}

TEST(ImageGradient, BlurOfAnImpulseIsTheSeparableKernel) {
  const int w = 21, h = 17;
  std::vector<float> image(w * h, 0.0f);
  image[8 * w + 10] = 1.0f;
  ImageGradientFilter f({1.0, GradientFilter::kCentral});
  std::vector<float> out;
  f.Blur(image.data(), w, h, &out);
  const std::vector<float>& k = f.kernel();
  const int r = static_cast<int>(k.size() / 2);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int du = u - 10, dv = v - 8;
      const double expected =
          (std::abs(du) <= r && std::abs(dv) <= r) ? k[du + r] * k[dv + r] : 0.0;
      EXPECT_NEAR(out[v * w + u], expected, 1e-7) << u << "," << v;
    }
  }
}

TEST(ImageGradient, GaussianDerivativeIsTheDerivativeOfTheGaussianInterpolant) {
  // B(x, y) = sum_ij g(x - i) g(y - j) I(i, j) (g: the normalised Gaussian of the blur,
  // truncated at its radius): its exact derivative at the pixel centres, sum g'(u - i) g(v - j)
  // I(i, j) with g' = -x g / sigma^2, is what kGaussianDerivative returns (interior pixels of a
  // random image).
  const int w = 30, h = 20;
  std::uniform_real_distribution<double> dist(0.0, 255.0);
  std::vector<float> image(w * h);
  for (float& x : image) x = static_cast<float>(dist(testing::TestRng()));
  const double sigma = 1.2;
  ImageGradientFilter f({sigma, GradientFilter::kGaussianDerivative, /*second_derivatives=*/true});
  ImageGradients g;
  f.Compute(image.data(), w, h, &g);
  const int r = static_cast<int>(f.kernel().size() / 2);
  double norm = 0.0;
  for (int o = -r; o <= r; ++o) norm += std::exp(-0.5 * o * o / (sigma * sigma));
  auto gauss = [&](int x) {
    return std::abs(x) <= r ? std::exp(-0.5 * x * x / (sigma * sigma)) / norm : 0.0;
  };
  auto dgauss = [&](int x) { return -x / (sigma * sigma) * gauss(x); };
  auto d2gauss = [&](int x) {
    return (x * x / (sigma * sigma) - 1.0) / (sigma * sigma) * gauss(x);
  };
  for (int v = r; v < h - r; ++v) {
    for (int u = r; u < w - r; ++u) {
      double b = 0.0, du = 0.0, dv = 0.0, duu = 0.0, duv = 0.0, dvv = 0.0;
      for (int j = 0; j < h; ++j) {
        for (int i = 0; i < w; ++i) {
          const double I = image[j * w + i];
          b += gauss(u - i) * gauss(v - j) * I;
          du += dgauss(u - i) * gauss(v - j) * I;
          dv += gauss(u - i) * dgauss(v - j) * I;
          duu += d2gauss(u - i) * gauss(v - j) * I;
          duv += dgauss(u - i) * dgauss(v - j) * I;
          dvv += gauss(u - i) * d2gauss(v - j) * I;
        }
      }
      // Second derivatives: the sampled G'' is normalised to zero sum and sum o^2 G''_o = 2 (exact
      // on quadratics) rather than taken as is; the two differ by up to 2 % at sigma = 1.2
      // (truncation), relative to the largest second derivative.
      EXPECT_NEAR(g.duu[v * w + u], duu, 0.02 * (std::abs(duu) + 10)) << u << "," << v;
      EXPECT_NEAR(g.duv[v * w + u], duv, 0.005 * (std::abs(duv) + 10)) << u << "," << v;
      EXPECT_NEAR(g.dvv[v * w + u], dvv, 0.02 * (std::abs(dvv) + 10)) << u << "," << v;
      // The kernel is normalised to the ramp slope instead of by sigma^2: they differ by the
      // ratio of the truncated sampled Gaussian's variance to sigma^2 (0.998 here), plus float
      // rounding.
      EXPECT_NEAR(g.du[v * w + u], du, 5e-3 * std::abs(du) + 1e-3) << u << "," << v;
      EXPECT_NEAR(g.dv[v * w + u], dv, 5e-3 * std::abs(dv) + 1e-3) << u << "," << v;
      EXPECT_NEAR(g.smoothed[v * w + u], b, 1e-3);
    }
  }
}

TEST(ImageGradient, ConstantImageHasZeroGradientEverywhere) {
  const int w = 9, h = 7;
  const std::vector<float> image(w * h, 128.0f);
  for (const GradientFilter filter : kFilters) {
    ImageGradientFilter f({1.0, filter});
    ImageGradients g;
    f.Compute(image.data(), w, h, &g);
    for (std::size_t k = 0; k < image.size(); ++k) {
      EXPECT_NEAR(g.smoothed[k], 128.0f, 1e-4f);
      EXPECT_NEAR(g.du[k], 0.0f, 1e-4f);
      EXPECT_NEAR(g.dv[k], 0.0f, 1e-4f);
    }
  }
}

TEST(ImageGradient, ReusesItsBuffers) {
  const int w = 32, h = 24;
  const std::vector<float> image = Sample(w, h, [](double u, double v) { return u * v; });
  ImageGradientFilter f({1.0, GradientFilter::kCentral});
  ImageGradients g;
  f.Compute(image.data(), w, h, &g);
  const float* du = g.du.data();
  const float* smoothed = g.smoothed.data();
  f.Compute(image.data(), w, h, &g);
  EXPECT_EQ(g.du.data(), du);
  EXPECT_EQ(g.smoothed.data(), smoothed);
}

TEST(ImageGradient, OnePixelWideImagesHaveZeroDerivativeAlongIt) {
  const std::vector<float> column = {1.0f, 3.0f, 5.0f};
  ImageGradientFilter f({0.0, GradientFilter::kCentral});
  ImageGradients g;
  f.Compute(column.data(), 1, 3, &g);
  for (int v = 0; v < 3; ++v) {
    EXPECT_EQ(g.du[v], 0.0f);
    EXPECT_FLOAT_EQ(g.dv[v], 2.0f);
  }
}

TEST(GradientOptions, CheckRejectsBadSigma) {
  std::string why;
  EXPECT_TRUE(GradientOptions{}.Check(&why));
  EXPECT_FALSE((GradientOptions{-1.0, GradientFilter::kCentral}.Check(&why)));
  EXPECT_NE(why.find("blur_sigma"), std::string::npos);
  EXPECT_FALSE((GradientOptions{std::nan(""), GradientFilter::kCentral}.Check(nullptr)));
  EXPECT_THROW(ImageGradientFilter({20.0, GradientFilter::kCentral}), InputError);
}

}  // namespace
}  // namespace autotour::features
