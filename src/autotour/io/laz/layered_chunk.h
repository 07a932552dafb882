#pragma once

// Decoder of LASzip's "layered chunked" compressor (compressor 3), the one LAS 1.4 point formats
// 6-10 use: items POINT14, RGB14, RGBNIR14, BYTE14 (versions 3 and 4) and WAVEPACKET14 (skipped).
//
// A chunk holds, in this order (docs/formats.md, "LAZ 1.4 layered chunks"):
//   1. the first point as a raw LAS 1.4 record (record_length bytes);
//   2. uint32 LE: the number of points in the chunk, the raw one included;
//   3. uint32 LE: the byte size of every layer, item by item (POINT14: 9 layers, RGB14: 1,
//      RGBNIR14: 2, BYTE14: one per byte, WAVEPACKET14: 1);
//   4. the layers themselves, in the same order, each one an independent arithmetic-coded stream.
// Points 2..count are coded field group by field group, each group in its own layer, with models
// kept per scanner channel (4 "contexts"): a reader can skip the layers it does not need, and an
// empty layer means the field keeps the first point's value through the chunk.
//
// Contract with the callers (chunk_decoder.h for LAZ files, pipeline/copc_octree.cc for COPC
// nodes): `info` passed CheckItems() for a layered compressor; `chunk` is exactly the chunk's
// bytes, `count` its point count from the file's index (chunk table or COPC hierarchy); corrupt
// or truncated data throws InputError with `where`, never reads outside `chunk`.

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "autotour/io/laz/laszip_vlr.h"

namespace autotour::io::laz {

// The optional layers, for DecodeLayeredChunk's `layers` (a bit set). X, Y, the return numbers
// and the scanner channel share the first layer, which is always decoded. A field whose layer is
// not selected keeps the chunk's first-point value in every record.
enum LayeredLayer : std::uint32_t {
  kLayerZ = 1u << 0,
  kLayerClassification = 1u << 1,
  kLayerFlags = 1u << 2,  // classification flags, scan direction, edge of flight line
  kLayerIntensity = 1u << 3,
  kLayerScanAngle = 1u << 4,
  kLayerUserData = 1u << 5,
  kLayerPointSource = 1u << 6,
  kLayerGpsTime = 1u << 7,
  kLayerRgb = 1u << 8,
  kLayerNir = 1u << 9,
  kLayerExtraBytes = 1u << 10,
  kLayersAll = (1u << 11) - 1,
  // What autotour's point decode reads (las_reader.cc): positions, intensity and colour.
  kLayersForCloud = kLayerZ | kLayerIntensity | kLayerRgb,
};

// Decodes the layered chunks of a file one after another, each in batches of records, so that a
// chunk never needs all its records at once (a chunk whose count lies costs no memory: its
// decode stops at the overrun check soon after its bytes run out). Records are uncompressed
// LAS 1.4 point records (record_length bytes each), so las_reader's record decode is reused
// unchanged. `layers` selects the optional layers (LayeredLayer bits); wave packets are never
// decoded (their 29 bytes are written as zeros: descriptor index 0, "no waveform"). One object
// per thread.
class LayeredChunkDecoder {
 public:
  explicit LayeredChunkDecoder(const LaszipInfo& info, std::uint32_t layers = kLayersAll);
  ~LayeredChunkDecoder();
  LayeredChunkDecoder(const LayeredChunkDecoder&) = delete;
  LayeredChunkDecoder& operator=(const LayeredChunkDecoder&) = delete;

  // Starts a chunk of `count` points: `chunk` is exactly its bytes (from the chunk table or the
  // COPC hierarchy), `count` the point count the file's index gives it. Reads and checks its
  // first record, point count and layer table; throws InputError (with `where`, kept for the
  // messages of Next) when the sizes do not add up or the count disagrees.
  void Begin(std::span<const std::uint8_t> chunk, std::uint32_t count, const std::string& where);
  // Decodes the chunk's next `n` points (at most those left) into `records` (n * record_length
  // bytes). Throws InputError when a layer ends before its points do.
  void Next(std::uint32_t n, std::uint8_t* records);

 private:
  struct State;
  const LaszipInfo& info_;
  std::unique_ptr<State> state_;
};

// Decodes one layered chunk of `count` points into `records` (count * record_length bytes):
// LayeredChunkDecoder's Begin and Next for the whole chunk.
void DecodeLayeredChunk(const LaszipInfo& info, std::span<const std::uint8_t> chunk,
                        std::uint32_t count, std::uint8_t* records, const std::string& where,
                        std::uint32_t layers = kLayersAll);

}  // namespace autotour::io::laz
