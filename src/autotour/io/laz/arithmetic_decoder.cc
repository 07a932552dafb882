#include "autotour/io/laz/arithmetic_decoder.h"

#include "autotour/core/error.h"

namespace autotour::io::laz {

void BitModel::Update() {
  // Halve the counts when they grow past 2^13 so the model keeps adapting (FastAC's aging); a
  // 0-count equal to the total would give p0 = 1, so the total is bumped then.
  if ((bit_count_ += update_cycle_) > kBitMaxCount) {
    bit_count_ = (bit_count_ + 1) >> 1;
    bit_0_count_ = (bit_0_count_ + 1) >> 1;
    if (bit_0_count_ == bit_count_) ++bit_count_;
  }
  // p0 = bit_0_count / bit_count in 13-bit fixed point, via a 31-bit reciprocal.
  const std::uint32_t scale = 0x80000000u / bit_count_;
  bit_0_prob_ = (bit_0_count_ * scale) >> (31 - kBitLengthShift);
  update_cycle_ = std::min<std::uint32_t>((5 * update_cycle_) >> 2, 64);
  bits_until_update_ = update_cycle_;
}

SymbolModel::SymbolModel(std::uint32_t symbols) : symbols_(symbols) {
  AT_CHECK_MSG(symbols >= 2 && symbols <= 2048, "SymbolModel needs 2..2048 symbols");
  if (symbols > 16) {
    // Decoder table of 2^table_bits slots, about one slot per 4 symbols (at least 8).
    std::uint32_t table_bits = 3;
    while (symbols > (1u << (table_bits + 2))) ++table_bits;
    table_size_ = 1u << table_bits;
    table_shift_ = kSymbolLengthShift - table_bits;
    table_.resize(table_size_ + 2);
  }
  distribution_.resize(symbols);
  symbol_count_.resize(symbols);
  Reset();
}

void SymbolModel::Reset() {
  total_count_ = 0;
  update_cycle_ = symbols_;
  std::fill(symbol_count_.begin(), symbol_count_.end(), 1u);
  Update();
  symbols_until_update_ = update_cycle_ = (symbols_ + 6) >> 1;
}

void SymbolModel::Update() {
  if ((total_count_ += update_cycle_) > kSymbolMaxCount) {
    total_count_ = 0;
    for (std::uint32_t& c : symbol_count_) {
      c = (c + 1) >> 1;
      total_count_ += c;
    }
  }
  // Cumulative distribution in 15-bit fixed point. Every count is >= 1 and the total <= 2^15, so
  // consecutive entries differ by >= 1: no symbol gets an empty interval.
  const std::uint32_t scale = 0x80000000u / total_count_;
  std::uint32_t sum = 0;
  if (table_size_ == 0) {
    for (std::uint32_t k = 0; k < symbols_; ++k) {
      distribution_[k] = (scale * sum) >> (31 - kSymbolLengthShift);
      sum += symbol_count_[k];
    }
  } else {
    // table_[t] = the last symbol whose cumulative probability is below slot t's start.
    std::uint32_t s = 0;
    for (std::uint32_t k = 0; k < symbols_; ++k) {
      distribution_[k] = (scale * sum) >> (31 - kSymbolLengthShift);
      sum += symbol_count_[k];
      const std::uint32_t w = distribution_[k] >> table_shift_;
      while (s < w) table_[++s] = k - 1;
    }
    table_[0] = 0;
    while (s <= table_size_) table_[++s] = symbols_ - 1;
  }
  update_cycle_ = std::min((5 * update_cycle_) >> 2, (symbols_ + 6) << 3);
  symbols_until_update_ = update_cycle_;
}

void ArithmeticDecoder::Init(std::span<const std::uint8_t> bytes) {
  bytes_ = bytes;
  pos_ = 0;
  overrun_ = 0;
  length_ = kMaxLength;
  value_ = 0;
  for (int i = 0; i < 4; ++i) value_ = (value_ << 8) | NextByte();
}

std::uint32_t ArithmeticDecoder::ReadBits(std::uint32_t bits) {
  AT_CHECK_MSG(bits >= 1 && bits <= 32, "ReadBits takes 1..32 bits");
  if (bits > 19) {
    // Too many for one division: the low 16 bits first, then the rest (the encoder's order).
    const std::uint32_t low = ReadShort();
    return (ReadBits(bits - 16) << 16) | low;
  }
  return ReadRaw(bits);
}

}  // namespace autotour::io::laz
