// Layered chunk decoder (LASzip compressor 3, items version 3 and 4), written from the LASzip
// sources' behaviour (src/lasreadpoint.cpp for the chunk framing, src/lasreaditemcompressed_v3.cpp
// and _v4.cpp for the items) and M. Isenburg, "LASzip: lossless compression of LiDAR data",
// PE&RS 79(2), 2013. The layout is in layered_chunk.h and docs/formats.md.
//
// Every item keeps its state per scanner channel ("context", 0-3): the point's own scanner
// channel selects it, and a channel seen for the first time in a chunk starts from the previous
// point's values. Each point is decoded from the state of its channel and then becomes that
// channel's state.
//
// Robustness: every size is checked against the chunk's bytes before a layer is touched; the
// arithmetic decoder never reads outside its layer (past the end it reads zeros and counts them),
// so a lying or truncated chunk decodes to garbage values but is caught by the overrun check
// (every kOverrunCheckPoints points and at the end) and reported as one InputError. Every model
// index below comes from a decoded symbol bounded by its model's size, or from a 4-bit or 8-bit
// field, so no input can index outside an array.

#include "autotour/io/laz/layered_chunk.h"

#include <fmt/format.h>

#include <array>
#include <bit>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"
#include "autotour/io/laz/arithmetic_decoder.h"
#include "autotour/io/laz/integer_decompressor.h"

namespace autotour::io::laz {
namespace {

// Scanner channels: 2 bits of the LAS 1.4 record, one context each.
constexpr std::uint32_t kChannels = 4;
// Byte sizes of the items in a record (LAS 1.4 spec, tables 15-17 and the wave packet fields).
constexpr std::size_t kPoint14Size = 30;
constexpr std::size_t kRgbSize = 6;
constexpr std::size_t kRgbNirSize = 8;
constexpr std::size_t kWavePacketSize = 29;
// Layers of the POINT14 item, in chunk order.
constexpr std::size_t kPoint14Layers = 9;
// How often (in points) the decoders are checked for reads past their layer: a garbage chunk
// that declares millions of points stops soon after its bytes run out instead of decoding zeros
// to the end. A check is a dozen comparisons, nothing next to 256 points.
constexpr std::uint32_t kOverrunCheckPoints = 256;
// A GPS time code may first switch to another of the four time sequences, then code the time in
// it. The encoder switches at most once per point; more hops in a row mean a corrupt layer (and
// bounding them keeps a garbage layer from looping).
constexpr int kMaxGpsSequenceHops = 4;

// GPS time coding constants (LASzip's LASZIP_GPSTIME_MULTI*): the multiplier symbols code the
// time difference as a multiple of the last one, from kGpsMultiMinus to kGpsMulti; code
// kGpsCodeFull starts a new sequence with a full 64-bit time; codes above it switch sequence.
constexpr std::int32_t kGpsMulti = 500;
constexpr std::int32_t kGpsMultiMinus = -10;
constexpr std::uint32_t kGpsCodeFull = kGpsMulti - kGpsMultiMinus + 1;      // 511
constexpr std::uint32_t kGpsMultiSymbols = kGpsMulti - kGpsMultiMinus + 5;  // 515

template <typename T>
void StoreLE(std::uint8_t* p, T v) {
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    auto* b = reinterpret_cast<std::uint8_t*>(&v);
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  std::memcpy(p, &v, sizeof(T));
}

// Modular int32 arithmetic (the encoder's I32 wrap-around), without signed overflow.
std::int32_t AddWrap(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) + static_cast<std::uint32_t>(b));
}
std::int32_t MulWrap(std::int32_t a, std::int32_t b) {
  return static_cast<std::int32_t>(static_cast<std::int64_t>(a) * b);
}

// Median of the last five values, as the encoder keeps it (LASzip's StreamingMedian5): a sorted
// window of five where each new value replaces the largest ("high" mode) or the smallest one;
// the mode flips when a value lands on the other side of the middle. It is not the exact median
// of the last five values, but decoder and encoder must agree, so this is the reference.
class StreamingMedian5 {
 public:
  std::int32_t Get() const { return v_[2]; }
  void Add(std::int32_t x) {
    if (high_) {
      int i = 4;  // drop v_[4], insert x in order
      while (i > 0 && x < v_[i - 1]) {
        v_[i] = v_[i - 1];
        --i;
      }
      v_[i] = x;
      high_ = i <= 2;
    } else {
      int i = 0;  // drop v_[0], insert x in order
      while (i < 4 && v_[i + 1] < x) {
        v_[i] = v_[i + 1];
        ++i;
      }
      v_[i] = x;
      high_ = i <= 1;
    }
  }

