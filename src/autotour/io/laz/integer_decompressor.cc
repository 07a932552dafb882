#include "autotour/io/laz/integer_decompressor.h"

#include <algorithm>
#include <limits>

#include "autotour/core/error.h"

namespace autotour::io::laz {

IntegerDecompressor::IntegerDecompressor(ArithmeticDecoder* dec, std::uint32_t bits,
                                         std::uint32_t contexts, std::uint32_t bits_high,
                                         std::uint32_t range)
    : dec_(dec), contexts_(contexts), bits_high_(bits_high) {
  AT_CHECK_MSG(dec != nullptr && contexts >= 1 && bits_high >= 1 && bits_high <= 11,
               "IntegerDecompressor: invalid parameters");
  if (range != 0) {
    // corr_bits = bits needed for range - 1 (a power-of-two range needs one bit less).
    corr_range_ = range;
    corr_bits_ = 0;
    for (std::uint32_t r = range; r != 0; r >>= 1) ++corr_bits_;
    if (corr_range_ == (1u << (corr_bits_ - 1))) --corr_bits_;
    corr_min_ = -static_cast<std::int32_t>(corr_range_ / 2);
  } else if (bits != 0 && bits < 32) {
    corr_bits_ = bits;
    corr_range_ = 1u << bits;
    corr_min_ = -static_cast<std::int32_t>(corr_range_ / 2);
  } else {
    corr_bits_ = 32;
    corr_range_ = 0;
    corr_min_ = std::numeric_limits<std::int32_t>::min();
  }
  k_models_.reserve(contexts);
  for (std::uint32_t i = 0; i < contexts; ++i) k_models_.emplace_back(corr_bits_ + 1);
  corrector_models_.reserve(corr_bits_);
  for (std::uint32_t i = 1; i <= corr_bits_; ++i) {
    corrector_models_.emplace_back(1u << std::min(i, bits_high_));
  }
}

void IntegerDecompressor::Reset() {
  for (SymbolModel& m : k_models_) m.Reset();
  corrector0_.Reset();
  for (SymbolModel& m : corrector_models_) m.Reset();
  k_ = 0;
}

}  // namespace autotour::io::laz
