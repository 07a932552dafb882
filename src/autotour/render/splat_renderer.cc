#include "autotour/render/splat_renderer.h"

#include <algorithm>
#include <immintrin.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>

#include "autotour/cloud/local_spacing.h"
#include "autotour/core/error.h"
#include "autotour/core/parallel.h"

namespace autotour::render {

bool RenderOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(splat_scale > 0)) return fail("splat_scale must be > 0");
  if (max_splat_px < 1 || max_splat_px > 256) return fail("max_splat_px must be in [1, 256]");
  if (fill_levels < 0 || fill_levels > 8) return fail("fill_levels must be in [0, 8]");
  if (!(near >= 0) || !(far > near)) return fail("need 0 <= near < far");
  if (!(see_through_band >= 0)) return fail("see_through_band must be >= 0");
  if (!(depth_band >= 0)) return fail("depth_band must be >= 0");
  if (threads < 0) return fail("threads must be >= 0");
  return true;
}

namespace {

// Larger than every key (depth bits of a finite positive float < 0x7f800000 in the high half),
// and below 2^63 so that keys also compare correctly as signed 64-bit integers (AVX2 has only a
// signed 64-bit compare).
constexpr std::uint64_t kEmptyKey = 0x7fffffffffffffffULL;

struct Transform {
  float r[9];
  float t[3];
};

// cam_from_cloud = cam_from_world * world_from_cloud, world_from_cloud = translation by origin.
// The translation is computed in double (the origin may be at 10^6) and only then cast to float.
Transform CamFromCloud(const Rigid3& cam_from_world, const Eigen::Vector3d& origin) {
  Transform tf;
  const Eigen::Vector3d t = cam_from_world.rotation * origin + cam_from_world.translation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) tf.r[3 * i + j] = static_cast<float>(cam_from_world.rotation(i, j));
    tf.t[i] = static_cast<float>(t[i]);
  }
  return tf;
}

inline void DepthTest(std::uint64_t* keys, std::size_t pixel, std::uint64_t key) {
  if (key < keys[pixel]) keys[pixel] = key;
}

// z + z_per_px2 (dx^2 + dy^2), the depth tested at (dx, dy) pixels from a splat's centre. With FMA
// the two fused operations are spelled out (as GCC contracts the expression), so that the vector
// forms (side 2 in SplatPinholeAvx2, DrawSplat3) give the same bits.
inline float ParaboloidDepth(float dx, float dy, float z, float z_per_px2) {
#if defined(__FMA__)
  return std::fma(std::fma(dx, dx, dy * dy), z_per_px2, z);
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
  const int x0 = std::max(0, ui - half), x1 = std::min(width - 1, ui - half + side - 1);
  const int y0 = std::max(0, vi - half), y1 = std::min(height - 1, vi - half + side - 1);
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
      const __m128 dx = _mm_sub_ps(_mm_add_ps(_mm_set1_ps(static_cast<float>(x)), step), _mm_set1_ps(u));
      const __m128 depth = _mm_fmadd_ps(_mm_mul_ps(dx, dx), kv, base);
      const __m256i key = _mm256_or_si256(_mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm_castps_si128(depth)), 32), idv);
      const __m256i old_keys = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + x));
      const __m256i smaller = _mm256_cmpgt_epi64(old_keys, key);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(row + x), _mm256_blendv_epi8(old_keys, key, smaller));
    }
#endif
    for (; x <= x1; ++x) {
      const float dx = static_cast<float>(x) - u;
      const float depth = ParaboloidDepth(dx, dy, z, z_per_px2);
      const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(depth)) << 32) | id;
      if (key < row[x]) row[x] = key;
    }
  }
}

#if defined(__AVX2__) && defined(__FMA__)
// DrawSplat for a splat of side 3 wholly inside the image: one 4-pixel vector per row, the fourth
// lane keeping its key. Same arithmetic (ParaboloidDepth) as DrawSplat's scalar loop, which draws
// such splats (its 4-wide loop needs rows of 4), so the keys are the same. (Splats of side 2 are
// drawn in SplatPinholeAvx2 itself.) Without AVX-512 it reads and writes back (unchanged) one key
// past the row's end: the z-buffer has slack.
inline void DrawSplat3(std::uint64_t* keys, int width, float u, float v, int ui, int vi, float z, float z_per_px2,
                       std::uint32_t id) {
  const int x0 = ui - 1, y0 = vi - 1;
  const __m128 dx = _mm_sub_ps(_mm_add_ps(_mm_set1_ps(static_cast<float>(x0)), _mm_setr_ps(0.0f, 1.0f, 2.0f, 3.0f)),
                               _mm_set1_ps(u));
  const __m128 zv = _mm_set1_ps(z), kv = _mm_set1_ps(z_per_px2);
  const __m256i idv = _mm256_set1_epi64x(id);
#if !defined(__AVX512VL__)
  // The fourth lane takes the empty key, so it never wins.
  const __m256i fourth = _mm256_setr_epi64x(0, 0, 0, -1);
  const __m256i empty = _mm256_set1_epi64x(static_cast<long long>(kEmptyKey));
#endif
  for (int r = 0; r < 3; ++r) {
    std::uint64_t* row = keys + static_cast<std::size_t>(y0 + r) * width + x0;
    const float dy = static_cast<float>(y0 + r) - v;
    // ParaboloidDepth, four pixels at once.
    const __m128 depth = _mm_fmadd_ps(_mm_fmadd_ps(dx, dx, _mm_set1_ps(dy * dy)), kv, zv);
    const __m256i key = _mm256_or_si256(_mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm_castps_si128(depth)), 32), idv);
#if defined(__AVX512VL__)
    _mm256_mask_storeu_epi64(row, 0x7, _mm256_min_epu64(_mm256_maskz_loadu_epi64(0x7, row), key));
#else
    const __m256i old_keys = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row));
    const __m256i masked = _mm256_blendv_epi8(key, empty, fourth);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(row),
                        _mm256_blendv_epi8(old_keys, masked, _mm256_cmpgt_epi64(old_keys, masked)));
#endif
  }
}
#endif

struct PinholeParams {
  float fx, fy, cx, cy, inv_fx;
  float depth_band;  // relative depth offset at the splat's rim (RenderOptions::depth_band)
  // side_px = size_k / z with size_k = splat_scale * spacing * fx; per point from its spacing
  // code (size_k_of_code[code]), or the span's spacing for code 0.
  const float* size_k_of_code;
  float near, far;
  int width, height, max_side;
};