 private:
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// Context of the X and Y differences: the return "map" of (number of returns n, return number
// r), 6 classes; invalid combinations (r > n, zeros) get classes of their own so that files that
// misuse the fields still compress (LASzip's number_return_map_6ctx).
constexpr std::uint8_t kReturnMap6[16][16] = {
    {0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5},
    {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
    {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3},
    {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5},
};

// Context of Z: the "level" of the return, |n - r| capped at 7 (LASzip's
// number_return_level_8ctx is exactly this table).
std::uint32_t ReturnLevel(std::uint32_t n, std::uint32_t r) {
  const std::uint32_t d = n > r ? n - r : r - n;
  return d < 7 ? d : 7;
}

// The fields of a LAS 1.4 core record (PDRF 6, 30 bytes), unpacked.
struct Point14 {
  std::int32_t x = 0, y = 0, z = 0;
  std::uint16_t intensity = 0;
  std::uint32_t return_number = 0;         // 4 bits
  std::uint32_t number_of_returns = 0;     // 4 bits
  std::uint32_t classification_flags = 0;  // 4 bits
  std::uint32_t scanner_channel = 0;       // 2 bits
  std::uint32_t scan_direction = 0;        // 1 bit
  std::uint32_t edge_of_flight_line = 0;   // 1 bit
  std::uint32_t classification = 0;
  std::uint32_t user_data = 0;
  std::int16_t scan_angle = 0;
  std::uint16_t point_source = 0;
  std::uint64_t gps_time = 0;  // the double's bits: the coder works on them as integers
  // Whether this point's GPS time differed from its predecessor's (a context for the next point).
  bool gps_time_changed = false;
};

// LAS 1.4 spec, table 15: byte 14 = return number (bits 0-3) | number of returns (4-7); byte 15 =
// classification flags (0-3) | scanner channel (4-5) | scan direction (6) | edge of flight line
// (7).
Point14 ParsePoint14(const std::uint8_t* p) {
  Point14 q;
  q.x = LoadLE<std::int32_t>(p);
  q.y = LoadLE<std::int32_t>(p + 4);
  q.z = LoadLE<std::int32_t>(p + 8);
  q.intensity = LoadLE<std::uint16_t>(p + 12);
  q.return_number = p[14] & 0x0F;
  q.number_of_returns = p[14] >> 4;
  q.classification_flags = p[15] & 0x0F;
  q.scanner_channel = (p[15] >> 4) & 0x03;
  q.scan_direction = (p[15] >> 6) & 0x01;
  q.edge_of_flight_line = p[15] >> 7;
  q.classification = p[16];
  q.user_data = p[17];
  q.scan_angle = LoadLE<std::int16_t>(p + 18);
  q.point_source = LoadLE<std::uint16_t>(p + 20);
  q.gps_time = LoadLE<std::uint64_t>(p + 22);
  return q;
}

void WritePoint14(const Point14& q, std::uint8_t* p) {
  StoreLE(p, q.x);
  StoreLE(p + 4, q.y);
  StoreLE(p + 8, q.z);
  StoreLE(p + 12, q.intensity);
  p[14] = static_cast<std::uint8_t>(q.return_number | (q.number_of_returns << 4));
  p[15] = static_cast<std::uint8_t>(q.classification_flags | (q.scanner_channel << 4) |
                                    (q.scan_direction << 6) | (q.edge_of_flight_line << 7));
  p[16] = static_cast<std::uint8_t>(q.classification);
  p[17] = static_cast<std::uint8_t>(q.user_data);
  StoreLE(p + 18, q.scan_angle);
  StoreLE(p + 20, q.point_source);
  StoreLE(p + 22, q.gps_time);
}

// One arithmetic-coded layer of the chunk.
struct Layer {
  std::span<const std::uint8_t> bytes;
  ArithmeticDecoder dec;
  bool active = false;  // selected and not empty: decoded
  std::string name;     // for error messages
};

// A symbol model created on first use (most of the 64 classification, flag and user-data
// contexts never occur in a chunk, and a 256-symbol model is not free to build).
class LazyModel {
 public:
  SymbolModel* Get(std::uint32_t symbols) {
    if (!model_) model_ = std::make_unique<SymbolModel>(symbols);
    return model_.get();
  }

 private:
  std::unique_ptr<SymbolModel> model_;
};

// ---- POINT14 --------------------------------------------------------------------------------

// State of the GPS time layer of one channel: four time sequences (interleaved flight lines or
// scanners), each with its last time and last difference.
struct GpsTimeState {
  explicit GpsTimeState(ArithmeticDecoder* dec, std::uint64_t first_time)
      : multi(kGpsMultiSymbols), zero_diff(5), ic(dec, 32, 9) {
    time[0] = first_time;
  }
  SymbolModel multi;      // multiplier code after a non-zero difference
  SymbolModel zero_diff;  // code after a zero difference
  IntegerDecompressor ic;
  std::uint32_t last = 0, next = 0;
  std::array<std::uint64_t, 4> time{};
  std::array<std::int32_t, 4> diff{};
  std::array<std::int32_t, 4> extreme_count{};
};

// Models and predictions of one scanner channel (LASzip's LAScontextPOINT14).
struct Point14Channel {
  Point14Channel(Layer* layers, const Point14& from)
      : last(from),
        scanner_channel(3),
        return_number_gps_same(13),
        ic_dx(&layers[0].dec, 32, 2),
        ic_dy(&layers[0].dec, 32, 22) {
    last.gps_time_changed = false;
    changed_values.reserve(8);
    for (int i = 0; i < 8; ++i) changed_values.emplace_back(128);
    last_z.fill(from.z);
    last_intensity.fill(from.intensity);
    if (layers[1].active) ic_z.emplace(&layers[1].dec, 32, 20);
    if (layers[4].active) ic_intensity.emplace(&layers[4].dec, 16, 4);
    if (layers[5].active) ic_scan_angle.emplace(&layers[5].dec, 16, 2);
    if (layers[7].active) ic_point_source.emplace(&layers[7].dec, 16, 1);
    if (layers[8].active) gps.emplace(&layers[8].dec, from.gps_time);
  }

  Point14 last;  // the channel's previous point
  // Channel/returns/XY layer.
  std::vector<SymbolModel> changed_values;  // [8]: by the previous point's return context
  SymbolModel scanner_channel;
  std::array<LazyModel, 16> number_of_returns;  // by the previous number of returns
  std::array<LazyModel, 16> return_number;      // by the previous return number
  SymbolModel return_number_gps_same;
  IntegerDecompressor ic_dx, ic_dy;
  std::array<StreamingMedian5, 12> last_dx, last_dy;  // by return map * 2 + GPS-time change
  // Other layers.
  std::optional<IntegerDecompressor> ic_z;
  std::array<std::int32_t, 8> last_z{};  // by return level
  std::array<LazyModel, 64> classification, flags, user_data;
  std::optional<IntegerDecompressor> ic_intensity;
  std::array<std::uint16_t, 8> last_intensity{};  // by return context * 2 + GPS-time change
  std::optional<IntegerDecompressor> ic_scan_angle;
  std::optional<IntegerDecompressor> ic_point_source;
  std::optional<GpsTimeState> gps;
};

class Point14Decoder {
 public:
  // `layers`: the item's kPoint14Layers layers, in chunk order.
  Point14Decoder(Layer* layers, const std::uint8_t* first, const std::string& where)
      : layers_(layers), where_(where) {
    const Point14 p = ParsePoint14(first);
    current_ = p.scanner_channel;
    channels_[current_] = std::make_unique<Point14Channel>(layers_, p);
  }

  // The scanner channel of the last decoded point: the context of the other items.
  std::uint32_t channel() const { return current_; }

  void Decode(std::uint8_t* out) {
    ArithmeticDecoder& xy = layers_[0].dec;
    Point14Channel* c = channels_[current_].get();

    // Return context of the previous point: first (1), last (2), both (3) or intermediate (0),
    // plus 4 when its GPS time had changed.
    const Point14& prev = c->last;
    const std::uint32_t lpr = (prev.return_number == 1 ? 1u : 0u) +
                              (prev.return_number >= prev.number_of_returns ? 2u : 0u) +
                              (prev.gps_time_changed ? 4u : 0u);
    // Bits: 0-1 return number (same, +1, -1, other), 2 number of returns, 3 scan angle, 4 GPS
    // time, 5 point source, 6 scanner channel changed.
    const std::uint32_t changed = xy.DecodeSymbol(&c->changed_values[lpr]);
    if (changed & (1u << 6)) {
      const std::uint32_t step = xy.DecodeSymbol(&c->scanner_channel);  // channel + step + 1
      const std::uint32_t channel = (current_ + step + 1) % kChannels;
      if (!channels_[channel]) {
        channels_[channel] = std::make_unique<Point14Channel>(layers_, c->last);
      }
      current_ = channel;
      c = channels_[channel].get();
      c->last.scanner_channel = channel;
    }
    Point14& p = c->last;
    const bool point_source_changed = (changed & (1u << 5)) != 0;
    const bool gps_time_changed = (changed & (1u << 4)) != 0;
    const bool scan_angle_changed = (changed & (1u << 3)) != 0;

    // Number of returns and return number.
    const std::uint32_t last_n = p.number_of_returns;
    const std::uint32_t last_r = p.return_number;
    std::uint32_t n = last_n;
    if (changed & (1u << 2)) {
      n = xy.DecodeSymbol(c->number_of_returns[last_n].Get(16));
      p.number_of_returns = n;
    }
    std::uint32_t r = last_r;
    switch (changed & 3u) {
      case 0: break;
      case 1: r = (last_r + 1) % 16; break;
      case 2: r = (last_r + 15) % 16; break;
      default:
        if (gps_time_changed) {
          r = xy.DecodeSymbol(c->return_number[last_r].Get(16));
        } else {
          r = (last_r + xy.DecodeSymbol(&c->return_number_gps_same) + 2) % 16;
        }
    }
    p.return_number = r;

    const std::uint32_t m = kReturnMap6[n][r];
    const std::uint32_t level = ReturnLevel(n, r);
    // Return context of this point: first (2), last (1), both (3), intermediate (0).
    const std::uint32_t cpr = (r == 1 ? 2u : 0u) + (r >= n ? 1u : 0u);
    const std::uint32_t single = n == 1 ? 1u : 0u;

    // X and Y: differences predicted by the streaming median of the differences in the same
    // return class; Y's context adds the bit count of X's corrector (even values up to 20).
    const std::uint32_t median_slot = (m << 1) | (gps_time_changed ? 1u : 0u);
    const std::int32_t dx = c->ic_dx.Decompress(c->last_dx[median_slot].Get(), single);
    p.x = AddWrap(p.x, dx);
    c->last_dx[median_slot].Add(dx);
    std::uint32_t k = c->ic_dx.k();
    const std::int32_t dy =
        c->ic_dy.Decompress(c->last_dy[median_slot].Get(), single + (k < 20 ? (k & ~1u) : 20));
    p.y = AddWrap(p.y, dy);
    c->last_dy[median_slot].Add(dy);

    // Z: predicted by the last Z of the same return level; context from X and Y's bit counts.
    if (layers_[1].active) {
      k = (c->ic_dx.k() + c->ic_dy.k()) / 2;
      p.z = c->ic_z->Decompress(c->last_z[level], single + (k < 18 ? (k & ~1u) : 18));
      c->last_z[level] = p.z;
    }
    if (layers_[2].active) {
      const std::uint32_t ctx = ((p.classification & 0x1F) << 1) + (cpr == 3 ? 1u : 0u);
      p.classification = layers_[2].dec.DecodeSymbol(c->classification[ctx].Get(256));
    }
    if (layers_[3].active) {
      const std::uint32_t last_flags =
          (p.edge_of_flight_line << 5) | (p.scan_direction << 4) | p.classification_flags;
      const std::uint32_t f = layers_[3].dec.DecodeSymbol(c->flags[last_flags].Get(64));
      p.edge_of_flight_line = (f >> 5) & 1;
      p.scan_direction = (f >> 4) & 1;
      p.classification_flags = f & 0x0F;
    }
    if (layers_[4].active) {
      const std::uint32_t slot = (cpr << 1) | (gps_time_changed ? 1u : 0u);
      p.intensity =
          static_cast<std::uint16_t>(c->ic_intensity->Decompress(c->last_intensity[slot], cpr));
      c->last_intensity[slot] = p.intensity;
    }
    if (layers_[5].active && scan_angle_changed) {
      p.scan_angle = static_cast<std::int16_t>(
          c->ic_scan_angle->Decompress(p.scan_angle, gps_time_changed ? 1u : 0u));
    }
    if (layers_[6].active) {
      p.user_data = layers_[6].dec.DecodeSymbol(c->user_data[p.user_data / 4].Get(256));
    }
    if (layers_[7].active && point_source_changed) {
      p.point_source = static_cast<std::uint16_t>(c->ic_point_source->Decompress(p.point_source));
    }
    if (layers_[8].active && gps_time_changed) {
      ReadGpsTime(&*c->gps);
      p.gps_time = c->gps->time[c->gps->last];
    }
    WritePoint14(p, out);
    p.gps_time_changed = gps_time_changed;
  }

 private:
  // The GPS time of a point whose time changed, in the channel's current sequence (LASzip's
  // read_gps_time, as a loop over the sequence switches instead of a recursion).
  void ReadGpsTime(GpsTimeState* g) {
    ArithmeticDecoder& dec = layers_[8].dec;
    for (int hop = 0; hop <= kMaxGpsSequenceHops; ++hop) {
      if (g->diff[g->last] == 0) {
        // After a zero difference: 0 = a 32-bit difference follows, 1 = a full new time,
        // 2-4 = switch to sequence last + code - 1.
        const std::uint32_t code = dec.DecodeSymbol(&g->zero_diff);
        if (code == 0) {
          g->diff[g->last] = g->ic.Decompress(0, 0);
          g->time[g->last] += static_cast<std::uint64_t>(std::int64_t{g->diff[g->last]});
          g->extreme_count[g->last] = 0;
          return;
        }
        if (code == 1) return StartSequence(g);
        g->last = (g->last + code - 1) & 3;
        continue;
      }
      // After a non-zero difference d: the code is the multiplier of d that predicts this one.
      const std::uint32_t code = dec.DecodeSymbol(&g->multi);
      const std::int32_t d = g->diff[g->last];
      if (code == 1) {
        g->time[g->last] += static_cast<std::uint64_t>(std::int64_t{g->ic.Decompress(d, 1)});
        g->extreme_count[g->last] = 0;
        return;
      }
      if (code < kGpsCodeFull) {
        std::int32_t diff;
        // Codes 0 (an unpredicted difference), kGpsMulti and below kGpsMultiMinus are the
        // extremes: after more than three in a row their value becomes the new reference.
        bool extreme = false;
        const auto multi = static_cast<std::int32_t>(code);
        if (code == 0) {
          diff = g->ic.Decompress(0, 7);
          extreme = true;
        } else if (multi < kGpsMulti) {
          diff = g->ic.Decompress(MulWrap(multi, d), multi < 10 ? 2 : 3);
        } else if (multi == kGpsMulti) {
          diff = g->ic.Decompress(MulWrap(kGpsMulti, d), 4);
          extreme = true;
        } else {
          const std::int32_t negative = kGpsMulti - multi;  // -1 .. -10
          if (negative > kGpsMultiMinus) {
            diff = g->ic.Decompress(MulWrap(negative, d), 5);
          } else {
            diff = g->ic.Decompress(MulWrap(kGpsMultiMinus, d), 6);
            extreme = true;
          }
        }
        if (extreme && ++g->extreme_count[g->last] > 3) {
          g->diff[g->last] = diff;
          g->extreme_count[g->last] = 0;
        }
        g->time[g->last] += static_cast<std::uint64_t>(std::int64_t{diff});
        return;
      }
      if (code == kGpsCodeFull) return StartSequence(g);
      g->last = (g->last + code - kGpsCodeFull) & 3;
    }
    throw InputError("corrupt LAZ chunk: its GPS time layer switches time sequences endlessly",
                     where_);
  }

  // A new time sequence: the upper 32 bits predicted from the current sequence's, the lower 32
  // raw.
  void StartSequence(GpsTimeState* g) {
    g->next = (g->next + 1) & 3;
    const auto upper = static_cast<std::uint32_t>(g->ic.Decompress(
        static_cast<std::int32_t>(static_cast<std::uint32_t>(g->time[g->last] >> 32)), 8));
    g->time[g->next] = (std::uint64_t{upper} << 32) | layers_[8].dec.ReadInt();
    g->last = g->next;
    g->diff[g->last] = 0;
    g->extreme_count[g->last] = 0;
  }

  Layer* layers_;
  const std::string& where_;
  std::array<std::unique_ptr<Point14Channel>, kChannels> channels_;
  std::uint32_t current_ = 0;
};

// ---- RGB14 / RGBNIR14 -----------------------------------------------------------------------

// Models and last colour of one channel (LASzip's LAScontextRGB14 / LAScontextRGBNIR14).
struct RgbChannel {
  explicit RgbChannel(const std::array<std::uint16_t, 4>& from) : last(from) {
    diff.reserve(6);
    for (int i = 0; i < 6; ++i) diff.emplace_back(256);
  }
  std::array<std::uint16_t, 4> last;  // R, G, B, NIR
  SymbolModel byte_used{128};         // which of the six colour bytes changed (+ bit 6: not grey)
  std::vector<SymbolModel> diff;      // [6]: low/high byte of R, G, B
  SymbolModel nir_used{4};
  SymbolModel nir_diff[2] = {SymbolModel(256), SymbolModel(256)};
};

std::uint16_t Clamp255(std::int32_t v) {
  return static_cast<std::uint16_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
}

// Decodes RGB14 (6 bytes) or RGBNIR14 (8 bytes). Colour bytes are coded as differences to the
// last colour; G and B predicted from R's change (or R and G's), LASzip's RGB12 v2 scheme.
class RgbDecoder {
 public:
  // `layers`: the RGB layer and (with NIR) the NIR layer. `fix_context_switch`: item version 4,
  // where a switch to an already used channel also predicts from that channel's last colour;
  // version 3 keeps predicting from (and updating) the previous channel's (the encoder has the
  // same behaviour, so it must be reproduced).
  RgbDecoder(Layer* rgb, Layer* nir, const std::uint8_t* first, std::uint32_t channel,
             bool fix_context_switch)
      : rgb_(rgb), nir_(nir), fix_context_switch_(fix_context_switch), current_(channel) {
    std::array<std::uint16_t, 4> c{};
    for (int i = 0; i < (nir ? 4 : 3); ++i) c[i] = LoadLE<std::uint16_t>(first + 2 * i);
    channels_[current_] = std::make_unique<RgbChannel>(c);
  }

  void Decode(std::uint32_t channel, std::uint8_t* out) {
    std::array<std::uint16_t, 4>* last = &channels_[current_]->last;
    if (channel != current_) {
      current_ = channel;
      if (!channels_[current_]) {
        channels_[current_] = std::make_unique<RgbChannel>(*last);
        last = &channels_[current_]->last;
      } else if (fix_context_switch_) {
        last = &channels_[current_]->last;
      }
    }
    RgbChannel& c = *channels_[current_];
    std::array<std::uint16_t, 4>& l = *last;
    if (rgb_->active) {
      ArithmeticDecoder& dec = rgb_->dec;
      const std::uint32_t sym = dec.DecodeSymbol(&c.byte_used);
      std::array<std::uint16_t, 3> v;
      auto add = [&](int model, std::uint32_t base) {
        return static_cast<std::uint16_t>(
            static_cast<std::uint8_t>(dec.DecodeSymbol(&c.diff[model]) + base));
      };
      v[0] = (sym & 1) ? add(0, l[0] & 0xFF) : (l[0] & 0xFF);
      v[0] |= (sym & 2) ? add(1, l[0] >> 8) << 8 : (l[0] & 0xFF00);
      if (sym & (1u << 6)) {
        // Not grey: G and B follow R's change, low bytes then high bytes.
        std::int32_t d = (v[0] & 0xFF) - (l[0] & 0xFF);
        v[1] = (sym & 4) ? add(2, Clamp255(d + (l[1] & 0xFF))) : (l[1] & 0xFF);
        if (sym & 16) {
          d = (d + ((v[1] & 0xFF) - (l[1] & 0xFF))) / 2;
          v[2] = add(4, Clamp255(d + (l[2] & 0xFF)));
        } else {
          v[2] = l[2] & 0xFF;
        }
        d = (v[0] >> 8) - (l[0] >> 8);
        v[1] |= (sym & 8) ? add(3, Clamp255(d + (l[1] >> 8))) << 8 : (l[1] & 0xFF00);
        if (sym & 32) {
          d = (d + ((v[1] >> 8) - (l[1] >> 8))) / 2;
          v[2] |= add(5, Clamp255(d + (l[2] >> 8))) << 8;
        } else {
          v[2] |= l[2] & 0xFF00;
        }
      } else {
        v[1] = v[2] = v[0];  // grey
      }
      l[0] = v[0];
      l[1] = v[1];
      l[2] = v[2];
    }
    if (nir_ && nir_->active) {
      ArithmeticDecoder& dec = nir_->dec;
      const std::uint32_t sym = dec.DecodeSymbol(&c.nir_used);
      std::uint16_t v =
          (sym & 1) ? static_cast<std::uint8_t>(dec.DecodeSymbol(&c.nir_diff[0]) + (l[3] & 0xFF))
                    : (l[3] & 0xFF);
      v |= (sym & 2)
               ? static_cast<std::uint16_t>(
                     static_cast<std::uint8_t>(dec.DecodeSymbol(&c.nir_diff[1]) + (l[3] >> 8)) << 8)
               : (l[3] & 0xFF00);
      l[3] = v;
    }
    for (int i = 0; i < (nir_ ? 4 : 3); ++i) StoreLE(out + 2 * i, l[i]);
  }

 private:
  Layer* rgb_;
  Layer* nir_;
  bool fix_context_switch_;
  std::uint32_t current_;
  std::array<std::unique_ptr<RgbChannel>, kChannels> channels_;
};

// ---- BYTE14 ---------------------------------------------------------------------------------

// Extra bytes: each byte its own layer, coded as the difference to the channel's last value.
class BytesDecoder {
 public:
  BytesDecoder(Layer* layers, std::size_t count, const std::uint8_t* first, std::uint32_t channel,
               bool fix_context_switch)
      : layers_(layers), count_(count), fix_context_switch_(fix_context_switch), current_(channel) {
    channels_[current_] = MakeChannel(first);
  }

  void Decode(std::uint32_t channel, std::uint8_t* out) {
    std::uint8_t* last = channels_[current_]->last.data();
    if (channel != current_) {
      current_ = channel;
      if (!channels_[current_]) {
        channels_[current_] = MakeChannel(last);
        last = channels_[current_]->last.data();
      } else if (fix_context_switch_) {
        last = channels_[current_]->last.data();
      }
    }
    Channel& c = *channels_[current_];
    for (std::size_t i = 0; i < count_; ++i) {
      if (layers_[i].active) {
        last[i] = static_cast<std::uint8_t>(last[i] + layers_[i].dec.DecodeSymbol(&c.models[i]));
      }
      out[i] = last[i];
    }
  }

 private:
  struct Channel {
    std::vector<std::uint8_t> last;
    std::vector<SymbolModel> models;  // one per byte (unused for skipped layers)
  };
  std::unique_ptr<Channel> MakeChannel(const std::uint8_t* from) const {
    auto c = std::make_unique<Channel>();
    c->last.assign(from, from + count_);
    c->models.reserve(count_);
    // Skipped layers get a 2-symbol placeholder: a 256-symbol model per byte is costly.
    for (std::size_t i = 0; i < count_; ++i) c->models.emplace_back(layers_[i].active ? 256 : 2);
    return c;
  }

  Layer* layers_;
  std::size_t count_;
  bool fix_context_switch_;
  std::uint32_t current_;
  std::array<std::unique_ptr<Channel>, kChannels> channels_;
};

// ---- the chunk --------------------------------------------------------------------------------

enum class Kind { kPoint14, kRgb, kRgbNir, kBytes, kWavePacket };

struct ItemLayout {
  Kind kind;
  std::size_t size;         // bytes in the record
  std::size_t offset;       // byte offset in the record
  std::size_t layers;       // number of layers
  std::size_t first_layer;  // index of its first layer in the chunk's list
  bool v4;                  // item version 4
};

std::vector<ItemLayout> LayoutItems(const LaszipInfo& info, const std::string& where) {
  std::vector<ItemLayout> items;
  std::size_t offset = 0, layer = 0;
  for (const LaszipItem& item : info.items) {
    ItemLayout l{};
    l.size = item.size;
    l.offset = offset;
    l.first_layer = layer;
    // LASzip also accepts version 2 for these items (written by "lasproto") as version 3.
    if (item.version < 2 || item.version > 4) {
      throw InputError(fmt::format("unsupported LAZ item {} version {} in a layered chunk "
                                   "(versions 2-4 exist)",
                                   static_cast<int>(item.type), item.version),
                       where);
    }
    l.v4 = item.version == 4;
    std::size_t expected = 0;
    switch (item.type) {
      case ItemType::kPoint14:
        l.kind = Kind::kPoint14, l.layers = kPoint14Layers, expected = kPoint14Size;
        break;
      case ItemType::kRgb14: l.kind = Kind::kRgb, l.layers = 1, expected = kRgbSize; break;
      case ItemType::kRgbNir14: l.kind = Kind::kRgbNir, l.layers = 2, expected = kRgbNirSize; break;
      case ItemType::kWavePacket14:
        l.kind = Kind::kWavePacket, l.layers = 1, expected = kWavePacketSize;
        break;
      case ItemType::kByte14:
        l.kind = Kind::kBytes, l.layers = item.size, expected = item.size;
        if (item.size == 0) throw InputError("malformed LAZ item list: 0 extra bytes", where);
        break;
      default:
        throw InputError(fmt::format("LAZ item type {} cannot be in a layered chunk (only the LAS "
                                     "1.4 items 10-14 can)",
                                     static_cast<int>(item.type)),
                         where);
    }
    if (item.size != expected) {
      throw InputError(fmt::format("malformed LAZ item list: item type {} has {} bytes, {} "
                                   "expected",
                                   static_cast<int>(item.type), item.size, expected),
                       where);
    }
    if ((l.kind == Kind::kPoint14) != items.empty()) {
      throw InputError(
          "malformed LAZ item list: a layered chunk needs exactly one POINT14 item, "
          "first",
          where);
    }
    for (const ItemLayout& other : items) {
      const bool colour = l.kind == Kind::kRgb || l.kind == Kind::kRgbNir;
      const bool other_colour = other.kind == Kind::kRgb || other.kind == Kind::kRgbNir;
      if (other.kind == l.kind || (colour && other_colour)) {
        throw InputError(fmt::format("malformed LAZ item list: item type {} appears twice",
                                     static_cast<int>(item.type)),
                         where);
      }
    }
    offset += l.size;
    layer += l.layers;
    items.push_back(l);
  }
  if (items.empty()) throw InputError("malformed LAZ item list: no items", where);
  return items;
}

const char* const kPoint14LayerNames[kPoint14Layers] = {
    "channel/returns/XY", "Z",         "classification", "flags",   "intensity",
    "scan angle",         "user data", "point source",   "GPS time"};

// The layer selection bit of layer `i` of an item (0 = always decoded, ~0u = never).
std::uint32_t LayerBit(Kind kind, std::size_t i) {
  switch (kind) {
    case Kind::kPoint14: {
      static constexpr std::uint32_t kBits[kPoint14Layers] = {0,
                                                              kLayerZ,
                                                              kLayerClassification,
                                                              kLayerFlags,
                                                              kLayerIntensity,
                                                              kLayerScanAngle,
                                                              kLayerUserData,
                                                              kLayerPointSource,
                                                              kLayerGpsTime};
      return kBits[i];
    }
    case Kind::kRgb: return kLayerRgb;
    case Kind::kRgbNir: return i == 0 ? kLayerRgb : kLayerNir;
    case Kind::kBytes: return kLayerExtraBytes;
    case Kind::kWavePacket: return ~0u;
  }
  return ~0u;
}

std::string LayerName(Kind kind, std::size_t i) {
  switch (kind) {
    case Kind::kPoint14: return kPoint14LayerNames[i];
    case Kind::kRgb: return "RGB";
    case Kind::kRgbNir: return i == 0 ? "RGB" : "NIR";
    case Kind::kBytes: return fmt::format("extra byte {}", i);
    case Kind::kWavePacket: return "wave packet";
  }
  return "?";
}

void CheckOverrun(const std::vector<Layer>& layers, std::uint32_t decoded, std::uint32_t count,
                  const std::string& where) {
  for (const Layer& l : layers) {
    if (l.active && l.dec.overrun() > 0) {
      throw InputError(fmt::format("corrupt LAZ chunk: its {} layer ({} bytes) ends before its {} "
                                   "points do (at point {})",
                                   l.name, l.bytes.size(), count, decoded),
                       where);
    }
  }
}

}  // namespace

// ---- LayeredChunkDecoder ------------------------------------------------------------------------

// The decoding state of one chunk: its layers and the item decoders built on them. Kept between
// Next() calls, so a chunk is decoded batch by batch and never needs all its records at once.
struct LayeredChunkDecoder::State {
  std::vector<ItemLayout> items;
  std::size_t record_length = 0;
  std::uint32_t selected = kLayersAll;
  // Sized once (the item decoders keep pointers into it), re-initialised by every Begin().
  std::vector<Layer> layers;
  std::vector<std::uint8_t> first;  // the chunk's raw first record (wave packet zeroed)
  std::uint32_t count = 0;
  std::uint32_t decoded = 0;
  bool coded = false;  // the chunk has a layer table (not a lone raw point)
  std::string where;   // a copy: the item decoders and the overrun checks outlive Begin's argument
  std::optional<Point14Decoder> point;
  std::optional<RgbDecoder> rgb;
  std::optional<BytesDecoder> bytes;
  std::size_t rgb_offset = 0, bytes_offset = 0, wave_offset = 0;
  bool wave = false;
};

LayeredChunkDecoder::LayeredChunkDecoder(const LaszipInfo& info, std::uint32_t layers)
    : info_(info), state_(std::make_unique<State>()) {
  state_->selected = layers;
}

LayeredChunkDecoder::~LayeredChunkDecoder() = default;

void LayeredChunkDecoder::Begin(std::span<const std::uint8_t> chunk, std::uint32_t count,
                                const std::string& where) {
  State& s = *state_;
  if (s.items.empty()) {
    s.items = LayoutItems(info_, where);
    s.record_length = s.items.back().offset + s.items.back().size;
    s.layers.resize(s.items.back().first_layer + s.items.back().layers);
    s.first.resize(s.record_length);
  }
  s.point.reset();
  s.rgb.reset();
  s.bytes.reset();
  s.wave = false;
  s.coded = false;
  // Next() decodes nothing until Begin() has succeeded (a throw below leaves an empty chunk).
  s.count = 0;
  s.decoded = 0;
  s.where = where;
  if (count == 0) return;
  const std::size_t record_length = s.record_length;
  std::vector<Layer>& layers = s.layers;

  // 1. The first point, raw.
  if (chunk.size() < record_length) {
    throw InputError(fmt::format("truncated LAZ chunk: {} bytes, its first point alone needs {}",
                                 chunk.size(), record_length),
                     where);
  }
  std::memcpy(s.first.data(), chunk.data(), record_length);
  for (const ItemLayout& item : s.items) {
    if (item.kind == Kind::kWavePacket) std::memset(s.first.data() + item.offset, 0, item.size);
  }
  // A one-point chunk may end there (nothing else to code).
  if (count == 1 && chunk.size() == record_length) {
    s.count = 1;
    return;
  }

  // 2. The point count and 3. the layer sizes, all checked against the bytes present.
  std::size_t pos = record_length;
  const std::size_t header = 4 + 4 * layers.size();
  if (chunk.size() - pos < header) {
    throw InputError(fmt::format("truncated LAZ chunk: {} bytes, its first point and layer table "
                                 "need {}",
                                 chunk.size(), pos + header),
                     where);
  }
  const std::uint32_t stored_count = LoadLE<std::uint32_t>(chunk.data() + pos);
  if (stored_count != count) {
    throw InputError(fmt::format("corrupt LAZ chunk: it declares {} points, the file's index {}",
                                 stored_count, count),
                     where);
  }
  pos += 4;
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    total += LoadLE<std::uint32_t>(chunk.data() + pos);
    pos += 4;
  }
  if (total != chunk.size() - pos) {
    throw InputError(fmt::format("corrupt LAZ chunk: its layer sizes add up to {} bytes, the chunk "
                                 "has {} after its layer table",
                                 total, chunk.size() - pos),
                     where);
  }
  // 4. The layers, each an arithmetic-coded stream of its own.
  std::size_t table = record_length + 4;
  for (const ItemLayout& item : s.items) {
    for (std::size_t i = 0; i < item.layers; ++i) {
      Layer& l = layers[item.first_layer + i];
      const std::uint32_t size = LoadLE<std::uint32_t>(chunk.data() + table);
      table += 4;
      l.bytes = chunk.subspan(pos, size);
      pos += size;
      if (l.name.empty()) l.name = LayerName(item.kind, i);
      const std::uint32_t bit = LayerBit(item.kind, i);
      // An empty layer: the field does not change in this chunk.
      l.active = size > 0 && bit != ~0u && (bit == 0 || (s.selected & bit) != 0);
      if (l.active) l.dec.Init(l.bytes);
    }
  }
  if (!layers[0].active && count > 1) {
    throw InputError("corrupt LAZ chunk: its channel/returns/XY layer is empty", where);
  }
  s.coded = true;

