#include "autotour/io/laz/pointwise_items.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"
#include "autotour/io/laz/integer_decompressor.h"

namespace autotour::io::laz {
namespace {

// Little-endian stores into a record (the mirror of LoadLE).
template <typename T>
void StoreLE(std::uint8_t* p, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    p[i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i));
  }
}

// Two's complement addition without signed overflow (the coordinates wrap as in LASzip's I32).
inline std::int32_t WrapAdd(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) + static_cast<std::uint32_t>(b));
}
inline std::int32_t WrapMul(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b));
}
// A byte plus a byte-sized correction, modulo 256 (LASzip's U8_FOLD of a sum in [0, 510]).
inline std::uint8_t Fold(std::uint32_t v) { return static_cast<std::uint8_t>(v & 0xFF); }
inline std::uint32_t ClampByte(std::int32_t v) {
  return static_cast<std::uint32_t>(std::clamp(v, 0, 255));
}

// The context of a point in the pulse from its return number r and number of returns n (3 bits
// each), as LASzip's number_return_map (16 contexts for the x/y/intensity predictors) and
// number_return_level (8 levels for z). Valid pairs (1 <= r <= n) get their own context; the
// invalid ones that real files contain are mapped to the remaining contexts.
constexpr std::uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8},  {14, 0, 1, 3, 6, 10, 10, 9},
    {13, 1, 2, 4, 7, 11, 11, 10},    {12, 3, 4, 5, 8, 12, 12, 11},
    {11, 6, 7, 8, 9, 13, 13, 12},    {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
constexpr std::uint8_t kReturnLevel[8][8] = {{0, 1, 2, 3, 4, 5, 6, 7}, {1, 0, 1, 2, 3, 4, 5, 6},
                                             {2, 1, 0, 1, 2, 3, 4, 5}, {3, 2, 1, 0, 1, 2, 3, 4},
                                             {4, 3, 2, 1, 0, 1, 2, 3}, {5, 4, 3, 2, 1, 0, 1, 2},
                                             {6, 5, 4, 3, 2, 1, 0, 1}, {7, 6, 5, 4, 3, 2, 1, 0}};

// The running median of the last five values, kept sorted with the insertion side alternating
// (LASzip's StreamingMedian5: a new value replaces the oldest half's extreme, not the oldest
// value, which makes it cheap; the exact rule matters because the encoder predicts with it).
class Median5 {
 public:
  void Reset() {
    v_.fill(0);
    high_ = true;
  }
  std::int32_t Get() const { return v_[2]; }
  void Add(std::int32_t x) {
    if (high_) {
      // Drop the largest value; insert x below it.
      if (x < v_[2]) {
        v_[4] = v_[3];
        v_[3] = v_[2];
        if (x < v_[0]) {
          v_[2] = v_[1];
          v_[1] = v_[0];
          v_[0] = x;
        } else if (x < v_[1]) {
          v_[2] = v_[1];
          v_[1] = x;
        } else {
          v_[2] = x;
        }
      } else {
        if (x < v_[3]) {
          v_[4] = v_[3];
          v_[3] = x;
        } else {
          v_[4] = x;
        }
        high_ = false;
      }
    } else {
      // Drop the smallest value; insert x above it.
      if (v_[2] < x) {
        v_[0] = v_[1];
        v_[1] = v_[2];
        if (v_[4] < x) {
          v_[2] = v_[3];
          v_[3] = v_[4];
          v_[4] = x;
        } else if (v_[3] < x) {
          v_[2] = v_[3];
          v_[3] = x;
        } else {
          v_[2] = x;
        }
      } else {
        if (v_[1] < x) {
          v_[0] = v_[1];
          v_[1] = x;
        } else {
          v_[0] = x;
        }
        high_ = true;
      }
    }
  }

 private:
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// Symbol models created on first use, one per value of a previous byte (the classification,
// user data and flag byte are each predicted from the model of the previous point's value). A
// chunk resets the ones that exist: the same state as LASzip's re-initialised models.
class LazyByteModels {
 public:
  SymbolModel* Get(std::uint8_t previous) {
    auto& m = models_[previous];
    if (!m) m = std::make_unique<SymbolModel>(256);
    return m.get();
  }
  void Reset() {
    for (auto& m : models_) {
      if (m) m->Reset();
    }
  }

 private:
  std::array<std::unique_ptr<SymbolModel>, 256> models_;
};

// Offsets of the POINT10 fields in the 20-byte record.
constexpr int kX = 0, kY = 4, kZ = 8, kIntensity = 12, kFlags = 14, kClass = 15, kScanAngle = 16,
              kUserData = 17, kPointSource = 18;
// The return number (bits 0-2) and number of returns (bits 3-5) of the flag byte.
inline int ReturnNumber(const std::uint8_t* p) { return p[kFlags] & 7; }
inline int NumberOfReturns(const std::uint8_t* p) { return (p[kFlags] >> 3) & 7; }

// POINT10 version 1 (LASzip 1.0-1.3): x and y predicted from the median of the last three
// differences, z from the last z, a change mask after the coordinates.
class Point10V1 final : public ItemDecoder {
 public:
  explicit Point10V1(ArithmeticDecoder* dec)
      : dec_(dec),
        dx_(dec, 32),
        dy_(dec, 32, 20),
        dz_(dec, 32, 20),
        intensity_(dec, 16),
        scan_angle_(dec, 8, 2),
        point_source_(dec, 16),
        changed_(64) {}

  void Init(const std::uint8_t* first) override {
    std::memcpy(last_, first, 20);
    last_x_diff_.fill(0);
    last_y_diff_.fill(0);
    next_diff_ = 0;
    dx_.Reset();
    dy_.Reset();
    dz_.Reset();
    intensity_.Reset();
    scan_angle_.Reset();
    point_source_.Reset();
    changed_.Reset();
    flags_.Reset();
    classification_.Reset();
    user_data_.Reset();
  }

  void Decode(std::uint8_t* item) override {
    const std::int32_t x_diff = dx_.Decompress(Median3(last_x_diff_));
    StoreLE(last_ + kX, WrapAdd(LoadLE<std::int32_t>(last_ + kX), x_diff));
    std::uint32_t k = dx_.k();
    const std::int32_t y_diff = dy_.Decompress(Median3(last_y_diff_), std::min(k, 19u));
    StoreLE(last_ + kY, WrapAdd(LoadLE<std::int32_t>(last_ + kY), y_diff));
    k = (k + dy_.k()) / 2;
    StoreLE(last_ + kZ, dz_.Decompress(LoadLE<std::int32_t>(last_ + kZ), std::min(k, 19u)));

    const std::uint32_t changed = dec_->DecodeSymbol(&changed_);
    if (changed != 0) {
      if (changed & 32) {
        StoreLE(last_ + kIntensity, static_cast<std::uint16_t>(intensity_.Decompress(
                                        LoadLE<std::uint16_t>(last_ + kIntensity))));
      }
      if (changed & 16) {
        last_[kFlags] = static_cast<std::uint8_t>(dec_->DecodeSymbol(flags_.Get(last_[kFlags])));
      }
      if (changed & 8) {
        last_[kClass] =
            static_cast<std::uint8_t>(dec_->DecodeSymbol(classification_.Get(last_[kClass])));
      }
      if (changed & 4) {
        last_[kScanAngle] =
            static_cast<std::uint8_t>(scan_angle_.Decompress(last_[kScanAngle], k < 3 ? 1 : 0));
      }
      if (changed & 2) {
        last_[kUserData] =
            static_cast<std::uint8_t>(dec_->DecodeSymbol(user_data_.Get(last_[kUserData])));
      }
      if (changed & 1) {
        StoreLE(last_ + kPointSource, static_cast<std::uint16_t>(point_source_.Decompress(
                                          LoadLE<std::uint16_t>(last_ + kPointSource))));
      }
    }
    last_x_diff_[next_diff_] = x_diff;
    last_y_diff_[next_diff_] = y_diff;
    next_diff_ = next_diff_ == 2 ? 0 : next_diff_ + 1;
    std::memcpy(item, last_, 20);
  }

 private:
  static std::int32_t Median3(const std::array<std::int32_t, 3>& v) {
    return std::max(std::min(v[0], v[1]), std::min(std::max(v[0], v[1]), v[2]));
  }

  ArithmeticDecoder* dec_;
  IntegerDecompressor dx_, dy_, dz_, intensity_, scan_angle_, point_source_;
  SymbolModel changed_;
  LazyByteModels flags_, classification_, user_data_;
  std::uint8_t last_[20] = {};
  std::array<std::int32_t, 3> last_x_diff_{}, last_y_diff_{};
  int next_diff_ = 0;
};

// POINT10 version 2 (LASzip 2.x): a change mask first, then the intensity predicted per return
// context, x and y from the running median of five differences per return context, z from the
// last z of the same return level; the k of dx / dy select the contexts of dy / dz.
class Point10V2 final : public ItemDecoder {
 public:
  explicit Point10V2(ArithmeticDecoder* dec)
      : dec_(dec),
        changed_(64),
        intensity_(dec, 16, 4),
        scan_angle_{SymbolModel(256), SymbolModel(256)},
        point_source_(dec, 16),
        dx_(dec, 32, 2),
        dy_(dec, 32, 22),
        dz_(dec, 32, 20) {}

  void Init(const std::uint8_t* first) override {
    for (Median5& m : x_median_) m.Reset();
    for (Median5& m : y_median_) m.Reset();
    last_intensity_.fill(0);
    last_height_.fill(0);
    changed_.Reset();
    intensity_.Reset();
    scan_angle_[0].Reset();
    scan_angle_[1].Reset();
    point_source_.Reset();
    flags_.Reset();
    classification_.Reset();
    user_data_.Reset();
    dx_.Reset();
    dy_.Reset();
    dz_.Reset();
    std::memcpy(last_, first, 20);
    // The first point's intensity is not a predictor: the per-context ones start at 0.
    last_[kIntensity] = last_[kIntensity + 1] = 0;
  }

  void Decode(std::uint8_t* item) override {
    const std::uint32_t changed = dec_->DecodeSymbol(&changed_);
    if (changed & 32) {
      last_[kFlags] = static_cast<std::uint8_t>(dec_->DecodeSymbol(flags_.Get(last_[kFlags])));
    }
    const int r = ReturnNumber(last_), n = NumberOfReturns(last_);
    const int m = kReturnMap[n][r], l = kReturnLevel[n][r];
    if (changed & 16) {
      const auto v = static_cast<std::uint16_t>(
          intensity_.Decompress(last_intensity_[m], static_cast<std::uint32_t>(std::min(m, 3))));
      last_intensity_[m] = v;
      StoreLE(last_ + kIntensity, v);
    } else {
      StoreLE(last_ + kIntensity, last_intensity_[m]);
    }
    if (changed & 8) {
      last_[kClass] =
          static_cast<std::uint8_t>(dec_->DecodeSymbol(classification_.Get(last_[kClass])));
    }
    if (changed & 4) {
      // The scan direction flag (bit 6) selects the model of the scan angle change.
      const std::uint32_t v = dec_->DecodeSymbol(&scan_angle_[(last_[kFlags] >> 6) & 1]);
      last_[kScanAngle] = Fold(v + last_[kScanAngle]);
    }
    if (changed & 2) {
      last_[kUserData] =
          static_cast<std::uint8_t>(dec_->DecodeSymbol(user_data_.Get(last_[kUserData])));
    }
    if (changed & 1) {
      StoreLE(last_ + kPointSource, static_cast<std::uint16_t>(point_source_.Decompress(
                                        LoadLE<std::uint16_t>(last_ + kPointSource))));
    }

    const std::uint32_t single = n == 1 ? 1 : 0;
    const std::int32_t x_diff = dx_.Decompress(x_median_[m].Get(), single);
    StoreLE(last_ + kX, WrapAdd(LoadLE<std::int32_t>(last_ + kX), x_diff));
    x_median_[m].Add(x_diff);
    // Contexts from the even part of k (k & ~1), capped: 22 contexts for y, 20 for z.
    std::uint32_t k = dx_.k();
    const std::int32_t y_diff =
        dy_.Decompress(y_median_[m].Get(), single + (k < 20 ? (k & ~1u) : 20));
    StoreLE(last_ + kY, WrapAdd(LoadLE<std::int32_t>(last_ + kY), y_diff));
    y_median_[m].Add(y_diff);
    k = (dx_.k() + dy_.k()) / 2;
    const std::int32_t z = dz_.Decompress(last_height_[l], single + (k < 18 ? (k & ~1u) : 18));
    StoreLE(last_ + kZ, z);
    last_height_[l] = z;
    std::memcpy(item, last_, 20);
  }

 private:
  ArithmeticDecoder* dec_;
  SymbolModel changed_;
  IntegerDecompressor intensity_;
  std::array<SymbolModel, 2> scan_angle_;
  IntegerDecompressor point_source_;
  LazyByteModels flags_, classification_, user_data_;
  IntegerDecompressor dx_, dy_, dz_;
  std::uint8_t last_[20] = {};
  std::array<Median5, 16> x_median_, y_median_;
  std::array<std::uint16_t, 16> last_intensity_{};
  std::array<std::int32_t, 8> last_height_{};
};

// GPSTIME11 version 1: the time as a 64-bit integer, coded as the last difference times a
// multiplier (symbol) plus a 32-bit correction, or as a raw 64-bit value when it jumps.
class GpsTime11V1 final : public ItemDecoder {
 public:
  explicit GpsTime11V1(ArithmeticDecoder* dec)
      : dec_(dec), multi_(kMultiMax), zero_diff_(3), ic_(dec, 32, 6) {}

  void Init(const std::uint8_t* first) override {
    last_diff_ = 0;
    extreme_counter_ = 0;
    multi_.Reset();
    zero_diff_.Reset();
    ic_.Reset();
    last_ = LoadLE<std::uint64_t>(first);
  }

  void Decode(std::uint8_t* item) override {
    if (last_diff_ == 0) {
      const std::uint32_t multi = dec_->DecodeSymbol(&zero_diff_);
      if (multi == 1) {
        // The difference fits in 32 bits.
        last_diff_ = ic_.Decompress(0, 0);
        last_ += static_cast<std::uint64_t>(static_cast<std::int64_t>(last_diff_));
      } else if (multi == 2) {
        last_ = dec_->ReadInt64();
      }
    } else {
      const std::uint32_t multi = dec_->DecodeSymbol(&multi_);
      if (multi < kMultiMax - 2) {
        std::int32_t diff;
        const auto m = static_cast<std::int32_t>(multi);
        if (multi == 1) {
          diff = ic_.Decompress(last_diff_, 1);
          last_diff_ = diff;
          extreme_counter_ = 0;
        } else if (multi == 0) {
          diff = ic_.Decompress(last_diff_ / 4, 2);
          if (++extreme_counter_ > 3) {
            last_diff_ = diff;
            extreme_counter_ = 0;
          }
        } else if (multi < 10) {
          diff = ic_.Decompress(WrapMul(m, last_diff_), 3);
        } else if (multi < 50) {
          diff = ic_.Decompress(WrapMul(m, last_diff_), 4);
        } else {
          diff = ic_.Decompress(WrapMul(m, last_diff_), 5);
          if (multi == kMultiMax - 3 && ++extreme_counter_ > 3) {
            last_diff_ = diff;
            extreme_counter_ = 0;
          }
        }
        last_ += static_cast<std::uint64_t>(static_cast<std::int64_t>(diff));
      } else if (multi < kMultiMax - 1) {
        last_ = dec_->ReadInt64();
      }
    }
    StoreLE(item, last_);
  }

 private:
  static constexpr std::uint32_t kMultiMax = 512;
  ArithmeticDecoder* dec_;
  SymbolModel multi_, zero_diff_;
  IntegerDecompressor ic_;
  std::uint64_t last_ = 0;
  std::int32_t last_diff_ = 0;
  int extreme_counter_ = 0;
};

// GPSTIME11 version 2: as version 1, but four time sequences are tracked (interleaved flight
// lines), with symbols to switch between them and to start a new one from a full value.
class GpsTime11V2 final : public ItemDecoder {
 public:
  explicit GpsTime11V2(ArithmeticDecoder* dec)
      : dec_(dec), multi_(kMultiTotal), zero_diff_(6), ic_(dec, 32, 9) {}

  void Init(const std::uint8_t* first) override {
    last_ = next_ = 0;
    diff_.fill(0);
    extreme_counter_.fill(0);
    time_.fill(0);
    time_[0] = LoadLE<std::uint64_t>(first);
    multi_.Reset();
    zero_diff_.Reset();
    ic_.Reset();
  }

  void Decode(std::uint8_t* item) override {
    // A switch to another sequence is followed by that sequence's own code. The encoder never
    // emits two switches in a row; the bound turns a corrupt stream's endless switching into a
    // garbage value instead of a hang.
    for (int switches = 0; switches < 4; ++switches) {
      if (diff_[last_] == 0) {
        const std::uint32_t multi = dec_->DecodeSymbol(&zero_diff_);
        if (multi == 1) {
          diff_[last_] = ic_.Decompress(0, 0);
          time_[last_] += static_cast<std::uint64_t>(static_cast<std::int64_t>(diff_[last_]));
          extreme_counter_[last_] = 0;
        } else if (multi == 2) {
          NewSequence();
        } else if (multi > 2) {
          last_ = (last_ + multi - 2) & 3;
          continue;
        }
      } else {
        const std::uint32_t multi = dec_->DecodeSymbol(&multi_);
        if (multi == 1) {
          time_[last_] += static_cast<std::uint64_t>(
              static_cast<std::int64_t>(ic_.Decompress(diff_[last_], 1)));
          extreme_counter_[last_] = 0;
        } else if (multi < kMultiUnchanged) {
          time_[last_] += static_cast<std::uint64_t>(static_cast<std::int64_t>(Scaled(multi)));
        } else if (multi == kMultiCodeFull) {
          NewSequence();
        } else if (multi > kMultiCodeFull) {
          last_ = (last_ + multi - kMultiCodeFull) & 3;
          continue;
        }
      }
      break;
    }
    StoreLE(item, time_[last_]);
  }

 private:
  // Multipliers 1..kMulti of the last difference, -1..kMultiMinus below it, 0 "far off".
  static constexpr std::int32_t kMulti = 500;
  static constexpr std::int32_t kMultiMinus = -10;
  static constexpr std::uint32_t kMultiUnchanged = kMulti - kMultiMinus + 1;
  static constexpr std::uint32_t kMultiCodeFull = kMulti - kMultiMinus + 2;
  static constexpr std::uint32_t kMultiTotal = kMulti - kMultiMinus + 6;

  // A difference coded relative to a multiple of the last one (multi in [0, kMultiUnchanged)).
  std::int32_t Scaled(std::uint32_t multi) {
    const std::int32_t last = diff_[last_];
    std::int32_t diff;
    if (multi == 0) {
      diff = ic_.Decompress(0, 7);
      CountExtreme(diff);
    } else if (multi < static_cast<std::uint32_t>(kMulti)) {
      const auto m = static_cast<std::int32_t>(multi);
      diff = ic_.Decompress(WrapMul(m, last), multi < 10 ? 2 : 3);
    } else if (multi == static_cast<std::uint32_t>(kMulti)) {
      diff = ic_.Decompress(WrapMul(kMulti, last), 4);
      CountExtreme(diff);
    } else {
      const std::int32_t m = kMulti - static_cast<std::int32_t>(multi);  // -1 .. kMultiMinus
      if (m > kMultiMinus) {
        diff = ic_.Decompress(WrapMul(m, last), 5);
      } else {
        diff = ic_.Decompress(WrapMul(kMultiMinus, last), 6);
        CountExtreme(diff);
      }
    }
    return diff;
  }
  // After more than three extreme differences in a row, the last one becomes the reference.
  void CountExtreme(std::int32_t diff) {
    if (++extreme_counter_[last_] > 3) {
      diff_[last_] = diff;
      extreme_counter_[last_] = 0;
    }
  }
  // A new sequence from a full value: the high 32 bits predicted from the current sequence's,
  // the low 32 raw.
  void NewSequence() {
    next_ = (next_ + 1) & 3;
    const auto high = static_cast<std::uint32_t>(
        ic_.Decompress(static_cast<std::int32_t>(time_[last_] >> 32), 8));
    time_[next_] = (std::uint64_t{high} << 32) | dec_->ReadInt();
    last_ = next_;
    diff_[last_] = 0;
    extreme_counter_[last_] = 0;
  }

  ArithmeticDecoder* dec_;
  SymbolModel multi_, zero_diff_;
  IntegerDecompressor ic_;
  std::uint32_t last_ = 0, next_ = 0;
  std::array<std::uint64_t, 4> time_{};
  std::array<std::int32_t, 4> diff_{};
  std::array<int, 4> extreme_counter_{};
};

// RGB12 version 1: a mask of which of the six colour bytes changed, each changed byte coded
// against the previous point's.
class Rgb12V1 final : public ItemDecoder {
 public:
  explicit Rgb12V1(ArithmeticDecoder* dec) : dec_(dec), used_(64), ic_(dec, 8, 6) {}

  void Init(const std::uint8_t* first) override {
    used_.Reset();
    ic_.Reset();
    std::memcpy(last_, first, 6);
  }

  void Decode(std::uint8_t* item) override {
    // Bytes in record order: R low, R high, G low, G high, B low, B high.
    const std::uint32_t used = dec_->DecodeSymbol(&used_);
    for (std::uint32_t b = 0; b < 6; ++b) {
      item[b] =
          (used & (1u << b)) ? static_cast<std::uint8_t>(ic_.Decompress(last_[b], b)) : last_[b];
    }
    std::memcpy(last_, item, 6);
  }

 private:
  ArithmeticDecoder* dec_;
  SymbolModel used_;
  IntegerDecompressor ic_;
  std::uint8_t last_[6] = {};
};

// RGB12 version 2: the red bytes coded against the previous point's, green and blue against the
// previous ones moved by red's change (colour changes are correlated); bit 6 of the mask says
// whether the point is not grey (R = G = B otherwise).
class Rgb12V2 final : public ItemDecoder {
 public:
  explicit Rgb12V2(ArithmeticDecoder* dec)
      : dec_(dec), used_(128), diff_{SymbolModel(256), SymbolModel(256), SymbolModel(256),
                                     SymbolModel(256), SymbolModel(256), SymbolModel(256)} {}

  void Init(const std::uint8_t* first) override {
    used_.Reset();
    for (SymbolModel& m : diff_) m.Reset();
    for (int c = 0; c < 3; ++c) last_[c] = LoadLE<std::uint16_t>(first + 2 * c);
  }

  void Decode(std::uint8_t* item) override {
    const std::uint32_t used = dec_->DecodeSymbol(&used_);
    std::array<std::uint32_t, 3> rgb{};  // this point's R, G, B
    // One colour byte: `prediction` corrected by model `m` when mask bit `bit` is set, else the
    // previous point's byte `last`.
    auto channel_byte = [&](std::uint32_t bit, int m, std::uint32_t prediction,
                            std::uint32_t last) -> std::uint32_t {
      if (used & (1u << bit)) return Fold(dec_->DecodeSymbol(&diff_[m]) + prediction);
      return last;
    };
    const std::uint32_t r_lo = last_[0] & 0xFF, r_hi = last_[0] >> 8;
    // Separate statements: the models must be read in the encoder's order.
    const std::uint32_t lo_r = channel_byte(0, 0, r_lo, r_lo);
    const std::uint32_t hi_r = channel_byte(1, 1, r_hi, r_hi);
    rgb[0] = lo_r | (hi_r << 8);
    if (used & (1u << 6)) {
      const std::uint32_t g_lo = last_[1] & 0xFF, g_hi = last_[1] >> 8;
      const std::uint32_t b_lo = last_[2] & 0xFF, b_hi = last_[2] >> 8;
      // Low bytes: green follows red's change, blue the mean change of red and green.
      std::int32_t diff =
          static_cast<std::int32_t>(rgb[0] & 0xFF) - static_cast<std::int32_t>(r_lo);
      std::uint32_t lo_g =
          channel_byte(2, 2, ClampByte(diff + static_cast<std::int32_t>(g_lo)), g_lo);
      std::uint32_t lo_b = b_lo;
      if (used & (1u << 4)) {
        const std::int32_t d =
            (diff + (static_cast<std::int32_t>(lo_g) - static_cast<std::int32_t>(g_lo))) / 2;
        lo_b = channel_byte(4, 4, ClampByte(d + static_cast<std::int32_t>(b_lo)), b_lo);
      }
      // High bytes, the same way.
      diff = static_cast<std::int32_t>(rgb[0] >> 8) - static_cast<std::int32_t>(r_hi);
      std::uint32_t hi_g =
          channel_byte(3, 3, ClampByte(diff + static_cast<std::int32_t>(g_hi)), g_hi);
      std::uint32_t hi_b = b_hi;
      if (used & (1u << 5)) {
        const std::int32_t d =
            (diff + (static_cast<std::int32_t>(hi_g) - static_cast<std::int32_t>(g_hi))) / 2;
        hi_b = channel_byte(5, 5, ClampByte(d + static_cast<std::int32_t>(b_hi)), b_hi);
      }
      rgb[1] = lo_g | (hi_g << 8);
      rgb[2] = lo_b | (hi_b << 8);
    } else {
      rgb[1] = rgb[2] = rgb[0];
    }
    for (int c = 0; c < 3; ++c) {
      last_[c] = static_cast<std::uint16_t>(rgb[c]);
      StoreLE(item + 2 * c, last_[c]);
    }
  }

 private:
  ArithmeticDecoder* dec_;
  SymbolModel used_;
  std::array<SymbolModel, 6> diff_;
  std::array<std::uint16_t, 3> last_{};
};

// BYTE version 1: each extra byte coded against the previous point's with an 8-bit integer
// compressor, one context per byte.
class ByteV1 final : public ItemDecoder {
 public:
  ByteV1(ArithmeticDecoder* dec, std::uint32_t n) : ic_(dec, 8, n), last_(n) {}
  void Init(const std::uint8_t* first) override {
    ic_.Reset();
    std::memcpy(last_.data(), first, last_.size());
  }
  void Decode(std::uint8_t* item) override {
    for (std::uint32_t i = 0; i < last_.size(); ++i) {
      item[i] = static_cast<std::uint8_t>(ic_.Decompress(last_[i], i));
    }
    std::memcpy(last_.data(), item, last_.size());
  }

 private:
  IntegerDecompressor ic_;
  std::vector<std::uint8_t> last_;
};

// BYTE version 2: each extra byte's change modulo 256, one model per byte.
class ByteV2 final : public ItemDecoder {
 public:
  ByteV2(ArithmeticDecoder* dec, std::uint32_t n)
      : dec_(dec), models_(n, SymbolModel(256)), last_(n) {}
  void Init(const std::uint8_t* first) override {
    for (SymbolModel& m : models_) m.Reset();
    std::memcpy(last_.data(), first, last_.size());
  }
  void Decode(std::uint8_t* item) override {
    for (std::size_t i = 0; i < last_.size(); ++i) {
      item[i] = Fold(last_[i] + dec_->DecodeSymbol(&models_[i]));
    }
    std::memcpy(last_.data(), item, last_.size());
  }

 private:
  ArithmeticDecoder* dec_;
  std::vector<SymbolModel> models_;
  std::vector<std::uint8_t> last_;
};

}  // namespace

std::unique_ptr<ItemDecoder> MakePointwiseItemDecoder(const LaszipItem& item,
                                                      ArithmeticDecoder* dec) {
  const bool v1 = item.version == 1;
  AT_CHECK_MSG(item.version == 1 || item.version == 2, "pointwise items are versions 1 and 2");
  switch (item.type) {
    case ItemType::kPoint10:
      if (v1) return std::make_unique<Point10V1>(dec);
      return std::make_unique<Point10V2>(dec);
    case ItemType::kGpsTime11:
      if (v1) return std::make_unique<GpsTime11V1>(dec);
      return std::make_unique<GpsTime11V2>(dec);
    case ItemType::kRgb12:
      if (v1) return std::make_unique<Rgb12V1>(dec);
      return std::make_unique<Rgb12V2>(dec);
    case ItemType::kByte:
      if (v1) return std::make_unique<ByteV1>(dec, item.size);
      return std::make_unique<ByteV2>(dec, item.size);
    default: break;
  }
  AT_CHECK_MSG(false, "not a pointwise item (CheckItems lets none through)");
  return nullptr;
}

}  // namespace autotour::io::laz
