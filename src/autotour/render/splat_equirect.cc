// The equirectangular projection: a 360-degree view around the camera, drawn one point at a time
// (it serves the obstacle view, not the hot path of the explorer's pinhole views).

#include <algorithm>
#include <bit>
#include <cmath>

#include "autotour/cloud/local_spacing.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {

// 360-degree view around the camera: longitude atan2(x, z) across the width (forward at the
// centre, +x to the right), latitude asin(y / r) down the height (+y, down, at the bottom); the
// depth is the range r.
void SplatEquirect(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                   float spacing, float splat_scale, float near, float far, int width, int height,
                   int max_side, std::uint64_t* keys) {
  const float* r = tf.r;
  const float su = static_cast<float>(width) / (2.0f * static_cast<float>(M_PI));
  const float sv = static_cast<float>(height) / static_cast<float>(M_PI);
  const float size_k = splat_scale * spacing * su;
  for (std::size_t i = 0; i < count; ++i) {
    const float x = pts[i].x, y = pts[i].y, z = pts[i].z;
    const float xc = r[0] * x + r[1] * y + r[2] * z + tf.t[0];
    const float yc = r[3] * x + r[4] * y + r[5] * z + tf.t[1];
    const float zc = r[6] * x + r[7] * y + r[8] * z + tf.t[2];
    const float range = std::sqrt(xc * xc + yc * yc + zc * zc);
    if (!(range > near && range < far)) continue;
    const float u = (std::atan2(xc, zc) + static_cast<float>(M_PI)) * su - 0.5f;
    const float v =
        (std::asin(std::clamp(yc / range, -1.0f, 1.0f)) + 0.5f * static_cast<float>(M_PI)) * sv -
        0.5f;
    const int ui = std::clamp(static_cast<int>(std::floor(u + 0.5f)), 0, width - 1);
    const int vi = std::clamp(static_cast<int>(std::floor(v + 0.5f)), 0, height - 1);
    const float point_k =
        pts[i].spacing_code != 0
            ? splat_scale * static_cast<float>(DecodeSpacing(pts[i].spacing_code)) * su
            : size_k;
    const int side = std::clamp(static_cast<int>(point_k / range + 0.5f), 1, max_side);
    const float z_per_px2 = side > 1 ? range / (su * 0.5f * static_cast<float>(side)) : 0.0f;
    // A point of angular size a covers a su / cos(latitude) pixels across: towards the poles the
    // splat widens (and wraps around the +-180 degree seam), so that the image stays closed there.
    const float cos_lat = std::max(std::sqrt(xc * xc + zc * zc) / range, 1e-3f);
    const int side_x =
        std::clamp(static_cast<int>(point_k / (range * cos_lat) + 0.5f), side, width);
    const float kx = z_per_px2 * cos_lat * cos_lat, ky = z_per_px2;
    const auto id = static_cast<std::uint32_t>(first_id + i);
    const int x0 = ui - side_x / 2, y0 = std::max(0, vi - side / 2),
              y1 = std::min(height - 1, vi - side / 2 + side - 1);
    for (int py = y0; py <= y1; ++py) {
      std::uint64_t* row = keys + static_cast<std::size_t>(py) * width;
      const float dy = static_cast<float>(py) - v;
      for (int k = 0; k < side_x; ++k) {
        const int px = x0 + k;
        const float dx = static_cast<float>(px) - u;
        const float depth = range + kx * dx * dx + ky * dy * dy;
        const std::uint64_t key =
            (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(depth)) << 32) | id;
        std::uint64_t& slot = row[((px % width) + width) % width];
        if (key < slot) slot = key;
      }
    }
  }
}

}  // namespace autotour::render
