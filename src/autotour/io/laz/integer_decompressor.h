#pragma once

// LASzip's IntegerCompressor, decoder side (M. Isenburg, "LASzip: lossless compression of LiDAR
// data", PE&RS 79(2), 2013, section "Compressing integers"). An integer is coded as the
// corrector c = real - prediction, folded into the value range of `bits` bits (or `range`):
//  * first k, the number of bits of c (c == 0 or 1: k = 0), with an adaptive symbol model chosen
//    by the caller's `context`;
//  * then, for k = 0, one adaptive bit (c is 0 or 1); for 1 <= k <= bits_high, c itself with the
//    adaptive model of its class k; for k > bits_high, the top bits_high bits adaptively and the
//    k - bits_high low bits raw; k = 32 (only with 32-bit values) means c = INT32_MIN.
//  * class k holds c in [-(2^k - 1), -2^(k-1)] and [2^(k-1) + 1, 2^k], coded as an index in
//    [0, 2^k).
// The result is wrapped into the range again, so it may wrap around at the ends of it.

#include <cstdint>
#include <vector>

#include "autotour/io/laz/arithmetic_decoder.h"

namespace autotour::io::laz {

class IntegerDecompressor {
 public:
  // `bits`: width of the values (1..32; 0 or 32 means the full 32-bit range); `contexts`: number
  // of independent k models; `bits_high`: corrector bits coded adaptively (the rest raw);
  // `range`: a value range that is not a power of two (overrides `bits`), 0 for none.
  IntegerDecompressor(ArithmeticDecoder* dec, std::uint32_t bits = 16, std::uint32_t contexts = 1,
                      std::uint32_t bits_high = 8, std::uint32_t range = 0);
  // Fresh models, as at the start of a chunk (LASzip's initDecompressor).
  void Reset();

  // The value predicted by `prediction` plus the decoded corrector, under the k model of
  // `context` (< contexts).
  std::int32_t Decompress(std::int32_t prediction, std::uint32_t context = 0) {
    std::uint32_t real =
        static_cast<std::uint32_t>(prediction) + static_cast<std::uint32_t>(ReadCorrector(context));
    // Two's complement wrap into [0, corr_range) (a no-op for the full 32-bit range).
    if (static_cast<std::int32_t>(real) < 0) {
      real += corr_range_;
    } else if (real >= corr_range_) {
      real -= corr_range_;
    }
    return static_cast<std::int32_t>(real);
  }
  // The k of the last Decompress (LASzip's getK): the number of bits of its corrector. The point
  // decoders use it as context for the next coordinate.
  std::uint32_t k() const { return k_; }

 private:
  // Inline: three of these run per coordinate of every point. `context` < contexts is the
  // caller's invariant (every caller derives it from bounded fields), not checked here.
  std::int32_t ReadCorrector(std::uint32_t context) {
    // k <= corr_bits: the k model has corr_bits + 1 symbols.
    k_ = dec_->DecodeSymbol(&k_models_[context]);
    if (k_ == 0) return static_cast<std::int32_t>(dec_->DecodeBit(&corrector0_));
    if (k_ >= 32) return corr_min_;
    std::uint32_t c = dec_->DecodeSymbol(&corrector_models_[k_ - 1]);
    if (k_ > bits_high_) {
      // The top bits_high bits came from the model, the low k - bits_high bits are raw.
      const std::uint32_t low_bits = k_ - bits_high_;
      c = (c << low_bits) | dec_->ReadBits(low_bits);
    }
    // Index c in [0, 2^k) back to the corrector: the upper half are the positive values
    // 2^(k-1) + 1 .. 2^k, the lower half the negative ones -(2^k - 1) .. -2^(k-1).
    if (c >= (1u << (k_ - 1))) {
      c += 1;
    } else {
      c -= (1u << k_) - 1;
    }
    return static_cast<std::int32_t>(c);
  }

  ArithmeticDecoder* dec_;
  std::uint32_t contexts_;
  std::uint32_t bits_high_;
  std::uint32_t corr_bits_ = 0;   // bits of the corrector classes (k runs over 0..corr_bits)
  std::uint32_t corr_range_ = 0;  // 2^bits or `range`; 0 for the full 32-bit range
  std::int32_t corr_min_ = 0;     // the smallest corrector (k == 32 codes it)
  std::uint32_t k_ = 0;
  std::vector<SymbolModel> k_models_;          // [contexts]: corr_bits + 1 symbols each
  BitModel corrector0_;                        // c in {0, 1} (k == 0)
  std::vector<SymbolModel> corrector_models_;  // [corr_bits]: class k = index k - 1
};

}  // namespace autotour::io::laz