  // The item decoders, each on its own layers, seeded from the first record.
  s.point.emplace(layers.data(), s.first.data(), s.where);
  for (const ItemLayout& item : s.items) {
    if (item.kind == Kind::kRgb || item.kind == Kind::kRgbNir) {
      Layer* nir = item.kind == Kind::kRgbNir ? &layers[item.first_layer + 1] : nullptr;
      s.rgb.emplace(&layers[item.first_layer], nir, s.first.data() + item.offset,
                    s.point->channel(), item.v4);
      s.rgb_offset = item.offset;
    } else if (item.kind == Kind::kBytes) {
      s.bytes.emplace(&layers[item.first_layer], item.layers, s.first.data() + item.offset,
                      s.point->channel(), item.v4);
      s.bytes_offset = item.offset;
    } else if (item.kind == Kind::kWavePacket) {
      s.wave = true;
      s.wave_offset = item.offset;
    }
  }
  s.count = count;
}

void LayeredChunkDecoder::Next(std::uint32_t n, std::uint8_t* records) {
  State& s = *state_;
  AT_CHECK(n <= s.count - s.decoded);
  if (n == 0) return;
  const std::size_t record_length = s.record_length;
  std::uint32_t i = 0;
  if (s.decoded == 0) {
    std::memcpy(records, s.first.data(), record_length);
    s.decoded = 1;
    i = 1;
  }
  for (; i < n; ++i) {
    std::uint8_t* out = records + std::size_t{i} * record_length;
    s.point->Decode(out);
    if (s.rgb) s.rgb->Decode(s.point->channel(), out + s.rgb_offset);
    if (s.bytes) s.bytes->Decode(s.point->channel(), out + s.bytes_offset);
    // Wave packets are not decoded: zeros ("no waveform"), as for the first point.
    if (s.wave) std::memset(out + s.wave_offset, 0, kWavePacketSize);
    if (s.decoded % kOverrunCheckPoints == 0) CheckOverrun(s.layers, s.decoded, s.count, s.where);
    ++s.decoded;
  }
  if (s.coded && s.decoded == s.count) CheckOverrun(s.layers, s.count, s.count, s.where);
}

void DecodeLayeredChunk(const LaszipInfo& info, std::span<const std::uint8_t> chunk,
                        std::uint32_t count, std::uint8_t* records, const std::string& where,
                        std::uint32_t layers) {
  LayeredChunkDecoder decoder(info, layers);
  decoder.Begin(chunk, count, where);
  decoder.Next(count, records);
}

}  // namespace autotour::io::laz
