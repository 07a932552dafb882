#include "autotour/features/image_gradient.h"

#include <algorithm>
#include <cmath>

#include "autotour/core/error.h"

namespace autotour::features {

const char* ToString(GradientFilter filter) { return NameOf(kGradientFilterNames, filter); }

std::optional<GradientFilter> ParseGradientFilter(std::string_view name) {
  return ValueOf(kGradientFilterNames, name);
}

bool GradientOptions::Check(std::string* why) const {
  if (!(blur_sigma >= 0.0 && blur_sigma <= 10.0)) {
    if (why != nullptr) *why = "blur_sigma must be in [0, 10] pixels";
    return false;
  }
  return true;
}

ImageGradientFilter::ImageGradientFilter(GradientOptions options) : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError(why, "gradient options");
  const double sigma = options_.blur_sigma;
  if (sigma <= 0.0) {
    kernel_ = {1.0f};
    return;
  }
  // Sampled Gaussian, radius ceil(3 sigma), normalised to sum 1 (so constants and, the kernel
  // being symmetric, linear ramps pass unchanged).
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> w(2 * radius + 1);
  double sum = 0.0;
  for (int i = -radius; i <= radius; ++i) {
    w[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
    sum += w[i + radius];
  }
  kernel_.resize(w.size());
  for (std::size_t i = 0; i < w.size(); ++i) kernel_[i] = static_cast<float>(w[i] / sum);
  // Derivative of the Gaussian, D_o proportional to o G(o), normalised to sum_o o D_o = 1.
  double moment = 0.0;
  for (int i = -radius; i <= radius; ++i) moment += static_cast<double>(i) * i * w[i + radius];
  derivative_kernel_.resize(w.size());
  for (int i = -radius; i <= radius; ++i) {
    derivative_kernel_[i + radius] = static_cast<float>(i * w[i + radius] / moment);
  }
  // Second derivative: (o^2 - m) G(o), m = sum o^2 G / sum G (zero sum), scaled so that
  // sum o^2 D2_o = 2 (u^2 -> 2).
  const double m = moment / sum;
  double m2 = 0.0;
  for (int i = -radius; i <= radius; ++i)
    m2 += static_cast<double>(i) * i * (i * i - m) * w[i + radius];
  second_kernel_.resize(w.size());
  for (int i = -radius; i <= radius; ++i) {
    second_kernel_[i + radius] = static_cast<float>(2.0 * (i * i - m) * w[i + radius] / m2);
  }
}

void ImageGradientFilter::HorizontalPass(const float* image, int width, int height,
                                         const std::vector<float>& kernel, float* out) const {
  const int radius = static_cast<int>(kernel.size() / 2);
  const float* k = kernel.data() + radius;  // k[j], j in [-radius, radius]
  // The kernels are symmetric (Gaussian, its second derivative) or antisymmetric (its first
  // derivative): pair the taps j and -j.
  const bool odd = radius > 0 && k[radius] == -k[-radius];
  const float sign = odd ? -1.0f : 1.0f;
  const int lo = std::min(radius, width), hi = std::max(lo, width - radius);
  for (int v = 0; v < height; ++v) {
    const float* row = image + static_cast<std::size_t>(v) * width;
    float* dst = out + static_cast<std::size_t>(v) * width;
    auto clamped = [&](int u) {
      float s = 0.0f;
      for (int j = -radius; j <= radius; ++j) s += k[j] * row[std::clamp(u + j, 0, width - 1)];
      return s;
    };
    for (int u = 0; u < lo; ++u) dst[u] = clamped(u);
    // Interior: tap by tap over the whole run (vectorises along u), no clamping.
    for (int u = lo; u < hi; ++u) dst[u] = k[0] * row[u];
    for (int j = 1; j <= radius; ++j) {
      const float kj = k[j];
      for (int u = lo; u < hi; ++u) dst[u] += kj * (row[u + j] + sign * row[u - j]);
    }
    for (int u = hi; u < width; ++u) dst[u] = clamped(u);
  }
}

void ImageGradientFilter::VerticalPass(const float* in, int width, int height,
                                       const std::vector<float>& kernel, float* out) const {
  const int radius = static_cast<int>(kernel.size() / 2);
  const float* k = kernel.data() + radius;
  const bool odd = radius > 0 && k[radius] == -k[-radius];
  const float sign = odd ? -1.0f : 1.0f;
  auto row = [&](int v) {
    return in + static_cast<std::size_t>(std::clamp(v, 0, height - 1)) * width;
  };
  for (int v = 0; v < height; ++v) {
    float* dst = out + static_cast<std::size_t>(v) * width;
    const float* mid = row(v);
    for (int u = 0; u < width; ++u) dst[u] = k[0] * mid[u];
    for (int j = 1; j <= radius; ++j) {
      const float* down = row(v + j);
      const float* up = row(v - j);
      const float kj = k[j];
      for (int u = 0; u < width; ++u) dst[u] += kj * (down[u] + sign * up[u]);
    }
  }
}

void ImageGradientFilter::Blur(const float* image, int width, int height,
                               std::vector<float>* smoothed) {
  AT_CHECK(width >= 1 && height >= 1);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  smoothed->resize(n);
  float* out = smoothed->data();
  const int radius = static_cast<int>(kernel_.size() / 2);
  if (radius == 0) {
    std::copy(image, image + n, out);
    return;
  }
  tmp_.resize(n);
  HorizontalPass(image, width, height, kernel_, tmp_.data());
  VerticalPass(tmp_.data(), width, height, kernel_, out);
}

namespace {

// Central difference along u of row `row` into dst (one-sided at the ends).
void DiffRow(const float* row, int width, float* dst) {
  if (width == 1) {
    dst[0] = 0.0f;
    return;
  }
  dst[0] = row[1] - row[0];
  for (int u = 1; u + 1 < width; ++u) dst[u] = 0.5f * (row[u + 1] - row[u - 1]);
  dst[width - 1] = row[width - 1] - row[width - 2];
}

// Second and cross central differences of b (indices clamped at the edges): [1 -2 1] along u and
// v, and the central difference along v of the central difference along u.
void SecondDifferences(const float* b, int width, int height, ImageGradients* out) {
  auto at = [&](int u, int v) {
    return b[static_cast<std::size_t>(std::clamp(v, 0, height - 1)) * width +
             std::clamp(u, 0, width - 1)];
  };
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * width + u;
      const float c = at(u, v);
      out->duu[k] = at(u + 1, v) - 2.0f * c + at(u - 1, v);
      out->dvv[k] = at(u, v + 1) - 2.0f * c + at(u, v - 1);
      out->duv[k] =
          0.25f * (at(u + 1, v + 1) - at(u + 1, v - 1) - at(u - 1, v + 1) + at(u - 1, v - 1));
    }
  }
}

}  // namespace

