// Tests of the LASzip arithmetic decoder and integer decompressor against streams made by the
// test encoder (test_arithmetic_encoder.h): every decoded symbol, bit and integer must equal what
// was encoded, the decoder must consume exactly the encoded bytes, and truncated or random bytes
// must decode without reading outside the span. (The decoders are checked against real LASzip
// streams in laz_reader_test.cc, which decodes the PDAL LAZ files.)

#include "autotour/io/laz/arithmetic_decoder.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "autotour/io/laz/integer_decompressor.h"
#include "autotour/io/laz/test_arithmetic_encoder.h"
#include "tests/test_utils.h"

namespace autotour::io::laz {
namespace {

using testing::ArithmeticEncoder;
using testing::IntegerCompressor;

// One coded event of a mixed stream: which coder call, with which model and value.
struct Event {
  int kind;             // 0 bit model, 1 symbol model, 2 raw bits, 3 byte, 4 short, 5 int, 6 int64
  std::size_t model;    // index into the model list of its kind
  std::uint32_t bits;   // for raw bits
  std::uint64_t value;  // the coded value
};

// Alphabet sizes on both sides of the 16-symbol table threshold, and LASzip's extremes.
const std::vector<std::uint32_t> kAlphabets = {2, 3, 16, 17, 64, 256, 511, 2048};

std::vector<Event> RandomEvents(std::size_t n, std::mt19937_64& rng) {
  std::vector<Event> events;
  // Skewed values so the models really adapt (a uniform stream would not test the updates).
  std::geometric_distribution<std::uint32_t> skew(0.3);
  for (std::size_t i = 0; i < n; ++i) {
    Event e{};
    e.kind = static_cast<int>(rng() % 7);
    switch (e.kind) {
      case 0:
        e.model = rng() % 3;
        e.value = (rng() % 10) < (e.model + 1) * 3 ? 1 : 0;
        break;
      case 1:
        e.model = rng() % kAlphabets.size();
        e.value = std::min<std::uint32_t>(skew(rng), kAlphabets[e.model] - 1);
        if (rng() % 20 == 0) e.value = rng() % kAlphabets[e.model];
        break;
      case 2:
        e.bits = 1 + static_cast<std::uint32_t>(rng() % 32);
        e.value = rng() & (e.bits == 32 ? 0xFFFFFFFFu : (1u << e.bits) - 1);
        break;
      case 3: e.value = rng() & 0xFF; break;
      case 4: e.value = rng() & 0xFFFF; break;
      case 5: e.value = rng() & 0xFFFFFFFF; break;
      default: e.value = rng(); break;
    }
    events.push_back(e);
  }
  return events;
}

std::vector<std::uint8_t> Encode(const std::vector<Event>& events) {
  ArithmeticEncoder enc;
  std::vector<BitModel> bit_models(3);
  std::vector<SymbolModel> symbol_models;
  for (std::uint32_t a : kAlphabets) symbol_models.emplace_back(a);
  for (const Event& e : events) {
    switch (e.kind) {
      case 0: enc.EncodeBit(&bit_models[e.model], static_cast<std::uint32_t>(e.value)); break;
      case 1: enc.EncodeSymbol(&symbol_models[e.model], static_cast<std::uint32_t>(e.value)); break;
      case 2: enc.WriteBits(e.bits, static_cast<std::uint32_t>(e.value)); break;
      case 3: enc.WriteByte(static_cast<std::uint8_t>(e.value)); break;
      case 4: enc.WriteShort(static_cast<std::uint16_t>(e.value)); break;
      case 5: enc.WriteInt(static_cast<std::uint32_t>(e.value)); break;
      default: enc.WriteInt64(e.value); break;
    }
  }
  return enc.Done();
}

// Decodes `events` from `bytes`; returns how many decoded values equal the encoded ones.
std::size_t DecodeAndCount(const std::vector<Event>& events, ArithmeticDecoder* dec) {
  std::vector<BitModel> bit_models(3);
  std::vector<SymbolModel> symbol_models;
  for (std::uint32_t a : kAlphabets) symbol_models.emplace_back(a);
  std::size_t equal = 0;
  for (const Event& e : events) {
    std::uint64_t v = 0;
    switch (e.kind) {
      case 0: v = dec->DecodeBit(&bit_models[e.model]); break;
      case 1:
        v = dec->DecodeSymbol(&symbol_models[e.model]);
        EXPECT_LT(v, kAlphabets[e.model]);
        break;
      case 2: v = dec->ReadBits(e.bits); break;
      case 3: v = dec->ReadByte(); break;
      case 4: v = dec->ReadShort(); break;
      case 5: v = dec->ReadInt(); break;
      default: v = dec->ReadInt64(); break;
    }
    equal += v == e.value;
  }
  return equal;
}

TEST(ArithmeticDecoderTest, DecodesWhatWasEncodedAndConsumesExactlyTheStream) {
  auto& rng = autotour::testing::TestRng();
  for (std::size_t n : {0u, 1u, 7u, 1000u, 50000u}) {
    const std::vector<Event> events = RandomEvents(n, rng);
    const std::vector<std::uint8_t> bytes = Encode(events);
    ArithmeticDecoder dec(bytes);
    EXPECT_EQ(DecodeAndCount(events, &dec), n) << n << " events";
    // The encoder's padding makes the decoder's last read end at the last byte: LASzip relies on
    // this to find where a chunk ends.
    EXPECT_EQ(dec.position(), bytes.size()) << n << " events";
    EXPECT_EQ(dec.overrun(), 0u) << n << " events";
  }
}

TEST(ArithmeticDecoderTest, SkewedBitsCompressBelowOneBitEach) {
  // 10^5 bits with p(1) = 1/50: the adaptive model must get near the entropy (0.14 bit/bit),
  // far below the 12.5 kB that raw bits would take.
  auto& rng = autotour::testing::TestRng();
  std::vector<std::uint32_t> bits(100000);
  for (auto& b : bits) b = rng() % 50 == 0 ? 1 : 0;
  ArithmeticEncoder enc;
  BitModel m;
  for (auto b : bits) enc.EncodeBit(&m, b);
  const std::vector<std::uint8_t> bytes = enc.Done();
  EXPECT_LT(bytes.size(), 2200u);
  ArithmeticDecoder dec(bytes);
  BitModel d;
  std::size_t equal = 0;
  for (auto b : bits) equal += dec.DecodeBit(&d) == b;
  EXPECT_EQ(equal, bits.size());
  EXPECT_EQ(dec.position(), bytes.size());
}

TEST(ArithmeticDecoderTest, ResetModelsDecodeLikeNewOnes) {
  // A chunk restarts with fresh models: Reset() must give exactly the initial state, including
  // after the counts were halved (more than 2^15 symbols coded).
  auto& rng = autotour::testing::TestRng();
  std::vector<std::uint32_t> symbols(40000);
  for (auto& s : symbols) s = static_cast<std::uint32_t>(rng() % 7) * (rng() % 30);
  ArithmeticEncoder enc;
  SymbolModel em(256);
  for (auto s : symbols) enc.EncodeSymbol(&em, s);
  const std::vector<std::uint8_t> bytes = enc.Done();

  SymbolModel used(256);
  ArithmeticDecoder warmup(bytes);
  for (std::size_t i = 0; i < symbols.size(); ++i) warmup.DecodeSymbol(&used);
  used.Reset();
  ArithmeticDecoder dec(bytes);
  std::size_t equal = 0;
  for (auto s : symbols) equal += dec.DecodeSymbol(&used) == s;
  EXPECT_EQ(equal, symbols.size());
}

TEST(ArithmeticDecoderTest, TruncatedAndRandomBytesStayInsideTheSpan) {
  auto& rng = autotour::testing::TestRng();
  const std::vector<Event> events = RandomEvents(5000, rng);
  const std::vector<std::uint8_t> bytes = Encode(events);
  // Truncated: the prefix decodes, then zero bytes are counted as overrun.
  const std::span<const std::uint8_t> half(bytes.data(), bytes.size() / 2);
  ArithmeticDecoder dec(half);
  const std::size_t equal = DecodeAndCount(events, &dec);
  EXPECT_LT(equal, events.size());
  EXPECT_GT(dec.overrun(), 0u);
  EXPECT_EQ(dec.position(), half.size());
  // Random bytes, including the all-0xFF start (value == length) that breaks the decoder's
  // value < length invariant: every symbol stays in its alphabet (checked in DecodeAndCount).
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::uint8_t> garbage(64 + rng() % 512);
    for (auto& b : garbage) b = trial == 0 ? 0xFF : static_cast<std::uint8_t>(rng());
    ArithmeticDecoder g(garbage);
    DecodeAndCount(events, &g);
    EXPECT_LE(g.position(), garbage.size());
  }
  // Empty input: the initial value is all overrun.
  ArithmeticDecoder empty(std::span<const std::uint8_t>{});
  SymbolModel m(17);
  EXPECT_LT(empty.DecodeSymbol(&m), 17u);
  EXPECT_GE(empty.overrun(), 4u);
}

TEST(IntegerDecompressorTest, DecodesIntegersOfEveryWidthAndClass) {
  auto& rng = autotour::testing::TestRng();
  struct Case {
    std::uint32_t bits, contexts, bits_high;
  };
  for (const Case& c : {Case{8, 6, 8}, Case{16, 4, 8}, Case{16, 1, 8}, Case{32, 22, 8},
                        Case{32, 2, 8}, Case{32, 1, 4}}) {
    // Predictions and values anywhere in the range, corrections of every size class (k = 0..32),
    // including wrap-around at the range ends and INT32_MIN / INT32_MAX for 32 bits.
    const std::int64_t lo = c.bits == 32 ? INT32_MIN : 0;
    const std::int64_t hi = c.bits == 32 ? INT32_MAX : (std::int64_t{1} << c.bits) - 1;
    struct Value {
      std::int32_t prediction, real;
      std::uint32_t context;
    };
    std::vector<Value> values;
    for (int i = 0; i < 20000; ++i) {
      const std::int64_t p = lo + static_cast<std::int64_t>(rng() % (hi - lo + 1));
      std::int64_t r;
      switch (rng() % 4) {
        case 0: r = p; break;
        case 1: r = p + static_cast<std::int64_t>(rng() % 5) - 2; break;
        case 2: r = p + (static_cast<std::int64_t>(rng() % 2001) - 1000); break;
        default: r = lo + static_cast<std::int64_t>(rng() % (hi - lo + 1)); break;
      }
      r = std::clamp(r, lo, hi);
      if (i == 0) r = lo;
      if (i == 1) r = hi;
      values.push_back({static_cast<std::int32_t>(p), static_cast<std::int32_t>(r),
                        static_cast<std::uint32_t>(rng() % c.contexts)});
    }
    ArithmeticEncoder enc;
    IntegerCompressor ic(&enc, c.bits, c.contexts, c.bits_high);
    for (const Value& v : values) ic.Compress(v.prediction, v.real, v.context);
    const std::vector<std::uint8_t> bytes = enc.Done();

    ArithmeticDecoder dec(bytes);
    IntegerDecompressor id(&dec, c.bits, c.contexts, c.bits_high);
    std::size_t equal = 0;
    for (const Value& v : values) equal += id.Decompress(v.prediction, v.context) == v.real;
    EXPECT_EQ(equal, values.size()) << c.bits << " bits, " << c.contexts << " contexts";
    EXPECT_EQ(dec.position(), bytes.size());
  }
}

TEST(IntegerDecompressorTest, KIsTheBitLengthOfTheCorrector) {
  // LASzip's getK: the point decoders use it as the context of the next coordinate.
  struct Case {
    std::int32_t corrector;
    std::uint32_t k;
  };
  const std::vector<Case> cases = {{0, 0},     {1, 0},       {2, 1},       {-1, 1},
                                   {3, 2},     {-2, 2},      {100, 7},     {-100, 7},
                                   {1000, 10}, {-65536, 17}, {1 << 30, 30}};
  ArithmeticEncoder enc;
  IntegerCompressor ic(&enc, 32, 1);
  for (const Case& c : cases) ic.Compress(1000, 1000 + c.corrector);
  const std::vector<std::uint8_t> bytes = enc.Done();
  ArithmeticDecoder dec(bytes);
  IntegerDecompressor id(&dec, 32, 1);
  for (const Case& c : cases) {
    EXPECT_EQ(id.Decompress(1000), 1000 + c.corrector);
    EXPECT_EQ(id.k(), c.k) << "corrector " << c.corrector;
  }
}

TEST(IntegerDecompressorTest, ResetRestartsTheModels) {
  ArithmeticEncoder enc1, enc2;
  IntegerCompressor a(&enc1, 16, 2), b(&enc2, 16, 2);
  for (int i = 0; i < 3000; ++i) a.Compress(i % 700, (i * 37) % 65536, i % 2);
  for (int i = 0; i < 100; ++i) b.Compress(5, 5 + i, 1);
  const std::vector<std::uint8_t> first = enc1.Done(), second = enc2.Done();
  ArithmeticDecoder dec(first);
  IntegerDecompressor id(&dec, 16, 2);
  for (int i = 0; i < 3000; ++i) ASSERT_EQ(id.Decompress(i % 700, i % 2), (i * 37) % 65536);
  dec.Init(second);
  id.Reset();
  for (int i = 0; i < 100; ++i) ASSERT_EQ(id.Decompress(5, 1), 5 + i);
}

}  // namespace
}  // namespace autotour::io::laz
