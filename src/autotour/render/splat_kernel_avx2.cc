// The AVX2 + FMA pinhole kernel: SplatPinholeLanes with 8 lanes. Compiled with -mavx2 -mfma
// whatever the baseline (CMakeLists.txt) and called only on CPUs that have them
// (ChoosePinholeKernel). Intrinsics and internal functions only: see splat_kernels.h for why.

#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "autotour/render/splat_kernel_lanes.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {
namespace {

// Eight lanes, masks as vectors of all-ones / zero lanes. Load: four 256-bit loads hold 8 points;
// a 4x4 transpose per 128-bit lane yields x, y, z and the colour word in lane order
// 0 2 4 6 1 3 5 7.
struct Avx2Lanes {
  using F = __m256;
  using I = __m256i;
  using M = __m256i;
  static constexpr int kLanes = 8;
  static constexpr int kLane[8] = {0, 2, 4, 6, 1, 3, 5, 7};
  static constexpr bool kMaskedStores = false;

  static void Load(const float* f, F& X, F& Y, F& Z, F& W) {
    const __m256 a = _mm256_loadu_ps(f), b = _mm256_loadu_ps(f + 8), c = _mm256_loadu_ps(f + 16),
                 d = _mm256_loadu_ps(f + 24);
    const __m256 lo_ab = _mm256_unpacklo_ps(a, b), hi_ab = _mm256_unpackhi_ps(a, b);
    const __m256 lo_cd = _mm256_unpacklo_ps(c, d), hi_cd = _mm256_unpackhi_ps(c, d);
    X = _mm256_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(1, 0, 1, 0));
    Y = _mm256_shuffle_ps(lo_ab, lo_cd, _MM_SHUFFLE(3, 2, 3, 2));
    Z = _mm256_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(1, 0, 1, 0));
    W = _mm256_shuffle_ps(hi_ab, hi_cd, _MM_SHUFFLE(3, 2, 3, 2));
  }
  static F SetF(float x) { return _mm256_set1_ps(x); }
  static I SetI(int x) { return _mm256_set1_epi32(x); }
  static F Add(F a, F b) { return _mm256_add_ps(a, b); }
  static F Sub(F a, F b) { return _mm256_sub_ps(a, b); }
  static F Mul(F a, F b) { return _mm256_mul_ps(a, b); }
  static F Div(F a, F b) { return _mm256_div_ps(a, b); }
  static F Fmadd(F a, F b, F c) { return _mm256_fmadd_ps(a, b, c); }
  static F MinF(F a, F b) { return _mm256_min_ps(a, b); }
  static F MaxF(F a, F b) { return _mm256_max_ps(a, b); }
  static M CmpGt(F a, F b) { return _mm256_castps_si256(_mm256_cmp_ps(a, b, _CMP_GT_OQ)); }
  static M CmpLt(F a, F b) { return _mm256_castps_si256(_mm256_cmp_ps(a, b, _CMP_LT_OQ)); }
  static M CmpGe(F a, F b) { return _mm256_castps_si256(_mm256_cmp_ps(a, b, _CMP_GE_OQ)); }
  static M And(M a, M b) { return _mm256_and_si256(a, b); }
  static unsigned Bits(M m) {
    return static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(m)));
  }
  static bool Any(M m) { return !_mm256_testz_si256(m, m); }
  static F ZeroUnless(M m, F x) { return _mm256_and_ps(x, _mm256_castsi256_ps(m)); }
  static F Gather(const float* table, I index) { return _mm256_i32gather_ps(table, index, 4); }
  static I SpacingCode(F w) { return _mm256_srli_epi32(_mm256_castps_si256(w), 24); }
  static I AddI(I a, I b) { return _mm256_add_epi32(a, b); }
  static I SubI(I a, I b) { return _mm256_sub_epi32(a, b); }
  static I MulloI(I a, I b) { return _mm256_mullo_epi32(a, b); }
  static I MaxI(I a, I b) { return _mm256_max_epi32(a, b); }
  static I HalfI(I a) { return _mm256_srli_epi32(a, 1); }
  static M CmpGtI(I a, I b) { return _mm256_cmpgt_epi32(a, b); }
  static M CmpEqI(I a, I b) { return _mm256_cmpeq_epi32(a, b); }
  static I Cvtt(F x) { return _mm256_cvttps_epi32(x); }
  static F Cvt(I x) { return _mm256_cvtepi32_ps(x); }
  static void StoreF(float* to, F x) { _mm256_store_ps(to, x); }
  static void StoreI(std::int32_t* to, I x) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(to), x);
  }

  explicit Avx2Lanes(const PinholeParams& p)
      : sink_(_mm256_set1_epi32(p.width * p.height)), width_(p.width) {}

  // One-pixel splats through a branch-free min into the z-buffer: lanes that draw nothing there
  // write to the sink entry at keys[width * height].
  void DrawOnePixel(std::uint64_t* keys, M draw, I index, F z, std::uint64_t first) const {
    alignas(32) std::int32_t pix[8];
    alignas(32) std::uint32_t zbits[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(pix), _mm256_blendv_epi8(sink_, index, draw));
    _mm256_store_si256(reinterpret_cast<__m256i*>(zbits), _mm256_castps_si256(z));
    for (int j = 0; j < 8; ++j) {
      const std::uint64_t key = (static_cast<std::uint64_t>(zbits[j]) << 32) | (first + kLane[j]);
      std::uint64_t& slot = keys[pix[j]];
      slot = key < slot ? key : slot;
    }
  }

  // Side-2 splats of the lanes in `bits`: the four depths of each lane transposed together, then
  // four key updates a point.
  void DrawSide2(std::uint64_t* keys, unsigned bits, I px00, std::uint64_t first, F d00, F d10,
                 F d01, F d11) const {
    alignas(32) float quad[32];
    alignas(32) std::int32_t pix[8];
    // Transpose: quad[4 j .. 4 j + 3] = the four depths of lane j (register lane order).
    const __m256 a0 = _mm256_unpacklo_ps(d00, d10), a1 = _mm256_unpacklo_ps(d01, d11);
    const __m256 c0 = _mm256_unpackhi_ps(d00, d10), c1 = _mm256_unpackhi_ps(d01, d11);
    const __m256 l04 = _mm256_shuffle_ps(a0, a1, _MM_SHUFFLE(1, 0, 1, 0)),
                 l15 = _mm256_shuffle_ps(a0, a1, _MM_SHUFFLE(3, 2, 3, 2));
    const __m256 l26 = _mm256_shuffle_ps(c0, c1, _MM_SHUFFLE(1, 0, 1, 0)),
                 l37 = _mm256_shuffle_ps(c0, c1, _MM_SHUFFLE(3, 2, 3, 2));
    _mm256_store_ps(quad, _mm256_permute2f128_ps(l04, l15, 0x20));       // lanes 0, 1
    _mm256_store_ps(quad + 8, _mm256_permute2f128_ps(l26, l37, 0x20));   // lanes 2, 3
    _mm256_store_ps(quad + 16, _mm256_permute2f128_ps(l04, l15, 0x31));  // lanes 4, 5
    _mm256_store_ps(quad + 24, _mm256_permute2f128_ps(l26, l37, 0x31));  // lanes 6, 7
    _mm256_store_si256(reinterpret_cast<__m256i*>(pix), px00);
    for (; bits != 0; bits &= bits - 1) {
      const int j = __builtin_ctz(bits);
      std::uint64_t* row0 = keys + pix[j];
      std::uint64_t* row1 = row0 + width_;
      const std::uint64_t id = first + kLane[j];
      const std::uint32_t* q = reinterpret_cast<const std::uint32_t*>(quad + 4 * j);
      // Scalar 8-byte updates: neighbouring splats overlap, and a load that spans part of an
      // earlier vector store cannot be forwarded from it.
      auto update = [](std::uint64_t& slot, std::uint64_t key) { slot = key < slot ? key : slot; };
      update(row0[0], (static_cast<std::uint64_t>(q[0]) << 32) | id);
      update(row0[1], (static_cast<std::uint64_t>(q[1]) << 32) | id);
      update(row1[0], (static_cast<std::uint64_t>(q[2]) << 32) | id);
      update(row1[1], (static_cast<std::uint64_t>(q[3]) << 32) | id);
    }
  }

  // The last (count mod 8) points: the scalar kernel (baseline ISA, its own translation unit).
  static void Tail(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                   const PinholeParams& p, std::uint64_t* keys) {
    SplatPinholeScalar(pts, count, first_id, tf, p, keys);
  }

 private:
  __m256i sink_;
  int width_;
};

}  // namespace

void SplatPinholeAvx2(const Point* pts, std::size_t count, std::uint32_t first_id,
                      const Transform& tf, const PinholeParams& p, std::uint64_t* keys) {
  SplatPinholeLanes<Avx2Lanes>(pts, count, first_id, tf, p, keys);
}

}  // namespace autotour::render