// The hot loop. Blocks of kBlock points: a branch-free, vectorisable pass projects them into
// (pixel, depth bits, side) arrays, then a scalar pass does the depth tests.
void SplatPinhole(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                  const PinholeParams& p, std::uint64_t* keys) {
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
      const bool valid = zc > p.near && zc < p.far && u >= umin && u < umax && v >= vmin && v < vmax;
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
          const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(zf[i])) << 32) | id;
          DepthTest(keys, static_cast<std::size_t>(vi[i]) * p.width + ui[i], key);
        }
      } else {
        // Paraboloid of the splat's sphere: radius rho = (side/2) z/fx in scene units, depth
        // offset rho (d/R)^2 at d pixels from the centre, R = side/2 pixels.
        const float radius_px = 0.5f * static_cast<float>(side[i]);
        const float z_per_px2 = zf[i] * std::max(p.inv_fx * radius_px, p.depth_band) / (radius_px * radius_px);
        DrawSplat(keys, p.width, p.height, uf[i], vf[i], ui[i], vi[i], side[i], zf[i], z_per_px2, id);
      }
    }
  }
}

#if defined(__AVX2__) && defined(__FMA__)
// What the vector kernels keep of the N lanes of an iteration for the splats they leave to the
// per-lane drawers (side 3 and larger, or cut by the image's border).
template <int N>
struct LaneSplats {
  alignas(64) std::int32_t ui[N], vi[N], side[N];
  alignas(64) float u[N], v[N], z[N], z_per_px2[N];
  // Draws the lanes in `bits` (lane j is point first + lane[j]): side 3 wholly inside the image
  // by DrawSplat3, any other by DrawSplat.
  void Draw(std::uint64_t* keys, const PinholeParams& p, unsigned bits, std::uint64_t first, const int* lane) const {
    for (; bits != 0; bits &= bits - 1) {
      const int j = __builtin_ctz(bits);
      const auto id = static_cast<std::uint32_t>(first + lane[j]);
      const int sd = side[j], x0 = ui[j] - sd / 2, y0 = vi[j] - sd / 2;
      if (sd == 3 && x0 >= 0 && x0 + 3 <= p.width && y0 >= 0 && y0 + 3 <= p.height) {
        DrawSplat3(keys, p.width, u[j], v[j], ui[j], vi[j], z[j], z_per_px2[j], id);
      } else {
        DrawSplat(keys, p.width, p.height, u[j], v[j], ui[j], vi[j], sd, z[j], z_per_px2[j], id);
      }
    }
  }
};
#endif

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__FMA__)
// Draws the splats of side 2 of up to eight lanes (mask `lanes`), each wholly inside the image:
// depths d00, d10, d01, d11 at pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1),
// px00 the index of (x0, y0), ids the lanes' point indices. The keys now in the four pixels of
// every lane are read before any lane updates them. Keys only decrease, so a lane whose four keys
// lose to these would lose after the other lanes' updates too: it is skipped. In a deep view most
// are (about 85 % at the 100 M bench scan). The two keys of a row are adjacent: one 16-byte load
// per lane and row, four to a vector, in the lane order of unpacklo / unpackhi of the new keys
// (lanes 0 2 4 6 and 1 3 5 7); 9 % faster than four 8-key gathers (lod_bench ab, tour views).
inline void DrawSide2Lanes(std::uint64_t* keys, int width, __mmask8 lanes, __m256i px00, __m512i ids, __m256 d00, __m256 d10,
                           __m256 d01, __m256 d11) {
  if (lanes == 0) return;
  auto key_of = [&](__m256 depth) {  // (depth bits << 32) | id, the eight lanes
    return _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm256_castps_si256(depth)), 32), ids);
  };
  const __m512i k00 = key_of(d00), k10 = key_of(d10), k01 = key_of(d01), k11 = key_of(d11);
  alignas(32) std::int32_t pix[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(pix), _mm256_maskz_mov_epi32(lanes, px00));  // others read pixel 0
  auto pairs = [&](int j0, int j1, int j2, int j3, int row) {  // the keys of (x0, x0 + 1) in a row of 4 lanes
    const std::uint64_t* at = keys + static_cast<std::ptrdiff_t>(row) * width;
    __m512i four = _mm512_castsi128_si512(_mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j0])));
    four = _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j1])), 1);
    four = _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j2])), 2);
    return _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j3])), 3);
  };
  // Bits 2q and 2q + 1 of these masks: the two pixels of a row of lane 2q (even) or 2q + 1 (odd).
  const unsigned even = _mm512_cmplt_epu64_mask(_mm512_unpacklo_epi64(k00, k10), pairs(0, 2, 4, 6, 0)) |
                        _mm512_cmplt_epu64_mask(_mm512_unpacklo_epi64(k01, k11), pairs(0, 2, 4, 6, 1));
  const unsigned odd = _mm512_cmplt_epu64_mask(_mm512_unpackhi_epi64(k00, k10), pairs(1, 3, 5, 7, 0)) |
                       _mm512_cmplt_epu64_mask(_mm512_unpackhi_epi64(k01, k11), pairs(1, 3, 5, 7, 1));
  const unsigned wins = lanes & (((even | (even >> 1)) & 0x55u) | (((odd | (odd >> 1)) & 0x55u) << 1));
  if (wins == 0) return;
  alignas(64) std::uint64_t lane_keys[4][8];
  _mm512_store_si512(lane_keys[0], k00);
  _mm512_store_si512(lane_keys[1], k10);
  _mm512_store_si512(lane_keys[2], k01);
  _mm512_store_si512(lane_keys[3], k11);
  for (unsigned bits = wins; bits != 0; bits &= bits - 1) {
    const int j = __builtin_ctz(bits);
    std::uint64_t* row0 = keys + pix[j];
    std::uint64_t* row1 = row0 + width;
    // Scalar 8-byte updates: neighbouring splats overlap, and a load that spans part of an
    // earlier vector store cannot be forwarded from it.
    auto update = [](std::uint64_t& slot, std::uint64_t key) { slot = key < slot ? key : slot; };
    update(row0[0], lane_keys[0][j]);
    update(row0[1], lane_keys[1][j]);
    update(row1[0], lane_keys[2][j]);
    update(row1[1], lane_keys[3][j]);
  }
}
#endif

