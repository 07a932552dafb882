#pragma once

// The vector pinhole kernel, one template for the AVX2 (8 lanes) and the AVX-512 (16 lanes)
// kernels: the projection prologue, the splat sides and their culling, the depths of side-2
// splats and the per-lane drawing of the rest are written once; a lane-traits type V supplies
// the vector types and operations, and its own drawing of one-pixel and side-2 splats (where the
// two ISAs differ: AVX-512 has gathers, masks and unsigned 64-bit compares). Per lane the same
// operations run in the same order whatever V, so a point's keys are the same bits whichever
// vector kernel draws it.
//
// Included only by splat_kernel_avx2.cc and splat_kernel_avx512.cc, each compiled with its own
// ISA: everything here has internal linkage and instantiates no std:: function (splat_kernels.h).
//
// V provides:
//   F, I, M               float vector, int32 vector, lane mask (kLanes lanes);
//   kLanes, kLane[j]      lanes, and the point (offset in the block) lane j holds after Load;
//   kMaskedStores         whether DrawSplat3 may use masked 64-bit loads and stores (AVX-512VL);
//   Load(f, X, Y, Z, W)   the kLanes 16-byte records at f as x, y, z and the colour word;
//   SetF, SetI, Add, Sub, Mul, Div, Fmadd, MinF, MaxF, CmpGt, CmpLt, CmpGe (ordered, quiet),
//   ZeroUnless(m, x), Gather(table, i), SpacingCode(W) (the word's top byte), Bits(m), Any(m),
//   And(m, m), AddI, SubI, MulloI, MaxI, HalfI (>> 1), CmpGtI, CmpEqI, Cvtt (truncation), Cvt,
//   StoreF, StoreI (aligned);
//   DrawOnePixel(keys, draw, index, z, first)        the one-pixel splats of lanes `draw`;
//   DrawSide2(keys, bits, px00, first, d00..d11)     side-2 splats wholly inside the image;
//   Tail(...)             the kernel for the last (count mod kLanes) points.

#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "autotour/render/splat_draw.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {
namespace {

// DrawSplat for a splat of side 3 wholly inside the image: one 4-pixel vector per row, the fourth
// lane keeping its key. Same arithmetic (ParaboloidDepth) as DrawSplat's scalar loop, which draws
// such splats (its 4-wide loop needs rows of 4), so the keys are the same. (Splats of side 2 are
// drawn by V::DrawSide2.) Without masked stores it reads and writes back (unchanged) one key past
// the row's end: the z-buffer has slack.
template <bool kMaskedStores>
inline void DrawSplat3(std::uint64_t* keys, int width, float u, float v, int ui, int vi, float z,
                       float z_per_px2, std::uint32_t id) {
  const int x0 = ui - 1, y0 = vi - 1;
  const __m128 dx = _mm_sub_ps(
      _mm_add_ps(_mm_set1_ps(static_cast<float>(x0)), _mm_setr_ps(0.0f, 1.0f, 2.0f, 3.0f)),
      _mm_set1_ps(u));
  const __m128 zv = _mm_set1_ps(z), kv = _mm_set1_ps(z_per_px2);
  const __m256i idv = _mm256_set1_epi64x(id);
  for (int r = 0; r < 3; ++r) {
    std::uint64_t* row = keys + static_cast<std::size_t>(y0 + r) * width + x0;
    const float dy = static_cast<float>(y0 + r) - v;
    // ParaboloidDepth, four pixels at once.
    const __m128 depth = _mm_fmadd_ps(_mm_fmadd_ps(dx, dx, _mm_set1_ps(dy * dy)), kv, zv);
    const __m256i key =
        _mm256_or_si256(_mm256_slli_epi64(_mm256_cvtepu32_epi64(_mm_castps_si128(depth)), 32), idv);
    if constexpr (kMaskedStores) {
      _mm256_mask_storeu_epi64(row, 0x7, _mm256_min_epu64(_mm256_maskz_loadu_epi64(0x7, row), key));
    } else {
      // The fourth lane takes the empty key, so it never wins.
      const __m256i fourth = _mm256_setr_epi64x(0, 0, 0, -1);
      const __m256i empty = _mm256_set1_epi64x(static_cast<long long>(kEmptyKey));
      const __m256i old_keys = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row));
      const __m256i masked = _mm256_blendv_epi8(key, empty, fourth);
      _mm256_storeu_si256(
          reinterpret_cast<__m256i*>(row),
          _mm256_blendv_epi8(old_keys, masked, _mm256_cmpgt_epi64(old_keys, masked)));
    }
  }
}

