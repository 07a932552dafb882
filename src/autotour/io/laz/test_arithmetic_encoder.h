#pragma once

// Test-only: the encoder side of LASzip's arithmetic coder and integer compressor, written from
// the same description as the decoder (arithmetic_decoder.h), to produce streams the decoder
// tests can check symbol by symbol. autotour never writes LAZ; this is not part of the library.

#include <cstdint>
#include <cstdlib>
#include <vector>

#include "autotour/io/laz/arithmetic_decoder.h"

namespace autotour::io::laz::testing {

class ArithmeticEncoder {
 public:
  void EncodeBit(BitModel* m, std::uint32_t bit) {
    const std::uint32_t x = m->prob0() * (length_ >> kBitLengthShift);
    if (bit == 0) {
      length_ = x;
    } else {
      Add(x);
      length_ -= x;
    }
    if (length_ < kMinLength) Renormalize();
    m->Record(bit);
  }
  void EncodeSymbol(SymbolModel* m, std::uint32_t sym) {
    const std::uint32_t unit = length_ >> kSymbolLengthShift;
    const std::uint32_t x = m->distribution(sym) * unit;
    Add(x);
    if (sym == m->last_symbol()) {
      length_ -= x;  // the last symbol takes the rest of the interval, as in the decoder
    } else {
      length_ = m->distribution(sym + 1) * unit - x;
    }
    if (length_ < kMinLength) Renormalize();
    m->Record(sym);
  }
  void WriteBits(std::uint32_t bits, std::uint32_t sym) {
    if (bits > 19) {
      WriteRaw(16, sym & 0xFFFF);
      sym >>= 16;
      bits -= 16;
    }
    WriteRaw(bits, sym);
  }
  void WriteByte(std::uint8_t b) { WriteRaw(8, b); }
  void WriteShort(std::uint16_t s) { WriteRaw(16, s); }
  void WriteInt(std::uint32_t v) {
    WriteShort(static_cast<std::uint16_t>(v & 0xFFFF));
    WriteShort(static_cast<std::uint16_t>(v >> 16));
  }
  void WriteInt64(std::uint64_t v) {
    WriteInt(static_cast<std::uint32_t>(v));
    WriteInt(static_cast<std::uint32_t>(v >> 32));
  }
  // Flushes the interval and pads with zero bytes so that the decoder's reads end exactly at the
  // end of the stream.
  std::vector<std::uint8_t> Done() {
    bool another_byte = true;
    if (length_ > 2 * kMinLength) {
      Add(kMinLength);
      length_ = kMinLength >> 1;
    } else {
      Add(kMinLength >> 1);
      length_ = kMinLength >> 9;
      another_byte = false;
    }
    Renormalize();
    out_.push_back(0);
    out_.push_back(0);
    if (another_byte) out_.push_back(0);
    return out_;
  }

 private:
  void WriteRaw(std::uint32_t bits, std::uint32_t sym) {
    length_ >>= bits;
    Add(sym * length_);
    if (length_ < kMinLength) Renormalize();
  }
  // base += x with the carry propagated into the bytes already written.
  void Add(std::uint32_t x) {
    const std::uint32_t old = base_;
    base_ += x;
    if (base_ < old) {
      std::size_t i = out_.size();
      while (i > 0 && out_[i - 1] == 0xFF) out_[--i] = 0;
      if (i > 0) ++out_[i - 1];
    }
  }
  void Renormalize() {
    do {
      out_.push_back(static_cast<std::uint8_t>(base_ >> 24));
      base_ <<= 8;
    } while ((length_ <<= 8) < kMinLength);
  }

  std::vector<std::uint8_t> out_;
  std::uint32_t base_ = 0;
  std::uint32_t length_ = kMaxLength;
};

// The encoder of IntegerDecompressor (same parameters, same models).
class IntegerCompressor {
 public:
  IntegerCompressor(ArithmeticEncoder* enc, std::uint32_t bits = 16, std::uint32_t contexts = 1,
                    std::uint32_t bits_high = 8)
      : enc_(enc), bits_high_(bits_high) {
    if (bits != 0 && bits < 32) {
      corr_bits_ = bits;
      corr_range_ = std::int64_t{1} << bits;
      corr_min_ = -(corr_range_ / 2);
      corr_max_ = corr_min_ + corr_range_ - 1;
    }
    for (std::uint32_t i = 0; i < contexts; ++i) k_models_.emplace_back(corr_bits_ + 1);
    for (std::uint32_t i = 1; i <= corr_bits_; ++i) {
      corrector_models_.emplace_back(1u << (i < bits_high ? i : bits_high));
    }
  }
  void Compress(std::int32_t prediction, std::int32_t real, std::uint32_t context = 0) {
    std::int64_t c = std::int64_t{real} - prediction;
    if (corr_bits_ == 32) {
      // Wrap into int32 as the decoder's 32-bit addition does.
      c = static_cast<std::int32_t>(static_cast<std::uint32_t>(c));
    } else if (c < corr_min_) {
      c += corr_range_;
    } else if (c > corr_max_) {
      c -= corr_range_;
    }
    const std::uint64_t c1 =
        c <= 0 ? static_cast<std::uint64_t>(-c) : static_cast<std::uint64_t>(c - 1);
    std::uint32_t k = 0;
    for (std::uint64_t v = c1; v != 0; v >>= 1) ++k;
    enc_->EncodeSymbol(&k_models_[context], k);
    if (k == 0) {
      enc_->EncodeBit(&corrector0_, static_cast<std::uint32_t>(c));
      return;
    }
    if (k >= 32) return;  // c == INT32_MIN: k alone says it
    std::uint32_t index =
        static_cast<std::uint32_t>(c < 0 ? c + (std::int64_t{1} << k) - 1 : c - 1);
    if (k <= bits_high_) {
      enc_->EncodeSymbol(&corrector_models_[k - 1], index);
    } else {
      const std::uint32_t low_bits = k - bits_high_;
      enc_->EncodeSymbol(&corrector_models_[k - 1], index >> low_bits);
      enc_->WriteBits(low_bits, index & ((1u << low_bits) - 1));
    }
  }

 private:
  ArithmeticEncoder* enc_;
  std::uint32_t bits_high_;
  std::uint32_t corr_bits_ = 32;
  std::int64_t corr_range_ = 0, corr_min_ = 0, corr_max_ = 0;
  std::vector<SymbolModel> k_models_;
  BitModel corrector0_;
  std::vector<SymbolModel> corrector_models_;
};

}  // namespace autotour::io::laz::testing