#if defined(__AVX2__) && defined(__FMA__)
// The same kernel with AVX2, 8 points per iteration (the scalar loop above does not vectorise:
// the 16-byte records mix floats and bytes). Four 256-bit loads hold 8 points; a 4x4 transpose
// per 128-bit lane yields x, y, z and the colour word in lane order (0 2 4 6 1 3 5 7). One-pixel
// splats go through a branch-free min into the z-buffer (points that draw nothing there write
// to a sink entry at keys[width * height]); larger splats are drawn by the scalar DrawSplat.
void SplatPinholeAvx2(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                      const PinholeParams& p, std::uint64_t* keys) {
  static_assert(sizeof(Point) == 16);
  constexpr int kLane[8] = {0, 2, 4, 6, 1, 3, 5, 7};
  const std::size_t n8 = count / 8 * 8;
  const std::int32_t sink = p.width * p.height;
  const float margin = 0.5f * static_cast<float>(p.max_side);
  const __m256 r0 = _mm256_set1_ps(tf.r[0]), r1 = _mm256_set1_ps(tf.r[1]), r2 = _mm256_set1_ps(tf.r[2]);
  const __m256 r3 = _mm256_set1_ps(tf.r[3]), r4 = _mm256_set1_ps(tf.r[4]), r5 = _mm256_set1_ps(tf.r[5]);
  const __m256 r6 = _mm256_set1_ps(tf.r[6]), r7 = _mm256_set1_ps(tf.r[7]), r8 = _mm256_set1_ps(tf.r[8]);
  const __m256 t0 = _mm256_set1_ps(tf.t[0]), t1 = _mm256_set1_ps(tf.t[1]), t2 = _mm256_set1_ps(tf.t[2]);
  const __m256 fx = _mm256_set1_ps(p.fx), fy = _mm256_set1_ps(p.fy), cx = _mm256_set1_ps(p.cx), cy = _mm256_set1_ps(p.cy);
  const __m256 near = _mm256_set1_ps(p.near), far = _mm256_set1_ps(p.far);
  const __m256 umin = _mm256_set1_ps(-0.5f - margin), umax = _mm256_set1_ps(static_cast<float>(p.width) - 0.5f + margin);
  const __m256 vmin = _mm256_set1_ps(-0.5f - margin), vmax = _mm256_set1_ps(static_cast<float>(p.height) - 0.5f + margin);
  const __m256 one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f), max_side = _mm256_set1_ps(static_cast<float>(p.max_side));
  // floor(u + 0.5) = trunc(u + 0.5 + kBias) - kBias for u + 0.5 + kBias > 0 (valid lanes).
  constexpr float kBias = 4096.0f;
  const __m256 round_bias = _mm256_set1_ps(0.5f + kBias);
  const __m256i bias_i = _mm256_set1_epi32(static_cast<int>(kBias));
  const __m256i width_i = _mm256_set1_epi32(p.width), height_i = _mm256_set1_epi32(p.height);
  const __m256i sink_i = _mm256_set1_epi32(sink), one_i = _mm256_set1_epi32(1), zero_i = _mm256_setzero_si256();
  const __m256 inv_fx = _mm256_set1_ps(p.inv_fx), depth_band = _mm256_set1_ps(p.depth_band);
  alignas(32) std::int32_t pix[8];
  alignas(32) std::uint32_t zbits[8];
  LaneSplats<8> rest;
#if !(defined(__AVX512F__) && defined(__AVX512VL__))
  alignas(32) float quad[32];
#endif
  const __m256i two_i = _mm256_set1_epi32(2), minus_one_i = _mm256_set1_epi32(-1);
  const __m256i width_1_i = _mm256_set1_epi32(p.width - 1), height_1_i = _mm256_set1_epi32(p.height - 1);
#if defined(__AVX512F__) && defined(__AVX512VL__)
  const __m512i lane_offsets = _mm512_setr_epi64(0, 2, 4, 6, 1, 3, 5, 7);  // kLane
