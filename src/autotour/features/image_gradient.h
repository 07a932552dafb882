#pragma once

// Image gradients of the luminance for the entropy derivatives (paper Eq. 8: the nabla I of
// L_I = nabla I L_u).
//
// Filter. An optional Gaussian pre-blur of standard deviation sigma (pixels; separable, kernel
// radius ceil(3 sigma), weights normalised to sum 1), then a derivative stencil:
//   kCentral:  dI/du(u, v) = (B(u+1, v) - B(u-1, v)) / 2,
//   kSobel:    the central difference smoothed across by [1 2 1] / 4,
//   kScharr:   the central difference smoothed across by [3 10 3] / 16,
//   kGaussianDerivative: dB/du = (G'_sigma along u) (G_sigma along v) * I, the derivative of the
//              Gaussian-interpolated image B(x) = sum_k G_sigma(x - k) I(k) at the pixel centres
//              (ViSP's getGradXGauss2D; needs sigma > 0, falls back to kCentral at sigma = 0),
// where B is the blurred image (dI/dv likewise with the roles swapped). Every stencil is
// normalised so that it returns the exact slope of a linear ramp (for kGaussianDerivative:
// sum_k k D_k = -1 for the sampled derivative kernel D), and the exact gradient of any quadratic
// in the interior (the central difference of a quadratic is exact; a symmetric normalised blur adds
// a constant to it). Units: grey levels (of the input, e.g. luminance 0..255) per pixel; u to the
// right (columns), v down (rows).
//
// Why kGaussianDerivative is the default: the entropy derivative sums, over pixels,
// phi'(s_u) dB/du; for a translating image this sum telescopes to the exact change of the
// histogram only if dB/du is the derivative of the function whose samples are B. The central
// difference of B is not, by ~20 % at the peak of a sharp edge blurred with sigma = 1 (it averages
// the kernel over two pixels), which biases the derivative at high-contrast edges (white
// background silhouettes); the Gaussian derivative is, exactly (docs/entropy.md).
//
// Why a pre-blur: a splatted image is piecewise constant (one point's colour per splat), so its
// raw differences are dominated by the splat edges and are not the derivative of the image with
// respect to a sub-pixel motion; a Gaussian of sigma ~ 1 px turns the image into a function whose
// differences are (DESIGN.md, "Notes on the method"). The entropy module computes the histogram
// of the same blurred image B, so that E and its derivatives belong to one function.
//
// Second derivatives (when GradientOptions::second_derivatives): for kGaussianDerivative, the
// second derivatives of the Gaussian interpolant, (G''_u G_v), (G'_u G'_v), (G_u G''_v) * I with
// the sampled G'' normalised to sum 0 and sum o^2 G''_o = 2 (exact on quadratics); for the other
// filters, the second and cross central differences of B, [1 -2 1] and
// (B(u+1,v+1) - B(u+1,v-1) - B(u-1,v+1) + B(u-1,v-1)) / 4 (also exact on quadratics). Units:
// grey levels per pixel^2. The entropy Hessian's image term (entropy_model.h) uses them.
//
// Borders: the blur replicates the edge pixels (clamp-to-edge); the derivative at the first and
// last column (row) is the one-sided difference B(1) - B(0) (resp. B(W-1) - B(W-2)), and the
// across-smoothing of Sobel/Scharr clamps its indices. Images of one pixel along an axis have a
// zero derivative along it.
//
// Workspace: ImageGradientFilter keeps its kernel and intermediate buffer, and Compute() reuses
// the output vectors (no allocation once the image size is stable; none inside pixel loops).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/core/enum_names.h"

