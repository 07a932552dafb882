#pragma once

// Pinhole intrinsics of the virtual camera (paper Eq. 10) and the command-line parsers of
// `--size WxH`, `--fov DEG` and `--intrinsics fx,fy,cx,cy` (DESIGN.md, "Conventions").
//
// Pixel convention: pixel (u, v) (column u, row v, both from 0) has its *centre* at the integer
// coordinates (u, v); the image covers [-0.5, W - 0.5] x [-0.5, H - 0.5]. Camera frame: x right,
// y down, z forward (OpenCV/ViSP).

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace autotour {

// Image size in pixels.
struct ImageSize {
  int width = 320;
  int height = 240;
};

// Largest accepted image side in pixels (a typo such as 320000x240 would otherwise allocate
// gigabytes and crash instead of failing with a message).
inline constexpr int kMaxImageSide = 16384;

// Pinhole camera: u = fx x/z + cx, v = fy y/z + cy (paper Eq. 10 with alpha_u = fx, alpha_v = fy,
// u0 = cx, v0 = cy), all in pixels. Default: 320x240, 60 degrees horizontal field of view.
struct Intrinsics {
  int width = 320;                // pixels
  int height = 240;               // pixels
  double fx = 277.1281292110204;  // focal length along x, pixels
  double fy = 277.1281292110204;  // focal length along y, pixels
  double cx = 159.5;              // principal point, pixels ((W - 1) / 2 by default)
  double cy = 119.5;              // principal point, pixels ((H - 1) / 2 by default)

  // Square pixels from a horizontal field of view in degrees (DESIGN.md): fx = fy = (W/2) /
  // tan(hfov/2), cx = (W - 1)/2, cy = (H - 1)/2, so that the left edge of the image (u = -0.5)
  // is at x/z = -tan(hfov/2). Throws InputError (where "--fov") unless hfov is in (0, 180), and
  // (where "--size") unless 0 < width, height <= kMaxImageSide.
  static Intrinsics FromFov(int width, int height, double hfov_deg);

  // Pixel coordinates of a point in the camera frame (camera units). The caller ensures z > 0
  // (points behind the camera have no image); no check here, this is the renderer's inner loop.
  Eigen::Vector2d Project(const Eigen::Vector3d& x_in_cam) const {
    return {fx * x_in_cam.x() / x_in_cam.z() + cx, fy * x_in_cam.y() / x_in_cam.z() + cy};
  }

  // The point of the camera frame seen at pixel (u, v) with the given depth. Depth is the z
  // coordinate (distance along the optical axis, as in the renderer's depth image), not the
  // distance to the optical centre. Project(Unproject(u, v, d)) = (u, v).
  Eigen::Vector3d Unproject(double u, double v, double depth) const {
    return {(u - cx) / fx * depth, (v - cy) / fy * depth, depth};
  }

  // Normalised image coordinates (x, y) = (X/Z, Y/Z) of pixel (u, v) (inverse of Eq. 10).
  Eigen::Vector2d Normalize(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy}; }

  // Horizontal and vertical fields of view, degrees: the angles subtended at the optical centre
  // by the pixel area [-0.5, W - 0.5] (resp. [-0.5, H - 0.5]) along the image axes,
  // atan((cx + 0.5)/fx) + atan((W - 0.5 - cx)/fx); equal to FromFov's hfov_deg for its output.
  double HorizontalFovDeg() const;
  double VerticalFovDeg() const;

  // True when usable: 0 < width, height <= kMaxImageSide, fx, fy finite and > 0, cx, cy finite,
  // both fields of view in (0, 180) degrees. Otherwise false with the reason in *why (if given).
  bool Check(std::string* why) const;
};

// Parses `--size WxH` ("320x240": two positive integers separated by 'x'), each side at most
// kMaxImageSide. Throws InputError(what, flag) on anything else.
ImageSize ParseSize(std::string_view text, std::string_view flag = "--size");

// Parses `--intrinsics fx,fy,cx,cy` (pixels) for an image of the given size. Throws
// InputError(what, flag) unless there are exactly four finite numbers with fx, fy > 0.
Intrinsics ParseIntrinsics(std::string_view text, ImageSize size,
                           std::string_view flag = "--intrinsics");

// Parses exactly `count` comma-separated finite decimal numbers ("1,-2.5,3e2"; spaces around
// the numbers are allowed). Throws InputError(what, flag) otherwise. Shared by the flag parsers
// of this module (`--intrinsics`, `--pose`, `--up`).
std::vector<double> ParseNumberList(std::string_view text, int count, std::string_view flag);

// ParseNumberList with the count fixed at compile time: auto [a, b] = ParseNumbers<2>(...).
template <int N>
std::array<double, N> ParseNumbers(std::string_view text, std::string_view flag) {
  const std::vector<double> values = ParseNumberList(text, N, flag);
  std::array<double, N> out;
  for (int i = 0; i < N; ++i) out[i] = values[i];
  return out;
}

}  // namespace autotour