#endif
  for (std::size_t b = 0; b < n8; b += 8) {
    const float* f = reinterpret_cast<const float*>(pts + b);
    const __m256 a = _mm256_loadu_ps(f), bb = _mm256_loadu_ps(f + 8), c = _mm256_loadu_ps(f + 16), d = _mm256_loadu_ps(f + 24);
    const __m256 lo_ab = _mm256_unpacklo_ps(a, bb), hi_ab = _mm256_unpackhi_ps(a, bb);
    const __m256 lo_cd = _mm256_unpacklo_ps(c, d), hi_cd = _mm256_unpackhi_ps(c, d);
    const __m256 X = _mm256_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 Y = _mm256_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(3, 2, 3, 2));
    const __m256 Z = _mm256_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 W = _mm256_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(3, 2, 3, 2));
    const __m256 xc = _mm256_fmadd_ps(r0, X, _mm256_fmadd_ps(r1, Y, _mm256_fmadd_ps(r2, Z, t0)));
    const __m256 yc = _mm256_fmadd_ps(r3, X, _mm256_fmadd_ps(r4, Y, _mm256_fmadd_ps(r5, Z, t1)));
    const __m256 zc = _mm256_fmadd_ps(r6, X, _mm256_fmadd_ps(r7, Y, _mm256_fmadd_ps(r8, Z, t2)));
    const __m256 inv = _mm256_div_ps(one, zc);
    const __m256 u = _mm256_fmadd_ps(_mm256_mul_ps(fx, xc), inv, cx);
    const __m256 v = _mm256_fmadd_ps(_mm256_mul_ps(fy, yc), inv, cy);
    const __m256 valid = _mm256_and_ps(
        _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(zc, near, _CMP_GT_OQ), _mm256_cmp_ps(zc, far, _CMP_LT_OQ)),
                      _mm256_and_ps(_mm256_cmp_ps(u, umin, _CMP_GE_OQ), _mm256_cmp_ps(u, umax, _CMP_LT_OQ))),
        _mm256_and_ps(_mm256_cmp_ps(v, vmin, _CMP_GE_OQ), _mm256_cmp_ps(v, vmax, _CMP_LT_OQ)));
    const int valid_bits = _mm256_movemask_ps(valid);
    if (valid_bits == 0) continue;
    const __m256i code = _mm256_srli_epi32(_mm256_castps_si256(W), 24);
    const __m256 size_k = _mm256_i32gather_ps(p.size_k_of_code, code, 4);
    const __m256 s = _mm256_min_ps(_mm256_fmadd_ps(size_k, inv, half), max_side);
    const __m256i side_i = _mm256_max_epi32(_mm256_cvttps_epi32(_mm256_and_ps(s, valid)), one_i);
    const __m256i uix = _mm256_sub_epi32(_mm256_cvttps_epi32(_mm256_add_ps(_mm256_and_ps(u, valid), round_bias)), bias_i);
    const __m256i vix = _mm256_sub_epi32(_mm256_cvttps_epi32(_mm256_add_ps(_mm256_and_ps(v, valid), round_bias)), bias_i);
    const __m256i inside = _mm256_and_si256(
        _mm256_and_si256(_mm256_cmpgt_epi32(uix, _mm256_sub_epi32(zero_i, one_i)), _mm256_cmpgt_epi32(width_i, uix)),
        _mm256_and_si256(_mm256_cmpgt_epi32(vix, _mm256_sub_epi32(zero_i, one_i)), _mm256_cmpgt_epi32(height_i, vix)));
    const __m256i single = _mm256_cmpeq_epi32(side_i, one_i);
    const __m256i draw1 = _mm256_and_si256(_mm256_and_si256(inside, single), _mm256_castps_si256(valid));
    const __m256i index = _mm256_add_epi32(_mm256_mullo_epi32(vix, width_i), uix);
    if (!_mm256_testz_si256(draw1, draw1)) {  // some one-pixel splats (none when all are larger)
      _mm256_store_si256(reinterpret_cast<__m256i*>(pix), _mm256_blendv_epi8(sink_i, index, draw1));
      _mm256_store_si256(reinterpret_cast<__m256i*>(zbits), _mm256_castps_si256(zc));
      for (int j = 0; j < 8; ++j) {
        const std::uint64_t key = (static_cast<std::uint64_t>(zbits[j]) << 32) | (first_id + b + kLane[j]);
        std::uint64_t& slot = keys[pix[j]];
        slot = key < slot ? key : slot;
      }
    }
    // Larger splats whose square misses the image draw nothing (DrawSplat's clipped square is
    // empty): `valid` lets centres through up to half the largest splat outside, and most of
    // those are small (at the 100 M bench scan's start, 1 in 7 of the splats of side 2).
    const __m256i x_lo = _mm256_sub_epi32(uix, _mm256_srli_epi32(side_i, 1));
    const __m256i y_lo = _mm256_sub_epi32(vix, _mm256_srli_epi32(side_i, 1));
    const __m256i touches = _mm256_and_si256(
        _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_add_epi32(x_lo, side_i), zero_i), _mm256_cmpgt_epi32(width_i, x_lo)),
        _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_add_epi32(y_lo, side_i), zero_i), _mm256_cmpgt_epi32(height_i, y_lo)));
    int big_bits = valid_bits & ~_mm256_movemask_ps(_mm256_castsi256_ps(single)) & _mm256_movemask_ps(_mm256_castsi256_ps(touches));
    if (big_bits != 0) {
      // z_per_px2 of the eight lanes at once, with the scalar kernel's operations in its order.
      const __m256 radius = _mm256_mul_ps(half, _mm256_cvtepi32_ps(side_i));
      const __m256 zpp_v = _mm256_div_ps(_mm256_mul_ps(zc, _mm256_max_ps(_mm256_mul_ps(inv_fx, radius), depth_band)),
                                         _mm256_mul_ps(radius, radius));
      // Splats of side 2 wholly inside the image (most of a dense scan's LOD render): the depths
      // of their four pixels for all lanes at once (ParaboloidDepth), then four key updates a
      // point. Pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1), x0 = ui - 1.
      const __m256i x0v = _mm256_sub_epi32(uix, one_i), y0v = _mm256_sub_epi32(vix, one_i);
      const __m256i two_by_two = _mm256_and_si256(
          _mm256_and_si256(_mm256_cmpeq_epi32(side_i, two_i), _mm256_and_si256(_mm256_cmpgt_epi32(x0v, minus_one_i),
                                                                             _mm256_cmpgt_epi32(width_1_i, x0v))),
          _mm256_and_si256(_mm256_cmpgt_epi32(y0v, minus_one_i), _mm256_cmpgt_epi32(height_1_i, y0v)));
      const int small_bits = big_bits & _mm256_movemask_ps(_mm256_castsi256_ps(two_by_two));
      if (small_bits != 0) {
        const __m256 x0f = _mm256_cvtepi32_ps(x0v), y0f = _mm256_cvtepi32_ps(y0v);
        const __m256 dx0 = _mm256_sub_ps(x0f, u), dx1 = _mm256_sub_ps(_mm256_add_ps(x0f, one), u);
        const __m256 dy0 = _mm256_sub_ps(y0f, v), dy1 = _mm256_sub_ps(_mm256_add_ps(y0f, one), v);
        const __m256 dy0s = _mm256_mul_ps(dy0, dy0), dy1s = _mm256_mul_ps(dy1, dy1);
        const __m256 d00 = _mm256_fmadd_ps(_mm256_fmadd_ps(dx0, dx0, dy0s), zpp_v, zc);
        const __m256 d10 = _mm256_fmadd_ps(_mm256_fmadd_ps(dx1, dx1, dy0s), zpp_v, zc);
        const __m256 d01 = _mm256_fmadd_ps(_mm256_fmadd_ps(dx0, dx0, dy1s), zpp_v, zc);
        const __m256 d11 = _mm256_fmadd_ps(_mm256_fmadd_ps(dx1, dx1, dy1s), zpp_v, zc);
#if defined(__AVX512F__) && defined(__AVX512VL__)
        DrawSide2Lanes(keys, p.width, static_cast<__mmask8>(small_bits), _mm256_add_epi32(_mm256_mullo_epi32(y0v, width_i), x0v),
                       _mm512_add_epi64(_mm512_set1_epi64(static_cast<long long>(first_id + b)), lane_offsets), d00, d10, d01, d11);
#else
        // Transpose: quad[4 j .. 4 j + 3] = the four depths of lane j (register lane order).
        const __m256 a0 = _mm256_unpacklo_ps(d00, d10), a1 = _mm256_unpacklo_ps(d01, d11);
        const __m256 c0 = _mm256_unpackhi_ps(d00, d10), c1 = _mm256_unpackhi_ps(d01, d11);
        const __m256 l04 = _mm256_shuffle_ps(a0, a1, _MM_SHUFFLE(1, 0, 1, 0)), l15 = _mm256_shuffle_ps(a0, a1, _MM_SHUFFLE(3, 2, 3, 2));
        const __m256 l26 = _mm256_shuffle_ps(c0, c1, _MM_SHUFFLE(1, 0, 1, 0)), l37 = _mm256_shuffle_ps(c0, c1, _MM_SHUFFLE(3, 2, 3, 2));
        _mm256_store_ps(quad, _mm256_permute2f128_ps(l04, l15, 0x20));       // lanes 0, 1
        _mm256_store_ps(quad + 8, _mm256_permute2f128_ps(l26, l37, 0x20));   // lanes 2, 3
        _mm256_store_ps(quad + 16, _mm256_permute2f128_ps(l04, l15, 0x31));  // lanes 4, 5
        _mm256_store_ps(quad + 24, _mm256_permute2f128_ps(l26, l37, 0x31));  // lanes 6, 7
        _mm256_store_si256(reinterpret_cast<__m256i*>(pix), _mm256_add_epi32(_mm256_mullo_epi32(y0v, width_i), x0v));
        for (int bits = small_bits; bits != 0; bits &= bits - 1) {
          const int j = __builtin_ctz(static_cast<unsigned>(bits));
          std::uint64_t* row0 = keys + pix[j];
          std::uint64_t* row1 = row0 + p.width;
          const std::uint64_t id = first_id + b + kLane[j];
          const std::uint32_t* q = reinterpret_cast<const std::uint32_t*>(quad + 4 * j);
          // Scalar 8-byte updates: neighbouring splats overlap, and a load that spans part of an
          // earlier vector store cannot be forwarded from it.
          auto update = [](std::uint64_t& slot, std::uint64_t key) { slot = key < slot ? key : slot; };
          update(row0[0], (static_cast<std::uint64_t>(q[0]) << 32) | id);
          update(row0[1], (static_cast<std::uint64_t>(q[1]) << 32) | id);
          update(row1[0], (static_cast<std::uint64_t>(q[2]) << 32) | id);
          update(row1[1], (static_cast<std::uint64_t>(q[3]) << 32) | id);
        }
#endif
        big_bits &= ~small_bits;
        if (big_bits == 0) continue;
      }
      _mm256_store_ps(rest.u, u);
      _mm256_store_ps(rest.v, v);
      _mm256_store_ps(rest.z, zc);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rest.ui), uix);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rest.vi), vix);
      _mm256_store_si256(reinterpret_cast<__m256i*>(rest.side), side_i);
      _mm256_store_ps(rest.z_per_px2, zpp_v);
      rest.Draw(keys, p, static_cast<unsigned>(big_bits), first_id + b, kLane);
    }
  }
  if (n8 < count) SplatPinhole(pts + n8, count - n8, static_cast<std::uint32_t>(first_id + n8), tf, p, keys);
}
#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__FMA__)
// SplatPinholeAvx2 with 16 points per iteration (AVX-512): per lane the same operations in the
// same order, so a point's keys are the same bits whichever kernel draws it; the fixed costs of
// an iteration (its branches above all) are shared by twice the points. Four 512-bit loads hold
// 16 points; the 4x4 transpose per 128-bit lane puts point 4 i + q in lane 4 q + i. The last
// (count mod 16) points go to SplatPinholeAvx2.
void SplatPinholeAvx512(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                        const PinholeParams& p, std::uint64_t* keys) {
  static_assert(sizeof(Point) == 16);
  constexpr int kLane[16] = {0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15};
  const std::size_t n16 = count / 16 * 16;
  const float margin = 0.5f * static_cast<float>(p.max_side);
  const __m512 r0 = _mm512_set1_ps(tf.r[0]), r1 = _mm512_set1_ps(tf.r[1]), r2 = _mm512_set1_ps(tf.r[2]);
  const __m512 r3 = _mm512_set1_ps(tf.r[3]), r4 = _mm512_set1_ps(tf.r[4]), r5 = _mm512_set1_ps(tf.r[5]);
  const __m512 r6 = _mm512_set1_ps(tf.r[6]), r7 = _mm512_set1_ps(tf.r[7]), r8 = _mm512_set1_ps(tf.r[8]);
  const __m512 t0 = _mm512_set1_ps(tf.t[0]), t1 = _mm512_set1_ps(tf.t[1]), t2 = _mm512_set1_ps(tf.t[2]);
  const __m512 fx = _mm512_set1_ps(p.fx), fy = _mm512_set1_ps(p.fy), cx = _mm512_set1_ps(p.cx), cy = _mm512_set1_ps(p.cy);
  const __m512 near = _mm512_set1_ps(p.near), far = _mm512_set1_ps(p.far);
  const __m512 umin = _mm512_set1_ps(-0.5f - margin), umax = _mm512_set1_ps(static_cast<float>(p.width) - 0.5f + margin);
  const __m512 vmin = _mm512_set1_ps(-0.5f - margin), vmax = _mm512_set1_ps(static_cast<float>(p.height) - 0.5f + margin);
  const __m512 one = _mm512_set1_ps(1.0f), half = _mm512_set1_ps(0.5f), max_side = _mm512_set1_ps(static_cast<float>(p.max_side));
  constexpr float kBias = 4096.0f;  // as in SplatPinholeAvx2
  const __m512 round_bias = _mm512_set1_ps(0.5f + kBias);
  const __m512i bias_i = _mm512_set1_epi32(static_cast<int>(kBias));
  const __m512i width_i = _mm512_set1_epi32(p.width), height_i = _mm512_set1_epi32(p.height);
  const __m512i one_i = _mm512_set1_epi32(1), two_i = _mm512_set1_epi32(2), zero_i = _mm512_setzero_si512();
  const __m512i minus_one_i = _mm512_set1_epi32(-1);
  const __m512i width_1_i = _mm512_set1_epi32(p.width - 1), height_1_i = _mm512_set1_epi32(p.height - 1);
  const __m512 inv_fx = _mm512_set1_ps(p.inv_fx), depth_band = _mm512_set1_ps(p.depth_band);
  // kLane as 64-bit offsets, lanes 0-7 and 8-15.
  const __m512i lanes_lo = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13), lanes_hi = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
  const __m512i empty_keys = _mm512_set1_epi64(static_cast<long long>(kEmptyKey));
  alignas(64) std::int32_t pix[16];
  LaneSplats<16> rest;
  for (std::size_t b = 0; b < n16; b += 16) {
    const float* f = reinterpret_cast<const float*>(pts + b);
    const __m512 a = _mm512_loadu_ps(f), bb = _mm512_loadu_ps(f + 16), c = _mm512_loadu_ps(f + 32), d = _mm512_loadu_ps(f + 48);
    const __m512 lo_ab = _mm512_unpacklo_ps(a, bb), hi_ab = _mm512_unpackhi_ps(a, bb);
    const __m512 lo_cd = _mm512_unpacklo_ps(c, d), hi_cd = _mm512_unpackhi_ps(c, d);
    const __m512 X = _mm512_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(1, 0, 1, 0));
    const __m512 Y = _mm512_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(3, 2, 3, 2));
    const __m512 Z = _mm512_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(1, 0, 1, 0));
    const __m512 W = _mm512_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(3, 2, 3, 2));
    const __m512 xc = _mm512_fmadd_ps(r0, X, _mm512_fmadd_ps(r1, Y, _mm512_fmadd_ps(r2, Z, t0)));
    const __m512 yc = _mm512_fmadd_ps(r3, X, _mm512_fmadd_ps(r4, Y, _mm512_fmadd_ps(r5, Z, t1)));
    const __m512 zc = _mm512_fmadd_ps(r6, X, _mm512_fmadd_ps(r7, Y, _mm512_fmadd_ps(r8, Z, t2)));
    const __m512 inv = _mm512_div_ps(one, zc);
    const __m512 u = _mm512_fmadd_ps(_mm512_mul_ps(fx, xc), inv, cx);
    const __m512 v = _mm512_fmadd_ps(_mm512_mul_ps(fy, yc), inv, cy);
    const __mmask16 valid = _mm512_cmp_ps_mask(zc, near, _CMP_GT_OQ) & _mm512_cmp_ps_mask(zc, far, _CMP_LT_OQ) &
                            _mm512_cmp_ps_mask(u, umin, _CMP_GE_OQ) & _mm512_cmp_ps_mask(u, umax, _CMP_LT_OQ) &
                            _mm512_cmp_ps_mask(v, vmin, _CMP_GE_OQ) & _mm512_cmp_ps_mask(v, vmax, _CMP_LT_OQ);
    if (valid == 0) continue;
    const __m512i code = _mm512_srli_epi32(_mm512_castps_si512(W), 24);
    const __m512 size_k = _mm512_i32gather_ps(code, p.size_k_of_code, 4);
    const __m512 s = _mm512_min_ps(_mm512_fmadd_ps(size_k, inv, half), max_side);
    const __m512i side_i = _mm512_max_epi32(_mm512_cvttps_epi32(_mm512_maskz_mov_ps(valid, s)), one_i);
    const __m512i uix = _mm512_sub_epi32(_mm512_cvttps_epi32(_mm512_add_ps(_mm512_maskz_mov_ps(valid, u), round_bias)), bias_i);
    const __m512i vix = _mm512_sub_epi32(_mm512_cvttps_epi32(_mm512_add_ps(_mm512_maskz_mov_ps(valid, v), round_bias)), bias_i);
    const __mmask16 inside = _mm512_cmpgt_epi32_mask(uix, minus_one_i) & _mm512_cmpgt_epi32_mask(width_i, uix) &
                             _mm512_cmpgt_epi32_mask(vix, minus_one_i) & _mm512_cmpgt_epi32_mask(height_i, vix);
    const __mmask16 single = _mm512_cmpeq_epi32_mask(side_i, one_i);
    const unsigned draw1 = valid & inside & single;
    const __m512i index = _mm512_add_epi32(_mm512_mullo_epi32(vix, width_i), uix);
    if (draw1 != 0) {  // one-pixel splats: as side 2, the keys there read first, winners updated
      const __m512i first = _mm512_set1_epi64(static_cast<long long>(first_id + b));
      const __m512i bits = _mm512_castps_si512(zc);
      const __m512i k_lo = _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm512_castsi512_si256(bits)), 32),
                                           _mm512_add_epi64(first, lanes_lo));
      const __m512i k_hi = _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(bits, 1)), 32),
                                           _mm512_add_epi64(first, lanes_hi));
      const __m512i now_lo = _mm512_mask_i32gather_epi64(empty_keys, static_cast<__mmask8>(draw1), _mm512_castsi512_si256(index),
                                                         reinterpret_cast<const long long*>(keys), 8);
      const __m512i now_hi = _mm512_mask_i32gather_epi64(empty_keys, static_cast<__mmask8>(draw1 >> 8), _mm512_extracti64x4_epi64(index, 1),
                                                         reinterpret_cast<const long long*>(keys), 8);
      const unsigned wins = draw1 & (static_cast<unsigned>(_mm512_cmplt_epu64_mask(k_lo, now_lo)) |
                                     (static_cast<unsigned>(_mm512_cmplt_epu64_mask(k_hi, now_hi)) << 8));
      if (wins != 0) {
        alignas(64) std::uint64_t lane_keys[16];
        _mm512_store_si512(lane_keys, k_lo);
        _mm512_store_si512(lane_keys + 8, k_hi);
        _mm512_store_si512(pix, index);
        for (unsigned w = wins; w != 0; w &= w - 1) {
          const int j = __builtin_ctz(w);
          std::uint64_t& slot = keys[pix[j]];
          slot = lane_keys[j] < slot ? lane_keys[j] : slot;
        }
      }
    }
    // Larger splats whose square misses the image draw nothing (see SplatPinholeAvx2).
    const __m512i x_lo = _mm512_sub_epi32(uix, _mm512_srli_epi32(side_i, 1));
    const __m512i y_lo = _mm512_sub_epi32(vix, _mm512_srli_epi32(side_i, 1));
    const __mmask16 touches = _mm512_cmpgt_epi32_mask(_mm512_add_epi32(x_lo, side_i), zero_i) & _mm512_cmpgt_epi32_mask(width_i, x_lo) &
                              _mm512_cmpgt_epi32_mask(_mm512_add_epi32(y_lo, side_i), zero_i) & _mm512_cmpgt_epi32_mask(height_i, y_lo);
    unsigned big_bits = valid & ~single & touches;
    if (big_bits == 0) continue;
    const __m512 radius = _mm512_mul_ps(half, _mm512_cvtepi32_ps(side_i));
    const __m512 zpp_v = _mm512_div_ps(_mm512_mul_ps(zc, _mm512_max_ps(_mm512_mul_ps(inv_fx, radius), depth_band)),
                                       _mm512_mul_ps(radius, radius));
    // Side 2 wholly inside the image: DrawSide2Lanes, eight lanes at a time.
    const __m512i x0v = _mm512_sub_epi32(uix, one_i), y0v = _mm512_sub_epi32(vix, one_i);
    const __mmask16 two_by_two = _mm512_cmpeq_epi32_mask(side_i, two_i) & _mm512_cmpgt_epi32_mask(x0v, minus_one_i) &
                                 _mm512_cmpgt_epi32_mask(width_1_i, x0v) & _mm512_cmpgt_epi32_mask(y0v, minus_one_i) &
                                 _mm512_cmpgt_epi32_mask(height_1_i, y0v);
    const unsigned small_bits = big_bits & two_by_two;
    if (small_bits != 0) {
      const __m512 x0f = _mm512_cvtepi32_ps(x0v), y0f = _mm512_cvtepi32_ps(y0v);
      const __m512 dx0 = _mm512_sub_ps(x0f, u), dx1 = _mm512_sub_ps(_mm512_add_ps(x0f, one), u);
      const __m512 dy0 = _mm512_sub_ps(y0f, v), dy1 = _mm512_sub_ps(_mm512_add_ps(y0f, one), v);
      const __m512 dy0s = _mm512_mul_ps(dy0, dy0), dy1s = _mm512_mul_ps(dy1, dy1);
      const __m512 d00 = _mm512_fmadd_ps(_mm512_fmadd_ps(dx0, dx0, dy0s), zpp_v, zc);
      const __m512 d10 = _mm512_fmadd_ps(_mm512_fmadd_ps(dx1, dx1, dy0s), zpp_v, zc);
      const __m512 d01 = _mm512_fmadd_ps(_mm512_fmadd_ps(dx0, dx0, dy1s), zpp_v, zc);
      const __m512 d11 = _mm512_fmadd_ps(_mm512_fmadd_ps(dx1, dx1, dy1s), zpp_v, zc);
      // Lanes 0-7 and 8-15 (points first_id + b + kLane[j]).
      const __m512i px00 = _mm512_add_epi32(_mm512_mullo_epi32(y0v, width_i), x0v);
      const __m512i first = _mm512_set1_epi64(static_cast<long long>(first_id + b));
      auto lo = [](__m512 x) { return _mm512_castps512_ps256(x); };
      auto hi = [](__m512 x) { return _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(x), 1)); };
      DrawSide2Lanes(keys, p.width, static_cast<__mmask8>(small_bits), _mm512_castsi512_si256(px00),
                     _mm512_add_epi64(first, lanes_lo), lo(d00), lo(d10), lo(d01), lo(d11));
      DrawSide2Lanes(keys, p.width, static_cast<__mmask8>(small_bits >> 8), _mm512_extracti64x4_epi64(px00, 1),
                     _mm512_add_epi64(first, lanes_hi), hi(d00), hi(d10), hi(d01), hi(d11));
      big_bits &= ~small_bits;
      if (big_bits == 0) continue;
    }
    _mm512_store_ps(rest.u, u);
    _mm512_store_ps(rest.v, v);
    _mm512_store_ps(rest.z, zc);
    _mm512_store_si512(rest.ui, uix);
    _mm512_store_si512(rest.vi, vix);
    _mm512_store_si512(rest.side, side_i);
    _mm512_store_ps(rest.z_per_px2, zpp_v);
    rest.Draw(keys, p, big_bits, first_id + b, kLane);
  }
  if (n16 < count) SplatPinholeAvx2(pts + n16, count - n16, static_cast<std::uint32_t>(first_id + n16), tf, p, keys);
}
#endif
#endif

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
    const float v = (std::asin(std::clamp(yc / range, -1.0f, 1.0f)) + 0.5f * static_cast<float>(M_PI)) * sv - 0.5f;
    const int ui = std::clamp(static_cast<int>(std::floor(u + 0.5f)), 0, width - 1);
    const int vi = std::clamp(static_cast<int>(std::floor(v + 0.5f)), 0, height - 1);
    const float point_k = pts[i].spacing_code != 0
                              ? splat_scale * static_cast<float>(DecodeSpacing(pts[i].spacing_code)) * su
                              : size_k;
    const int side = std::clamp(static_cast<int>(point_k / range + 0.5f), 1, max_side);
    const float z_per_px2 = side > 1 ? range / (su * 0.5f * static_cast<float>(side)) : 0.0f;
    // A point of angular size a covers a su / cos(latitude) pixels across: towards the poles the
    // splat widens (and wraps around the +-180 degree seam), so that the image stays closed there.
    const float cos_lat = std::max(std::sqrt(xc * xc + zc * zc) / range, 1e-3f);
    const int side_x = std::clamp(static_cast<int>(point_k / (range * cos_lat) + 0.5f), side, width);
    const float kx = z_per_px2 * cos_lat * cos_lat, ky = z_per_px2;
    const auto id = static_cast<std::uint32_t>(first_id + i);
    const int x0 = ui - side_x / 2, y0 = std::max(0, vi - side / 2), y1 = std::min(height - 1, vi - side / 2 + side - 1);
    for (int py = y0; py <= y1; ++py) {
      std::uint64_t* row = keys + static_cast<std::size_t>(py) * width;
      const float dy = static_cast<float>(py) - v;
      for (int k = 0; k < side_x; ++k) {
        const int px = x0 + k;
        const float dx = static_cast<float>(px) - u;
        const float depth = range + kx * dx * dx + ky * dy * dy;
        const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(depth)) << 32) | id;
        std::uint64_t& slot = row[((px % width) + width) % width];
        if (key < slot) slot = key;
      }
    }
  }
}

}  // namespace