namespace autotour::features {

// The derivative stencil applied after the pre-blur (see the top of this file).
enum class GradientFilter { kCentral, kSobel, kScharr, kGaussianDerivative };

// Names of the filters (config "entropy.filter"; core/enum_names.h).
inline constexpr EnumName<GradientFilter> kGradientFilterNames[] = {
    {GradientFilter::kCentral, "central"},
    {GradientFilter::kSobel, "sobel"},
    {GradientFilter::kScharr, "scharr"},
    {GradientFilter::kGaussianDerivative, "gaussian-derivative"}};
// Name of a filter ("central", "sobel", "scharr", "gaussian-derivative").
const char* ToString(GradientFilter filter);
std::optional<GradientFilter> ParseGradientFilter(std::string_view name);

struct GradientOptions {
  // Standard deviation of the Gaussian pre-blur, pixels; 0 = no blur. At most 10.
  double blur_sigma = 1.0;
  // Derivative stencil (see the top of this file).
  GradientFilter filter = GradientFilter::kGaussianDerivative;
  // Also compute the second derivatives duu, duv, dvv.
  bool second_derivatives = false;
  // True when usable (0 <= blur_sigma <= 10, finite); otherwise false with the reason in *why.
  bool Check(std::string* why) const;
};

// The blurred image and its first derivatives, row-major, width * height entries each.
struct ImageGradients {
  int width = 0;
  int height = 0;
  std::vector<float> smoothed;  // B: the input after the Gaussian pre-blur (a copy if sigma = 0)
  std::vector<float> du;        // dB/du, grey levels per pixel (u: column, to the right)
  std::vector<float> dv;        // dB/dv, grey levels per pixel (v: row, downwards)
  // Second derivatives d2B/du2, d2B/dudv, d2B/dv2 (grey levels per pixel^2); empty unless
  // GradientOptions::second_derivatives.
  std::vector<float> duu, duv, dvv;
};

// The Gaussian pre-blur and gradient stencil, with reusable buffers.
class ImageGradientFilter {
 public:
  // Throws InputError(why, "gradient options") when options.Check fails.
  explicit ImageGradientFilter(GradientOptions options = {});

  // Blurs `image` (width * height floats, row-major) and differentiates it into *out (resized;
  // its buffers are reused across calls). width, height >= 1.
  void Compute(const float* image, int width, int height, ImageGradients* out);

  // Only the blur: writes B into *smoothed (resized). Used where no derivative is needed (the
  // entropy alone).
  void Blur(const float* image, int width, int height, std::vector<float>* smoothed);

  const GradientOptions& options() const { return options_; }
  // The normalised 1-D Gaussian weights, index 0 at offset -radius (a single 1 when sigma = 0).
  const std::vector<float>& kernel() const { return kernel_; }
  // The sampled derivative-of-Gaussian weights D_o = o G(o) / sum_o o^2 G(o), index 0 at offset
  // o = -radius, applied as dB/du(u) = sum_o D_o I(u + o) (so sum_o o D_o = 1: a unit ramp has
  // slope 1; the truncated sampled Gaussian's variance is within 0.5 % of sigma^2 for sigma >= 1,
  // so this is the derivative of the Gaussian interpolant to that accuracy); empty at sigma = 0.
  const std::vector<float>& derivative_kernel() const { return derivative_kernel_; }
  // The sampled second derivative of the Gaussian, (o^2 - m) G(o) scaled to sum_o o^2 D2_o = 2,
  // m making sum_o D2_o = 0; applied like derivative_kernel(); empty when sigma = 0.
  const std::vector<float>& second_derivative_kernel() const { return second_kernel_; }

 private:
  // out[u] = sum_j k[j] row[clamp(u + j - r)] along each row (r = kernel radius).
  void HorizontalPass(const float* image, int width, int height, const std::vector<float>& k,
                      float* out) const;
  // out[v] = sum_j k[j] in[clamp(v + j - r)] along each column, whole rows at a time.
  void VerticalPass(const float* in, int width, int height, const std::vector<float>& k,
                    float* out) const;

  GradientOptions options_;
  std::vector<float> kernel_;
  std::vector<float> derivative_kernel_;
  std::vector<float> second_kernel_;
  std::vector<float> tmp_;   // horizontal pass of the separable blur
  std::vector<float> tmp2_;  // horizontal derivative pass (kGaussianDerivative)
  std::vector<float> tmp3_;  // horizontal second-derivative pass
};

}  // namespace autotour::features
