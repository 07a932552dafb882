// The AVX-512 pinhole kernel: SplatPinholeLanes with 16 lanes; an iteration's fixed costs (its
// branches above all) are shared by twice the points of the AVX2 kernel. Compiled with
// -mavx512f -mavx512vl (CMakeLists.txt) and called only on CPUs that have them
// (ChoosePinholeKernel). Intrinsics and internal functions only: see splat_kernels.h for why.

#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "autotour/render/splat_kernel_lanes.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {
namespace {

// Draws the splats of side 2 of up to eight lanes (mask `lanes`), each wholly inside the image:
// depths d00, d10, d01, d11 at pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1),
// px00 the index of (x0, y0), ids the lanes' point indices. The keys now in the four pixels of
// every lane are read before any lane updates them. Keys only decrease, so a lane whose four keys
// lose to these would lose after the other lanes' updates too: it is skipped. In a deep view most
// are (about 85 % at the 100 M bench scan). The two keys of a row are adjacent: one 16-byte load
// per lane and row, four to a vector, in the lane order of unpacklo / unpackhi of the new keys
// (lanes 0 2 4 6 and 1 3 5 7); 9 % faster than four 8-key gathers (lod_bench ab, tour views).
inline void DrawSide2Lanes(std::uint64_t* keys, int width, __mmask8 lanes, __m256i px00,
                           __m512i ids, __m256 d00, __m256 d10, __m256 d01, __m256 d11) {
  if (lanes == 0) return;
  auto key_of = [&](__m256 depth) {  // (depth bits << 32) | id, the eight lanes
    return _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm256_castps_si256(depth)), 32),
                           ids);
  };
  const __m512i k00 = key_of(d00), k10 = key_of(d10), k01 = key_of(d01), k11 = key_of(d11);
  alignas(32) std::int32_t pix[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(pix),
                     _mm256_maskz_mov_epi32(lanes, px00));  // others read pixel 0
  auto pairs = [&](int j0, int j1, int j2, int j3,
                   int row) {  // the keys of (x0, x0 + 1) in a row of 4 lanes
    const std::uint64_t* at = keys + static_cast<std::ptrdiff_t>(row) * width;
    __m512i four =
        _mm512_castsi128_si512(_mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j0])));
    four = _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j1])),
                              1);
    four = _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j2])),
                              2);
    return _mm512_inserti32x4(four, _mm_loadu_si128(reinterpret_cast<const __m128i*>(at + pix[j3])),
                              3);
  };
  // Bits 2q and 2q + 1 of these masks: the two pixels of a row of lane 2q (even) or 2q + 1 (odd).
  const unsigned even =
      _mm512_cmplt_epu64_mask(_mm512_unpacklo_epi64(k00, k10), pairs(0, 2, 4, 6, 0)) |
      _mm512_cmplt_epu64_mask(_mm512_unpacklo_epi64(k01, k11), pairs(0, 2, 4, 6, 1));
  const unsigned odd =
      _mm512_cmplt_epu64_mask(_mm512_unpackhi_epi64(k00, k10), pairs(1, 3, 5, 7, 0)) |
      _mm512_cmplt_epu64_mask(_mm512_unpackhi_epi64(k01, k11), pairs(1, 3, 5, 7, 1));
  const unsigned wins =
      lanes & (((even | (even >> 1)) & 0x55u) | (((odd | (odd >> 1)) & 0x55u) << 1));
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

// Sixteen lanes, masks as __mmask16. Load: four 512-bit loads hold 16 points; the 4x4 transpose
// per 128-bit lane puts point 4 i + q in lane 4 q + i.
struct Avx512Lanes {
  using F = __m512;
  using I = __m512i;
  using M = __mmask16;
  static constexpr int kLanes = 16;
  static constexpr int kLane[16] = {0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15};
  static constexpr bool kMaskedStores = true;