SplatRenderer::SplatRenderer(RenderOptions options) : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("invalid render options: " + why);
}

void SplatRenderer::Render(const PointCloud& cloud, float spacing, const Rigid3& cam_from_world,
                           const Intrinsics& intrinsics, Frame* frame) {
  const PointSpan span{0, cloud.size(), spacing};
  Render(std::span<const Point>(cloud.points.data(), cloud.size()), std::span<const PointSpan>(&span, 1),
         cloud.origin, cam_from_world, intrinsics, frame);
}

void SplatRenderer::Render(std::span<const Point> points, std::span<const PointSpan> spans,
                           const Eigen::Vector3d& origin, const Rigid3& cam_from_world,
                           const Intrinsics& intrinsics, Frame* frame) {
  const int width = intrinsics.width, height = intrinsics.height;
  AT_CHECK(width > 0 && height > 0);
  AT_CHECK(points.size() < std::size_t{0xffffffffu});
  frame->Resize(width, height);
  const std::size_t npix = frame->pixels();
  std::size_t total = 0;
  for (const PointSpan& s : spans) {
    AT_CHECK(s.begin + s.count <= points.size());
    total += s.count;
  }
  // Small views are not worth a second thread.
  const int threads = total < 20000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  if (static_cast<int>(keys_.size()) < threads) {
    keys_.resize(threads);
    size_lut_.resize(threads);
  }
  const Transform tf = CamFromCloud(cam_from_world, origin);
  // The pinhole kernels' parameters, the same for every span but size_k_of_code: each thread's
  // table holds the size factor of the spacing codes 1-255 (computed once here) and, in entry 0,
  // that of the span being drawn.
  PinholeParams pinhole{};
  if (options_.projection == Projection::kPinhole) {
    pinhole.fx = static_cast<float>(intrinsics.fx);
    pinhole.fy = static_cast<float>(intrinsics.fy);
    pinhole.cx = static_cast<float>(intrinsics.cx);
    pinhole.cy = static_cast<float>(intrinsics.cy);
    pinhole.inv_fx = static_cast<float>(1.0 / intrinsics.fx);
    pinhole.depth_band = static_cast<float>(options_.depth_band);
    pinhole.near = static_cast<float>(std::max(options_.near, 1e-9));
    pinhole.far = static_cast<float>(options_.far);
    pinhole.width = width;
    pinhole.height = height;
    pinhole.max_side = options_.max_splat_px;
    for (int c = 1; c < 256; ++c) {
      size_lut_[0][c] = static_cast<float>(options_.splat_scale * DecodeSpacing(static_cast<std::uint8_t>(c)) * intrinsics.fx);
    }
    for (int t = 1; t < threads; ++t) size_lut_[t] = size_lut_[0];
  }
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); };
  auto t0 = Clock::now();

  ParallelChunks(static_cast<std::size_t>(threads), threads, [&](std::size_t thread_begin, std::size_t thread_end, int) {
    for (std::size_t t = thread_begin; t < thread_end; ++t) {
      std::vector<std::uint64_t>& keys = keys_[t];
      // + a sink entry for the vector kernel, and slack for DrawSplat3's rows of 4 keys.
      keys.assign(npix + 4, kEmptyKey);
      for (const PointSpan& s : spans) {
        // Chunk boundaries on multiples of 8: the vector kernels (FMA) and their scalar tail round
        // differently, so a point must take the same path whatever the thread count (the
        // trajectory is then byte-identical with 1 or 2 threads).
        const std::size_t blocks = s.count / 8;
        const std::size_t b = blocks * t / threads * 8;
        const std::size_t e = t + 1 == static_cast<std::size_t>(threads) ? s.count : blocks * (t + 1) / threads * 8;
        const Point* base = points.data() + s.begin + b;
        const auto first = static_cast<std::uint32_t>(s.begin + b);
        if (options_.projection == Projection::kPinhole) {
          PinholeParams p = pinhole;
          std::array<float, 256>& lut = size_lut_[t];
          lut[0] = static_cast<float>(options_.splat_scale * s.spacing * intrinsics.fx);
          p.size_k_of_code = lut.data();
#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__FMA__)
          SplatPinholeAvx512(base, e - b, first, tf, p, keys.data());
#elif defined(__AVX2__) && defined(__FMA__)
          SplatPinholeAvx2(base, e - b, first, tf, p, keys.data());
#else
          SplatPinhole(base, e - b, first, tf, p, keys.data());
#endif
        } else {
          SplatEquirect(base, e - b, first, tf, s.spacing, static_cast<float>(options_.splat_scale),
                        static_cast<float>(options_.near), static_cast<float>(options_.far), width,
                        height, options_.max_splat_px, keys.data());
        }
      }
    }
  });
  timings_.splat_ms = ms_since(t0);
  t0 = Clock::now();
  // Merge the per-thread buffers by min (order-independent, hence deterministic).
  std::uint64_t* k0 = keys_[0].data();
  for (int t = 1; t < threads; ++t) {
    const std::uint64_t* kt = keys_[t].data();
    for (std::size_t i = 0; i < npix; ++i) k0[i] = std::min(k0[i], kt[i]);
  }
  timings_.merge_ms = ms_since(t0);
  t0 = Clock::now();
  Resolve(points, cam_from_world, origin, frame);
  timings_.resolve_ms = ms_since(t0);
  const int post_threads = npix < 50000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  t0 = Clock::now();
  if (options_.fill_levels > 0 && options_.see_through_band > 0) {
    RemoveSeeThrough(std::max(1, (1 << options_.fill_levels) / 2), options_.see_through_band, frame, post_threads);
  }
  FillHoles(options_.fill_levels, frame, post_threads);
  ComputeLuminance(frame);
  timings_.fill_ms = ms_since(t0);
}

