// The portable pinhole kernel: one point at a time, compiled for the build's baseline ISA (with
// x86-64-v3, DrawSplat's rows go 4 pixels at a time and the compiler contracts to FMAs). It is
// the kernel of CPUs without AVX2 and the tail (count mod 8 points) of the AVX2 kernel.

#include <algorithm>
#include <bit>
#include <cmath>

#include "autotour/render/splat_draw.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {

// Blocks of kBlock points: a branch-free, vectorisable pass projects them into (pixel, depth
// bits, side) arrays, then a scalar pass does the depth tests.
void SplatPinholeScalar(const Point* pts, std::size_t count, std::uint32_t first_id,
                        const Transform& tf, const PinholeParams& p, std::uint64_t* keys) {
  constexpr std::size_t kBlock = 256;
  alignas(64) std::int32_t ui[kBlock], vi[kBlock], side[kBlock];
  alignas(64) float uf[kBlock], vf[kBlock], zf[kBlock];
  alignas(64) std::uint8_t ok[kBlock];
  const float margin = 0.5f * static_cast<float>(p.max_side);
  const float umin = -0.5f - margin, umax = static_cast<float>(p.width) - 0.5f + margin;
  const float vmin = -0.5f - margin, vmax = static_cast<float>(p.height) - 0.5f + margin;
  const float* r = tf.r;
  for (std::size_t b = 0; b < count; b += kBlock) {
    const std::size_t n = std::min(kBlock, count - b);
    const Point* q = pts + b;
    for (std::size_t i = 0; i < n; ++i) {
      const float x = q[i].x, y = q[i].y, z = q[i].z;
      const float xc = r[0] * x + r[1] * y + r[2] * z + tf.t[0];
      const float yc = r[3] * x + r[4] * y + r[5] * z + tf.t[1];
      const float zc = r[6] * x + r[7] * y + r[8] * z + tf.t[2];
      const float inv = 1.0f / zc;
      const float u = p.fx * xc * inv + p.cx, v = p.fy * yc * inv + p.cy;
      const bool valid =
          zc > p.near && zc < p.far && u >= umin && u < umax && v >= vmin && v < vmax;
      ok[i] = valid;
      uf[i] = u;
      vf[i] = v;
      zf[i] = zc;
      ui[i] = valid ? static_cast<std::int32_t>(std::floor(u + 0.5f)) : 0;
      vi[i] = valid ? static_cast<std::int32_t>(std::floor(v + 0.5f)) : 0;
      const float size_k = p.size_k_of_code[q[i].spacing_code];
      const float s = valid ? std::min(size_k * inv + 0.5f, static_cast<float>(p.max_side)) : 1.0f;
      side[i] = std::max(1, static_cast<std::int32_t>(s));
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!ok[i]) continue;
      const auto id = static_cast<std::uint32_t>(first_id + b + i);
      if (side[i] == 1) {
        if (static_cast<unsigned>(ui[i]) < static_cast<unsigned>(p.width) &&
            static_cast<unsigned>(vi[i]) < static_cast<unsigned>(p.height)) {
          const std::uint64_t key =
              (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(zf[i])) << 32) | id;
          DepthTest(keys, static_cast<std::size_t>(vi[i]) * p.width + ui[i], key);
        }
      } else {
        // Paraboloid of the splat's sphere: radius rho = (side/2) z/fx in scene units, depth
        // offset rho (d/R)^2 at d pixels from the centre, R = side/2 pixels.
        const float radius_px = 0.5f * static_cast<float>(side[i]);
        const float z_per_px2 =
            zf[i] * std::max(p.inv_fx * radius_px, p.depth_band) / (radius_px * radius_px);
        DrawSplat(keys, p.width, p.height, uf[i], vf[i], ui[i], vi[i], side[i], zf[i], z_per_px2,
                  id);
      }
    }
  }
}

}  // namespace autotour::render