  static void Load(const float* f, F& X, F& Y, F& Z, F& W) {
    const __m512 a = _mm512_loadu_ps(f), b = _mm512_loadu_ps(f + 16), c = _mm512_loadu_ps(f + 32),
                 d = _mm512_loadu_ps(f + 48);
    const __m512 lo_ab = _mm512_unpacklo_ps(a, b), hi_ab = _mm512_unpackhi_ps(a, b);
    const __m512 lo_cd = _mm512_unpacklo_ps(c, d), hi_cd = _mm512_unpackhi_ps(c, d);
    X = _mm512_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(1, 0, 1, 0));
    Y = _mm512_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(3, 2, 3, 2));
    Z = _mm512_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(1, 0, 1, 0));
    W = _mm512_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(3, 2, 3, 2));
  }
  static F SetF(float x) { return _mm512_set1_ps(x); }
  static I SetI(int x) { return _mm512_set1_epi32(x); }
  static F Add(F a, F b) { return _mm512_add_ps(a, b); }
  static F Sub(F a, F b) { return _mm512_sub_ps(a, b); }
  static F Mul(F a, F b) { return _mm512_mul_ps(a, b); }
  static F Div(F a, F b) { return _mm512_div_ps(a, b); }
  static F Fmadd(F a, F b, F c) { return _mm512_fmadd_ps(a, b, c); }
  static F MinF(F a, F b) { return _mm512_min_ps(a, b); }
  static F MaxF(F a, F b) { return _mm512_max_ps(a, b); }
  static M CmpGt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
  static M CmpLt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
  static M CmpGe(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
  static M And(M a, M b) { return static_cast<M>(a & b); }
  static unsigned Bits(M m) { return m; }
  static bool Any(M m) { return m != 0; }
  static F ZeroUnless(M m, F x) { return _mm512_maskz_mov_ps(m, x); }
  static F Gather(const float* table, I index) { return _mm512_i32gather_ps(index, table, 4); }
  static I SpacingCode(F w) { return _mm512_srli_epi32(_mm512_castps_si512(w), 24); }
  static I AddI(I a, I b) { return _mm512_add_epi32(a, b); }
  static I SubI(I a, I b) { return _mm512_sub_epi32(a, b); }
  static I MulloI(I a, I b) { return _mm512_mullo_epi32(a, b); }
  static I MaxI(I a, I b) { return _mm512_max_epi32(a, b); }
  static I HalfI(I a) { return _mm512_srli_epi32(a, 1); }
  static M CmpGtI(I a, I b) { return _mm512_cmpgt_epi32_mask(a, b); }
  static M CmpEqI(I a, I b) { return _mm512_cmpeq_epi32_mask(a, b); }
  static I Cvtt(F x) { return _mm512_cvttps_epi32(x); }
  static F Cvt(I x) { return _mm512_cvtepi32_ps(x); }
  static void StoreF(float* to, F x) { _mm512_store_ps(to, x); }
  static void StoreI(std::int32_t* to, I x) { _mm512_store_si512(to, x); }

  explicit Avx512Lanes(const PinholeParams& p)
      : lanes_lo_(
            _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13)),  // kLane as 64-bit offsets, lanes 0-7
        lanes_hi_(_mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15)),  // and 8-15
        empty_keys_(_mm512_set1_epi64(static_cast<long long>(kEmptyKey))),
        width_(p.width) {}

  // One-pixel splats: as side 2, the keys there are read first (two 8-key gathers), winners
  // updated.
  void DrawOnePixel(std::uint64_t* keys, M draw, I index, F z, std::uint64_t first_point) const {
    const unsigned draw1 = draw;
    const __m512i first = _mm512_set1_epi64(static_cast<long long>(first_point));
    const __m512i bits = _mm512_castps_si512(z);
    const __m512i k_lo =
        _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm512_castsi512_si256(bits)), 32),
                        _mm512_add_epi64(first, lanes_lo_));
    const __m512i k_hi = _mm512_or_si512(
        _mm512_slli_epi64(_mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(bits, 1)), 32),
        _mm512_add_epi64(first, lanes_hi_));
    const __m512i now_lo = _mm512_mask_i32gather_epi64(empty_keys_, static_cast<__mmask8>(draw1),
                                                       _mm512_castsi512_si256(index),
                                                       reinterpret_cast<const long long*>(keys), 8);
    const __m512i now_hi = _mm512_mask_i32gather_epi64(
        empty_keys_, static_cast<__mmask8>(draw1 >> 8), _mm512_extracti64x4_epi64(index, 1),
        reinterpret_cast<const long long*>(keys), 8);
    const unsigned wins =
        draw1 & (static_cast<unsigned>(_mm512_cmplt_epu64_mask(k_lo, now_lo)) |
                 (static_cast<unsigned>(_mm512_cmplt_epu64_mask(k_hi, now_hi)) << 8));
    if (wins == 0) return;
    alignas(64) std::uint64_t lane_keys[16];
    alignas(64) std::int32_t pix[16];
    _mm512_store_si512(lane_keys, k_lo);
    _mm512_store_si512(lane_keys + 8, k_hi);
    _mm512_store_si512(pix, index);
    for (unsigned w = wins; w != 0; w &= w - 1) {
      const int j = __builtin_ctz(w);
      std::uint64_t& slot = keys[pix[j]];
      slot = lane_keys[j] < slot ? lane_keys[j] : slot;
    }
  }

  // Side-2 splats: DrawSide2Lanes, eight lanes at a time (lanes 0-7 and 8-15, points
  // first + kLane[j]).
  void DrawSide2(std::uint64_t* keys, unsigned bits, I px00, std::uint64_t first_point, F d00,
                 F d10, F d01, F d11) const {
    const __m512i first = _mm512_set1_epi64(static_cast<long long>(first_point));
    auto lo = [](__m512 x) { return _mm512_castps512_ps256(x); };
    auto hi = [](__m512 x) {
      return _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(x), 1));
    };
    DrawSide2Lanes(keys, width_, static_cast<__mmask8>(bits), _mm512_castsi512_si256(px00),
                   _mm512_add_epi64(first, lanes_lo_), lo(d00), lo(d10), lo(d01), lo(d11));
    DrawSide2Lanes(keys, width_, static_cast<__mmask8>(bits >> 8),
                   _mm512_extracti64x4_epi64(px00, 1), _mm512_add_epi64(first, lanes_hi_), hi(d00),
                   hi(d10), hi(d01), hi(d11));
  }

  // The last (count mod 16) points: the AVX2 kernel (every CPU with AVX-512F/VL has AVX2 + FMA;
  // ChoosePinholeKernel checks both), whose keys are the same bits.
  static void Tail(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                   const PinholeParams& p, std::uint64_t* keys) {
    SplatPinholeAvx2(pts, count, first_id, tf, p, keys);
  }

 private:
  __m512i lanes_lo_, lanes_hi_, empty_keys_;
  int width_;
};

}  // namespace

void SplatPinholeAvx512(const Point* pts, std::size_t count, std::uint32_t first_id,
                        const Transform& tf, const PinholeParams& p, std::uint64_t* keys) {
  SplatPinholeLanes<Avx512Lanes>(pts, count, first_id, tf, p, keys);
}

}  // namespace autotour::render
