#pragma once

// The entropy decoder of LASzip: an adaptive range ("arithmetic") decoder after A. Said, "Fast
// arithmetic coding" (FastAC, 2003), in the variant LASzip uses (M. Isenburg, "LASzip: lossless
// compression of LiDAR data", PE&RS 79(2), 2013, section "Arithmetic coding"). The decoder keeps
// a 32-bit interval [0, length) and the 32-bit `value` read from the stream inside it; a symbol
// of probability p narrows length to ~p * length, and whenever length falls below 2^24 one more
// byte is shifted in (renormalisation). Models adapt: they count the decoded symbols and rebuild
// their cumulative distribution every `update_cycle` symbols, the cycle growing by 5/4 up to a
// cap, exactly as the encoder does, so both sides stay in step.
//
// Robustness: the decoder only reads inside its span. Past the end it shifts in zero bytes and
// counts them (overrun()), so a truncated or lying chunk decodes to garbage values but never reads
// outside memory; callers check overrun() after a chunk and report it. Every symbol index the
// decoder returns is < the model's symbol count, whatever the bytes.
//
// The hot paths (DecodeBit, DecodeSymbol, the byte fetch) are inline here: the point decoders
// call them a few dozen times per point.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace autotour::io::laz {

// Renormalise when the interval is shorter than this (2^24): then its top byte is settled.
inline constexpr std::uint32_t kMinLength = 0x01000000u;
// The initial interval length (2^32 - 1).
inline constexpr std::uint32_t kMaxLength = 0xFFFFFFFFu;
// Bit models hold probabilities in 13 bits; their counts are halved above 2^13.
inline constexpr std::uint32_t kBitLengthShift = 13;
inline constexpr std::uint32_t kBitMaxCount = 1u << kBitLengthShift;
// Symbol models hold cumulative probabilities in 15 bits; counts are halved above 2^15.
inline constexpr std::uint32_t kSymbolLengthShift = 15;
inline constexpr std::uint32_t kSymbolMaxCount = 1u << kSymbolLengthShift;

// Adaptive model of one binary symbol (LASzip's ArithmeticBitModel). Cheap to create: a chunk
// starts with fresh models.
class BitModel {
 public:
  BitModel() { Reset(); }
  // Back to the initial state (p0 = 1/2): what a new chunk needs.
  void Reset() {
    bit_0_count_ = 1;
    bit_count_ = 2;
    bit_0_prob_ = 1u << (kBitLengthShift - 1);
    update_cycle_ = bits_until_update_ = 4;
  }
  // Probability of a 0, in units of 2^-13; always in [1, 2^13 - 1].
  std::uint32_t prob0() const { return bit_0_prob_; }
  // Counts one coded bit (encoder and decoder alike) and adapts every update cycle.
  void Record(std::uint32_t bit) {
    if (bit == 0) ++bit_0_count_;
    if (--bits_until_update_ == 0) Update();
  }

 private:
  void Update();

  std::uint32_t bit_0_count_, bit_count_, bit_0_prob_, update_cycle_, bits_until_update_;
};

// Adaptive model of `symbols` symbols (LASzip's ArithmeticModel, decoder side: it also keeps the
// look-up table that makes decoding of large alphabets a table look-up plus a short bisection).
// 2 <= symbols <= 2048 (LASzip's limit); other counts are a bug of the caller (InternalError).
class SymbolModel {
 public:
  explicit SymbolModel(std::uint32_t symbols);
  // Back to the uniform initial distribution without reallocating.
  void Reset();

  std::uint32_t symbols() const { return symbols_; }
  std::uint32_t last_symbol() const { return symbols_ - 1; }
  // Cumulative probability of the symbols below `s`, in units of 2^-15 (s < symbols).
  std::uint32_t distribution(std::uint32_t s) const { return distribution_[s]; }
  // Counts one coded symbol and adapts every update cycle.
  void Record(std::uint32_t s) {
    ++symbol_count_[s];
    if (--symbols_until_update_ == 0) Update();
  }

 private:
  friend class ArithmeticDecoder;
  void Update();

  std::uint32_t symbols_;
  std::uint32_t table_size_ = 0;   // entries of the decoder table (0: small alphabet, no table)
  std::uint32_t table_shift_ = 0;  // distribution >> table_shift_ indexes the table
  std::uint32_t total_count_ = 0, update_cycle_ = 0, symbols_until_update_ = 0;
  std::vector<std::uint32_t> distribution_;  // [symbols]
  std::vector<std::uint32_t> symbol_count_;  // [symbols]
  std::vector<std::uint32_t> table_;         // [table_size + 2]: first symbol per table slot
};