// What the vector kernel keeps of the N lanes of an iteration for the splats it leaves to the
// per-lane drawers (side 3 and larger, or cut by the image's border).
template <int N, bool kMaskedStores>
struct LaneSplats {
  alignas(64) std::int32_t ui[N], vi[N], side[N];
  alignas(64) float u[N], v[N], z[N], z_per_px2[N];
  // Draws the lanes in `bits` (lane j is point first + lane[j]): side 3 wholly inside the image
  // by DrawSplat3, any other by DrawSplat.
  void Draw(std::uint64_t* keys, const PinholeParams& p, unsigned bits, std::uint64_t first,
            const int* lane) const {
    for (; bits != 0; bits &= bits - 1) {
      const int j = __builtin_ctz(bits);
      const auto id = static_cast<std::uint32_t>(first + lane[j]);
      const int sd = side[j], x0 = ui[j] - sd / 2, y0 = vi[j] - sd / 2;
      if (sd == 3 && x0 >= 0 && x0 + 3 <= p.width && y0 >= 0 && y0 + 3 <= p.height) {
        DrawSplat3<kMaskedStores>(keys, p.width, u[j], v[j], ui[j], vi[j], z[j], z_per_px2[j], id);
      } else {
        DrawSplat(keys, p.width, p.height, u[j], v[j], ui[j], vi[j], sd, z[j], z_per_px2[j], id);
      }
    }
  }
};

