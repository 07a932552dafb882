#include "autotour/camera/intrinsics.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <numbers>
#include <system_error>

#include "autotour/core/error.h"

namespace autotour {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool SizeOk(int width, int height) {
  return width > 0 && height > 0 && width <= kMaxImageSide && height <= kMaxImageSide;
}

// A positive decimal integer made of digits only (no sign, no spaces), at most kMaxImageSide.
bool ParseSide(std::string_view s, int* value) {
  if (s.empty() || s.size() > 6) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *value);
  return ec == std::errc() && ptr == s.data() + s.size() && *value > 0 && *value <= kMaxImageSide;
}

}  // namespace

Intrinsics Intrinsics::FromFov(int width, int height, double hfov_deg) {
  if (!SizeOk(width, height)) {
    throw InputError(fmt::format("image size must be between 1x1 and {0}x{0} pixels, got {1}x{2}",
                                 kMaxImageSide, width, height),
                     "--size");
  }
  if (!(hfov_deg > 0.0 && hfov_deg < 180.0)) {
    throw InputError(
        fmt::format("horizontal field of view must be in (0, 180) degrees, got {}", hfov_deg),
        "--fov");
  }
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * hfov_deg / kDegPerRad);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

double Intrinsics::HorizontalFovDeg() const {
  return (std::atan((cx + 0.5) / fx) + std::atan((width - 0.5 - cx) / fx)) * kDegPerRad;
}

double Intrinsics::VerticalFovDeg() const {
  return (std::atan((cy + 0.5) / fy) + std::atan((height - 0.5 - cy) / fy)) * kDegPerRad;
}

bool Intrinsics::Check(std::string* why) const {
  std::string reason;
  if (!SizeOk(width, height)) {
    reason = fmt::format("image size must be between 1x1 and {0}x{0} pixels, got {1}x{2}",
                         kMaxImageSide, width, height);
  } else if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0.0 && fy > 0.0)) {
    reason = fmt::format("focal lengths must be finite and positive, got fx={} fy={}", fx, fy);
  } else if (!(std::isfinite(cx) && std::isfinite(cy))) {
    reason = fmt::format("principal point must be finite, got cx={} cy={}", cx, cy);
  } else {
    const double h = HorizontalFovDeg(), v = VerticalFovDeg();
    if (!(h > 0.0 && h < 180.0 && v > 0.0 && v < 180.0)) {
      reason = fmt::format("fields of view must be in (0, 180) degrees, got {} x {}", h, v);
    }
  }
  if (reason.empty()) return true;
  if (why != nullptr) *why = std::move(reason);
  return false;
}

ImageSize ParseSize(std::string_view text, std::string_view flag) {
  const auto fail = [&]() -> InputError {
    return InputError(fmt::format("expected WxH with 1 <= W, H <= {}, e.g. 320x240, got '{}'",
                                  kMaxImageSide, text),
                      std::string(flag));
  };
  const std::size_t x = text.find('x');
  if (x == std::string_view::npos) throw fail();
  ImageSize size;
  if (!ParseSide(text.substr(0, x), &size.width) || !ParseSide(text.substr(x + 1), &size.height)) {
    throw fail();
  }
  return size;
}

std::vector<double> ParseNumberList(std::string_view text, int count, std::string_view flag) {
  const auto fail = [&](std::string_view detail) -> InputError {
    return InputError(
        fmt::format("expected {} comma-separated numbers, got '{}' ({})", count, text, detail),
        std::string(flag));
  };
  std::vector<double> values;
  std::string_view rest = text;
  while (true) {
    const std::size_t comma = rest.find(',');
    std::string_view token = Trim(rest.substr(0, comma));
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (token.empty() || ec != std::errc() || ptr != token.data() + token.size()) {
      throw fail(fmt::format("'{}' is not a number", token));
    }
    if (!std::isfinite(value)) throw fail(fmt::format("'{}' is not finite", token));
    values.push_back(value);
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  if (static_cast<int>(values.size()) != count) {
    throw fail(fmt::format("{} values", values.size()));
  }
  return values;
}

Intrinsics ParseIntrinsics(std::string_view text, ImageSize size, std::string_view flag) {
  const auto [fx, fy, cx, cy] = ParseNumbers<4>(text, flag);
  Intrinsics k;
  k.width = size.width;
  k.height = size.height;
  k.fx = fx;
  k.fy = fy;
  k.cx = cx;
  k.cy = cy;
  std::string why;
  if (!k.Check(&why)) throw InputError(why, std::string(flag));
  return k;
}

}  // namespace autotour