// The range decoder of LASzip (Said's FastAC). Reads only inside `bytes`; reading past the end
// yields zero bytes and counts them (overrun()), never touches memory outside the span.
class ArithmeticDecoder {
 public:
  ArithmeticDecoder() = default;
  explicit ArithmeticDecoder(std::span<const std::uint8_t> bytes) { Init(bytes); }
  // Starts decoding `bytes`: reads the 4-byte initial value (big-endian, as the encoder emits it).
  void Init(std::span<const std::uint8_t> bytes);

  std::uint32_t DecodeBit(BitModel* m) {
    const std::uint32_t x = m->prob0() * (length_ >> kBitLengthShift);
    const std::uint32_t sym = value_ >= x ? 1u : 0u;
    if (sym == 0) {
      length_ = x;
    } else {
      value_ -= x;
      length_ -= x;
    }
    if (length_ < kMinLength) Renormalize();
    m->Record(sym);
    return sym;
  }

  std::uint32_t DecodeSymbol(SymbolModel* m) {
    std::uint32_t sym, x, y = length_;
    if (!m->table_.empty()) {
      // Table look-up for the first guess, then bisection between two table entries.
      length_ >>= kSymbolLengthShift;
      const std::uint32_t dv = value_ / length_;
      // value < length keeps t <= table_size; the min() guards the table if that ever failed.
      const std::uint32_t t = std::min(dv >> m->table_shift_, m->table_size_);
      sym = m->table_[t];
      std::uint32_t n = m->table_[t + 1] + 1;
      while (n > sym + 1) {
        const std::uint32_t k = (sym + n) >> 1;
        if (m->distribution_[k] > dv) {
          n = k;
        } else {
          sym = k;
        }
      }
      x = m->distribution_[sym] * length_;
      if (sym != m->last_symbol()) y = m->distribution_[sym + 1] * length_;
    } else {
      // Small alphabet: bisection on the products length * distribution.
      x = sym = 0;
      length_ >>= kSymbolLengthShift;
      std::uint32_t n = m->symbols_;
      std::uint32_t k = n >> 1;
      do {
        const std::uint32_t z = length_ * m->distribution_[k];
        if (z > value_) {
          n = k;
          y = z;
        } else {
          sym = k;
          x = z;
        }
      } while ((k = (sym + n) >> 1) != sym);
    }
    value_ -= x;
    length_ = y - x;
    if (length_ < kMinLength) Renormalize();
    m->Record(sym);
    return sym;
  }

  // Raw (equiprobable) bits, bytes and words, as the encoder's writeBits/Byte/Short/Int.
  std::uint32_t ReadBit() { return ReadRaw(1); }
  std::uint32_t ReadBits(std::uint32_t bits);  // 1 <= bits <= 32
  std::uint8_t ReadByte() { return static_cast<std::uint8_t>(ReadRaw(8)); }
  std::uint16_t ReadShort() { return static_cast<std::uint16_t>(ReadRaw(16)); }
  std::uint32_t ReadInt() {
    const std::uint32_t lower = ReadShort();
    const std::uint32_t upper = ReadShort();
    return (upper << 16) | lower;
  }
  std::uint64_t ReadInt64() {
    const std::uint64_t lower = ReadInt();
    const std::uint64_t upper = ReadInt();
    return (upper << 32) | lower;
  }

  // Bytes the decoder wanted beyond the end of the span (0 for a well-formed stream).
  std::size_t overrun() const { return overrun_; }
  // Bytes consumed from the span so far. After the last symbol of a LASzip stream this is the
  // stream's exact length: the encoder pads its output so the decoder's reads end in step.
  std::size_t position() const { return pos_; }

 private:
  std::uint32_t NextByte() {
    if (pos_ < bytes_.size()) return bytes_[pos_++];
    ++overrun_;
    return 0;
  }
  void Renormalize() {
    do {
      value_ = (value_ << 8) | NextByte();
    } while ((length_ <<= 8) < kMinLength);
  }
  // `bits` <= 19 equiprobable bits (more would leave length_ too short to divide).
  std::uint32_t ReadRaw(std::uint32_t bits) {
    length_ >>= bits;
    // value < length makes sym < 2^bits; the mask keeps that promise on corrupt input too.
    const std::uint32_t sym = (value_ / length_) & ((1u << bits) - 1);
    value_ -= length_ * sym;
    if (length_ < kMinLength) Renormalize();
    return sym;
  }

  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
  std::size_t overrun_ = 0;
  std::uint32_t value_ = 0;
  std::uint32_t length_ = kMaxLength;
};

}  // namespace autotour::io::laz