// The kernel, V::kLanes points per iteration (the scalar kernel does not vectorise: the 16-byte
// records mix floats and bytes). V::Load turns kLanes records into x, y, z vectors; the
// projection and the validity test follow SplatPinholeScalar's operations (with explicit FMAs).
// One-pixel splats go to V::DrawOnePixel, side-2 splats wholly inside the image to V::DrawSide2
// (their four depths computed here for all lanes), the rest to the per-lane drawers.
template <class V>
inline void SplatPinholeLanes(const Point* pts, std::size_t count, std::uint32_t first_id,
                              const Transform& tf, const PinholeParams& p, std::uint64_t* keys) {
  static_assert(sizeof(Point) == 16);
  using F = typename V::F;
  using I = typename V::I;
  using M = typename V::M;
  constexpr int kN = V::kLanes;
  const V lanes(p);
  const std::size_t n_full = count / kN * kN;
  const float margin = 0.5f * static_cast<float>(p.max_side);
  const F r0 = V::SetF(tf.r[0]), r1 = V::SetF(tf.r[1]), r2 = V::SetF(tf.r[2]);
  const F r3 = V::SetF(tf.r[3]), r4 = V::SetF(tf.r[4]), r5 = V::SetF(tf.r[5]);
  const F r6 = V::SetF(tf.r[6]), r7 = V::SetF(tf.r[7]), r8 = V::SetF(tf.r[8]);
  const F t0 = V::SetF(tf.t[0]), t1 = V::SetF(tf.t[1]), t2 = V::SetF(tf.t[2]);
  const F fx = V::SetF(p.fx), fy = V::SetF(p.fy), cx = V::SetF(p.cx), cy = V::SetF(p.cy);
  const F near = V::SetF(p.near), far = V::SetF(p.far);
  const F umin = V::SetF(-0.5f - margin),
          umax = V::SetF(static_cast<float>(p.width) - 0.5f + margin);
  const F vmin = V::SetF(-0.5f - margin),
          vmax = V::SetF(static_cast<float>(p.height) - 0.5f + margin);
  const F one = V::SetF(1.0f), half = V::SetF(0.5f),
          max_side = V::SetF(static_cast<float>(p.max_side));
  // floor(u + 0.5) = trunc(u + 0.5 + kBias) - kBias for u + 0.5 + kBias > 0 (valid lanes).
  constexpr float kBias = 4096.0f;
  const F round_bias = V::SetF(0.5f + kBias);
  const I bias_i = V::SetI(static_cast<int>(kBias));
  const I width_i = V::SetI(p.width), height_i = V::SetI(p.height);
  const I one_i = V::SetI(1), two_i = V::SetI(2), zero_i = V::SetI(0), minus_one_i = V::SetI(-1);
  const I width_1_i = V::SetI(p.width - 1), height_1_i = V::SetI(p.height - 1);
  const F inv_fx = V::SetF(p.inv_fx), depth_band = V::SetF(p.depth_band);
  LaneSplats<kN, V::kMaskedStores> rest;
  for (std::size_t b = 0; b < n_full; b += kN) {
    F X, Y, Z, W;
    V::Load(reinterpret_cast<const float*>(pts + b), X, Y, Z, W);
    const F xc = V::Fmadd(r0, X, V::Fmadd(r1, Y, V::Fmadd(r2, Z, t0)));
    const F yc = V::Fmadd(r3, X, V::Fmadd(r4, Y, V::Fmadd(r5, Z, t1)));
    const F zc = V::Fmadd(r6, X, V::Fmadd(r7, Y, V::Fmadd(r8, Z, t2)));
    const F inv = V::Div(one, zc);
    const F u = V::Fmadd(V::Mul(fx, xc), inv, cx);
    const F v = V::Fmadd(V::Mul(fy, yc), inv, cy);
    const M valid = V::And(V::And(V::And(V::CmpGt(zc, near), V::CmpLt(zc, far)),
                                  V::And(V::CmpGe(u, umin), V::CmpLt(u, umax))),
                           V::And(V::CmpGe(v, vmin), V::CmpLt(v, vmax)));
    const unsigned valid_bits = V::Bits(valid);
    if (valid_bits == 0) continue;
    const F size_k = V::Gather(p.size_k_of_code, V::SpacingCode(W));
    const F s = V::MinF(V::Fmadd(size_k, inv, half), max_side);
    const I side_i = V::MaxI(V::Cvtt(V::ZeroUnless(valid, s)), one_i);
    const I uix = V::SubI(V::Cvtt(V::Add(V::ZeroUnless(valid, u), round_bias)), bias_i);
    const I vix = V::SubI(V::Cvtt(V::Add(V::ZeroUnless(valid, v), round_bias)), bias_i);
    const M inside = V::And(V::And(V::CmpGtI(uix, minus_one_i), V::CmpGtI(width_i, uix)),
                            V::And(V::CmpGtI(vix, minus_one_i), V::CmpGtI(height_i, vix)));
    const M single = V::CmpEqI(side_i, one_i);
    const M draw1 = V::And(V::And(inside, single), valid);
    if (V::Any(draw1)) {  // some one-pixel splats (none when all are larger)
      lanes.DrawOnePixel(keys, draw1, V::AddI(V::MulloI(vix, width_i), uix), zc, first_id + b);
    }
    // Larger splats whose square misses the image draw nothing (DrawSplat's clipped square is
    // empty): `valid` lets centres through up to half the largest splat outside, and most of
    // those are small (at the 100 M bench scan's start, 1 in 7 of the splats of side 2).
    const I x_lo = V::SubI(uix, V::HalfI(side_i));
    const I y_lo = V::SubI(vix, V::HalfI(side_i));
    const M touches =
        V::And(V::And(V::CmpGtI(V::AddI(x_lo, side_i), zero_i), V::CmpGtI(width_i, x_lo)),
               V::And(V::CmpGtI(V::AddI(y_lo, side_i), zero_i), V::CmpGtI(height_i, y_lo)));
    unsigned big_bits = valid_bits & ~V::Bits(single) & V::Bits(touches);
    if (big_bits == 0) continue;
    // z_per_px2 of all lanes at once, with the scalar kernel's operations in its order.
    const F radius = V::Mul(half, V::Cvt(side_i));
    const F zpp =
        V::Div(V::Mul(zc, V::MaxF(V::Mul(inv_fx, radius), depth_band)), V::Mul(radius, radius));
    // Splats of side 2 wholly inside the image (most of a dense scan's LOD render): the depths
    // of their four pixels for all lanes at once (ParaboloidDepth). Pixels (x0, y0), (x0 + 1, y0),
    // (x0, y0 + 1), (x0 + 1, y0 + 1), x0 = ui - 1.
    const I x0v = V::SubI(uix, one_i), y0v = V::SubI(vix, one_i);
    const M two_by_two = V::And(V::And(V::CmpEqI(side_i, two_i), V::And(V::CmpGtI(x0v, minus_one_i),
                                                                        V::CmpGtI(width_1_i, x0v))),
                                V::And(V::CmpGtI(y0v, minus_one_i), V::CmpGtI(height_1_i, y0v)));
    const unsigned small_bits = big_bits & V::Bits(two_by_two);
    if (small_bits != 0) {
      const F x0f = V::Cvt(x0v), y0f = V::Cvt(y0v);
      const F dx0 = V::Sub(x0f, u), dx1 = V::Sub(V::Add(x0f, one), u);
      const F dy0 = V::Sub(y0f, v), dy1 = V::Sub(V::Add(y0f, one), v);
      const F dy0s = V::Mul(dy0, dy0), dy1s = V::Mul(dy1, dy1);
      const F d00 = V::Fmadd(V::Fmadd(dx0, dx0, dy0s), zpp, zc);
      const F d10 = V::Fmadd(V::Fmadd(dx1, dx1, dy0s), zpp, zc);
      const F d01 = V::Fmadd(V::Fmadd(dx0, dx0, dy1s), zpp, zc);
      const F d11 = V::Fmadd(V::Fmadd(dx1, dx1, dy1s), zpp, zc);
      lanes.DrawSide2(keys, small_bits, V::AddI(V::MulloI(y0v, width_i), x0v), first_id + b, d00,
                      d10, d01, d11);
      big_bits &= ~small_bits;
      if (big_bits == 0) continue;
    }
    V::StoreF(rest.u, u);
    V::StoreF(rest.v, v);
    V::StoreF(rest.z, zc);
    V::StoreI(rest.ui, uix);
    V::StoreI(rest.vi, vix);
    V::StoreI(rest.side, side_i);
    V::StoreF(rest.z_per_px2, zpp);
    rest.Draw(keys, p, big_bits, first_id + b, V::kLane);
  }
  if (n_full < count)
    V::Tail(pts + n_full, count - n_full, static_cast<std::uint32_t>(first_id + n_full), tf, p,
            keys);
}

}  // namespace
}  // namespace autotour::render
