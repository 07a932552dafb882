#include "autotour/features/image_gradient.h"

#include <algorithm>
#include <cmath>

#include "autotour/core/error.h"

namespace autotour::features {

const char* ToString(GradientFilter filter) {
  switch (filter) {
    case GradientFilter::kCentral: return "central";
    case GradientFilter::kSobel: return "sobel";
    case GradientFilter::kScharr: return "scharr";
    case GradientFilter::kGaussianDerivative: return "gaussian-derivative";
  }
  return "?";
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

namespace {

// One kernel of a fused pass: its centre weight pointer (k[j], j in [-radius, radius]), its parity
// (the kernels are symmetric, like the Gaussian and its second derivative, or antisymmetric, like
// its first derivative: the taps j and -j are paired) and its output.
struct Tap {
  const float* k;
  float sign;
  float* out;
};

Tap MakeTap(const std::vector<float>& kernel, float* out) {
  const int radius = static_cast<int>(kernel.size() / 2);
  const float* k = kernel.data() + radius;
  const bool odd = radius > 0 && k[radius] == -k[-radius];
  return {k, odd ? -1.0f : 1.0f, out};
}

// dst_n[i] (+)= k_n[j] (a[i] + sign_n b[i]) for the N (1..3) kernels of a fused pass over a run of
// n pixels: the input taps a, b are loaded once for all kernels. Out of line with restrict
// pointers so that the loop vectorises. `first` writes instead of adding (the centre tap, b = a).
template <int N, bool kFirst>
[[gnu::noinline]] void RunTaps(int n, const float* __restrict a, const float* __restrict b,
                               const Tap* taps, int j, float* __restrict d0,
                               float* __restrict d1, float* __restrict d2) {
  const float k0 = taps[0].k[j], s0 = taps[0].sign;
  const float k1 = N > 1 ? taps[1].k[j] : 0.0f, s1 = N > 1 ? taps[1].sign : 0.0f;
  const float k2 = N > 2 ? taps[2].k[j] : 0.0f, s2 = N > 2 ? taps[2].sign : 0.0f;
  for (int i = 0; i < n; ++i) {
    if constexpr (kFirst) {
      d0[i] = k0 * a[i];
      if constexpr (N > 1) d1[i] = k1 * a[i];
      if constexpr (N > 2) d2[i] = k2 * a[i];
    } else {
      d0[i] += k0 * (a[i] + s0 * b[i]);
      if constexpr (N > 1) d1[i] += k1 * (a[i] + s1 * b[i]);
      if constexpr (N > 2) d2[i] += k2 * (a[i] + s2 * b[i]);
    }
  }
}

// out_n[u] = sum_j k_n[j] row[clamp(u + j)] along each row, for N kernels of the same radius at
// once. The interior goes tap by tap over the whole run (vectorises along u), without clamping;
// each output gets exactly the operations, in the same order, of a pass of its own.
template <int N>
void HorizontalPasses(const float* image, int width, int height, int radius, const Tap (&taps)[N]) {
  const int lo = std::min(radius, width), hi = std::max(lo, width - radius);
  for (int v = 0; v < height; ++v) {
    const std::size_t at = static_cast<std::size_t>(v) * width;
    const float* row = image + at;
    float* dst[3] = {taps[0].out + at, N > 1 ? taps[N > 1 ? 1 : 0].out + at : nullptr,
                     N > 2 ? taps[N > 2 ? 2 : 0].out + at : nullptr};
    for (int t = 0; t < N; ++t) {
      const float* k = taps[t].k;
      auto clamped = [&](int u) {
        float s = 0.0f;
        for (int j = -radius; j <= radius; ++j) s += k[j] * row[std::clamp(u + j, 0, width - 1)];
        return s;
      };
      for (int u = 0; u < lo; ++u) dst[t][u] = clamped(u);
      for (int u = hi; u < width; ++u) dst[t][u] = clamped(u);
    }
    const int n = hi - lo;
    if (n <= 0) continue;
    RunTaps<N, true>(n, row + lo, row + lo, taps, 0, dst[0] + lo, N > 1 ? dst[1] + lo : nullptr,
                     N > 2 ? dst[2] + lo : nullptr);
    for (int j = 1; j <= radius; ++j) {
      RunTaps<N, false>(n, row + lo + j, row + lo - j, taps, j, dst[0] + lo,
                        N > 1 ? dst[1] + lo : nullptr, N > 2 ? dst[2] + lo : nullptr);
    }
  }
}

// out_n[v] = sum_j k_n[j] in[clamp(v + j)] along each column, whole rows at a time, for N kernels
// of the same radius at once (each input row is loaded once per tap for all of them).
template <int N>
void VerticalPasses(const float* in, int width, int height, int radius, const Tap (&taps)[N]) {
  auto row = [&](int v) {
    return in + static_cast<std::size_t>(std::clamp(v, 0, height - 1)) * width;
  };
  for (int v = 0; v < height; ++v) {
    const std::size_t at = static_cast<std::size_t>(v) * width;
    float* d0 = taps[0].out + at;
    float* d1 = N > 1 ? taps[N > 1 ? 1 : 0].out + at : nullptr;
    float* d2 = N > 2 ? taps[N > 2 ? 2 : 0].out + at : nullptr;
    RunTaps<N, true>(width, row(v), row(v), taps, 0, d0, d1, d2);
    for (int j = 1; j <= radius; ++j) RunTaps<N, false>(width, row(v + j), row(v - j), taps, j, d0, d1, d2);
  }
}

}  // namespace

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
  HorizontalPasses<1>(image, width, height, radius, {MakeTap(kernel_, tmp_.data())});
  VerticalPasses<1>(tmp_.data(), width, height, radius, {MakeTap(kernel_, out)});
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
    // B = G_v (G_u I), dB/du = G_v (D_u I), dB/dv = D_v (G_u I): the derivatives of the Gaussian
    // interpolant; with second derivatives also (D2_u G_v, D_u D_v, G_u D2_v) I. The passes that
    // read the same input run fused (RunTaps): three horizontal passes over the image, then one
    // vertical pass per horizontal result.
    AT_CHECK(width >= 1 && height >= 1);
    const int radius = static_cast<int>(kernel_.size() / 2);
    out->smoothed.resize(n);
    tmp_.resize(n);
    tmp2_.resize(n);
    const Tap g_u = MakeTap(kernel_, tmp_.data()), d_u = MakeTap(derivative_kernel_, tmp2_.data());
    if (second) {
      tmp3_.resize(n);
      HorizontalPasses<3>(image, width, height, radius,
                          {g_u, d_u, MakeTap(second_kernel_, tmp3_.data())});
      VerticalPasses<3>(tmp_.data(), width, height, radius,
                        {MakeTap(kernel_, out->smoothed.data()),
                         MakeTap(derivative_kernel_, out->dv.data()),
                         MakeTap(second_kernel_, out->dvv.data())});
      VerticalPasses<2>(tmp2_.data(), width, height, radius,
                        {MakeTap(kernel_, out->du.data()),
                         MakeTap(derivative_kernel_, out->duv.data())});
      VerticalPasses<1>(tmp3_.data(), width, height, radius, {MakeTap(kernel_, out->duu.data())});
    } else {
      HorizontalPasses<2>(image, width, height, radius, {g_u, d_u});
      VerticalPasses<2>(tmp_.data(), width, height, radius,
                        {MakeTap(kernel_, out->smoothed.data()),
                         MakeTap(derivative_kernel_, out->dv.data())});
      VerticalPasses<1>(tmp2_.data(), width, height, radius, {MakeTap(kernel_, out->du.data())});
    }
    return;
  }
  Blur(image, width, height, &out->smoothed);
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