void SplatRenderer::Resolve(std::span<const Point> points, const Rigid3& cam_from_world,
                            const Eigen::Vector3d& origin, Frame* frame) {
  const std::uint64_t* keys = keys_[0].data();
  const Transform tf = CamFromCloud(cam_from_world, origin);
  const bool range = options_.projection == Projection::kEquirectangular;
  const std::size_t npix = frame->pixels();
  const int threads = npix < 50000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  // Each pixel fetches its point at random in a large array: prefetch a few pixels ahead, and
  // split the pixels between threads.
  constexpr std::size_t kAhead = 16;
  ParallelChunks(npix, threads, [&](std::size_t begin, std::size_t end, int) {
    for (std::size_t i = begin; i < end; ++i) {
      if (i + kAhead < end && keys[i + kAhead] != kEmptyKey) {
        __builtin_prefetch(&points[static_cast<std::uint32_t>(keys[i + kAhead] & 0xffffffffu)]);
      }
      const std::uint64_t key = keys[i];
      if (key == kEmptyKey) {
        frame->rgb[3 * i] = frame->rgb[3 * i + 1] = frame->rgb[3 * i + 2] = 255;
        frame->depth[i] = std::numeric_limits<float>::infinity();
        frame->point_id[i] = kNoPoint;
        frame->source[i] = PixelSource::kBackground;
        continue;
      }
      const auto id = static_cast<std::uint32_t>(key & 0xffffffffu);
      const Point& p = points[id];
      frame->rgb[3 * i] = p.r;
      frame->rgb[3 * i + 1] = p.g;
      frame->rgb[3 * i + 2] = p.b;
      // The key's depth includes the splat's paraboloid offset: recompute the point's own depth,
      // with the same float arithmetic as the splatting pass.
      const float* r = tf.r;
      const float xc = r[0] * p.x + r[1] * p.y + r[2] * p.z + tf.t[0];
      const float yc = r[3] * p.x + r[4] * p.y + r[5] * p.z + tf.t[1];
      const float zc = r[6] * p.x + r[7] * p.y + r[8] * p.z + tf.t[2];
      frame->depth[i] = range ? std::sqrt(xc * xc + yc * yc + zc * zc) : zc;
      frame->point_id[i] = id;
      frame->source[i] = PixelSource::kPoint;
    }
  });
}

}  // namespace autotour::render