void ImageGradientFilter::Compute(const float* image, int width, int height, ImageGradients* out) {
  Blur(image, width, height, &out->smoothed);  // leaves G_sigma along u of the image in tmp_
  out->width = width;
  out->height = height;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  out->du.resize(n);
  out->dv.resize(n);
  const bool second = options_.second_derivatives;
  if (second) {
    out->duu.resize(n);
    out->duv.resize(n);
    out->dvv.resize(n);
  } else {
    out->duu.clear();
    out->duv.clear();
    out->dvv.clear();
  }
  if (options_.filter == GradientFilter::kGaussianDerivative && !derivative_kernel_.empty()) {
    // dB/du = G_v (D_u I), dB/dv = D_v (G_u I): derivative of the Gaussian interpolant.
    tmp2_.resize(n);
    HorizontalPass(image, width, height, derivative_kernel_, tmp2_.data());
    VerticalPass(tmp2_.data(), width, height, kernel_, out->du.data());
    VerticalPass(tmp_.data(), width, height, derivative_kernel_, out->dv.data());
    if (second) {
      tmp3_.resize(n);
      HorizontalPass(image, width, height, second_kernel_, tmp3_.data());
      VerticalPass(tmp3_.data(), width, height, kernel_, out->duu.data());
      VerticalPass(tmp2_.data(), width, height, derivative_kernel_, out->duv.data());
      VerticalPass(tmp_.data(), width, height, second_kernel_, out->dvv.data());
    }
    return;
  }
  if (second) SecondDifferences(out->smoothed.data(), width, height, out);
  const float* b = out->smoothed.data();
  float* du = out->du.data();
  float* dv = out->dv.data();
  // Plain central differences (the Sobel and Scharr variants smooth them across below).
  for (int v = 0; v < height; ++v)
    DiffRow(b + static_cast<std::size_t>(v) * width, width,
            du + static_cast<std::size_t>(v) * width);
  for (int v = 0; v < height; ++v) {
    float* dst = dv + static_cast<std::size_t>(v) * width;
    if (height == 1) {
      std::fill(dst, dst + width, 0.0f);
      continue;
    }
    const int v0 = v == 0 ? 0 : (v == height - 1 ? height - 2 : v - 1);
    const int v1 = v == 0 ? 1 : (v == height - 1 ? height - 1 : v + 1);
    const float scale = (v == 0 || v == height - 1) ? 1.0f : 0.5f;
    const float* r0 = b + static_cast<std::size_t>(v0) * width;
    const float* r1 = b + static_cast<std::size_t>(v1) * width;
    for (int u = 0; u < width; ++u) dst[u] = scale * (r1[u] - r0[u]);
  }
  if (options_.filter != GradientFilter::kSobel && options_.filter != GradientFilter::kScharr)
    return;
  // Across-smoothing [c, 1 - 2c, c]: Sobel c = 1/4, Scharr c = 3/16; indices clamped.
  const float c = options_.filter == GradientFilter::kSobel ? 0.25f : 0.1875f;
  const float m = 1.0f - 2.0f * c;
  tmp_.resize(n);
  // du: smooth along v (rows).
  std::copy(du, du + n, tmp_.data());
  for (int v = 0; v < height; ++v) {
    const float* up = tmp_.data() + static_cast<std::size_t>(std::max(v - 1, 0)) * width;
    const float* mid = tmp_.data() + static_cast<std::size_t>(v) * width;
    const float* down = tmp_.data() + static_cast<std::size_t>(std::min(v + 1, height - 1)) * width;
    float* dst = du + static_cast<std::size_t>(v) * width;
    for (int u = 0; u < width; ++u) dst[u] = c * up[u] + m * mid[u] + c * down[u];
  }
  // dv: smooth along u (columns).
  std::copy(dv, dv + n, tmp_.data());
  for (int v = 0; v < height; ++v) {
    const float* src = tmp_.data() + static_cast<std::size_t>(v) * width;
    float* dst = dv + static_cast<std::size_t>(v) * width;
    for (int u = 0; u < width; ++u) {
      dst[u] = c * src[std::max(u - 1, 0)] + m * src[u] + c * src[std::min(u + 1, width - 1)];
    }
  }
}

}  // namespace autotour::features
