#pragma once

// Drawing one splat into the z-buffer, shared by the pinhole kernels. Each kernel's translation
// unit compiles its own copy with its own ISA (internal linkage); hence builtins instead of
// std::fma, std::bit_cast, std::min (splat_kernels.h, the rule of the ISA-specific files).

#include <cstddef>
#include <cstdint>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

namespace autotour::render {
namespace {

inline void DepthTest(std::uint64_t* keys, std::size_t pixel, std::uint64_t key) {
  if (key < keys[pixel]) keys[pixel] = key;
}

// (float bits of depth) << 32 | point index.
inline std::uint64_t KeyOf(float depth, std::uint32_t id) {
  return (static_cast<std::uint64_t>(__builtin_bit_cast(std::uint32_t, depth)) << 32) | id;
}

// z + z_per_px2 (dx^2 + dy^2), the depth tested at (dx, dy) pixels from a splat's centre. With FMA
// the two fused operations are spelled out (as GCC contracts the expression), so that the vector
// forms (side 2 in the vector kernels, DrawSplat3) give the same bits.
inline float ParaboloidDepth(float dx, float dy, float z, float z_per_px2) {
#if defined(__FMA__)
  return __builtin_fmaf(__builtin_fmaf(dx, dx, dy * dy), z_per_px2, z);
#else
  return z + z_per_px2 * (dx * dx + dy * dy);
#endif
}

// Draws a side x side square around pixel (ui, vi), clipped to the image, as a paraboloid splat:
// the depth tested at a pixel grows with its squared distance d^2 (pixels) from the projected
// centre (u, v), key depth = z + z_per_px2 * d^2. On a surface, each pixel is thus won by the
// point whose centre is nearest (splats of neighbours do not overwrite it), while a surface more
// than a splat radius in front still occludes what is behind it (Botsch et al. 2005, "High-quality
// surface splatting"). The key's low half is the point index; the true depth is recomputed from it.
inline void DrawSplat(std::uint64_t* keys, int width, int height, float u, float v, int ui, int vi,
                      int side, float z, float z_per_px2, std::uint32_t id) {
  const int half = side / 2;
  const int x0 = ui - half < 0 ? 0 : ui - half,
            x1 = ui - half + side - 1 > width - 1 ? width - 1 : ui - half + side - 1;
  const int y0 = vi - half < 0 ? 0 : vi - half,
            y1 = vi - half + side - 1 > height - 1 ? height - 1 : vi - half + side - 1;
#if defined(__AVX2__) && defined(__FMA__)
  // Four pixels at a time: depth -> key (bits << 32 | id) -> signed 64-bit min.
  const __m128 step = _mm_setr_ps(0.0f, 1.0f, 2.0f, 3.0f);
  const __m128 kv = _mm_set1_ps(z_per_px2);
  const __m256i idv = _mm256_set1_epi64x(id);
#endif
  for (int y = y0; y <= y1; ++y) {
    std::uint64_t* row = keys + static_cast<std::size_t>(y) * width;
    const float dy = static_cast<float>(y) - v;
    int x = x0;
#if defined(__AVX2__) && defined(__FMA__)
    const __m128 base = _mm_set1_ps(dy * dy * z_per_px2 + z);
    for (; x + 3 <= x1; x += 4) {
      const __m128 dx =
          _mm_sub_ps(_mm_add_ps(_mm_set1_ps(static_cast<float>(x)), step), _mm_set1_ps(u));
      const __m128 depth = _mm_fmadd_ps(_mm_mul_ps(dx, dx), kv, base);
      const __m256i key = _mm256_or_si256(
          _mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm_castps_si128(depth)), 32), idv);
      const __m256i old_keys = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + x));
      const __m256i smaller = _mm256_cmpgt_epi64(old_keys, key);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(row + x),
                          _mm256_blendv_epi8(old_keys, key, smaller));
    }
#endif
    for (; x <= x1; ++x) {
      const float dx = static_cast<float>(x) - u;
      const std::uint64_t key = KeyOf(ParaboloidDepth(dx, dy, z, z_per_px2), id);
      if (key < row[x]) row[x] = key;
    }
  }
}

}  // namespace
}  // namespace autotour::render
