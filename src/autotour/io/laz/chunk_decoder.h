#pragma once

// Decoding LAZ chunks into uncompressed LAS point records, and the parallel driver over a file's
// chunks. The records keep the LAS layout, so the LAS reader's record decode is reused unchanged.
//
// A pointwise chunk (compressor 1 or 2, item versions 1 and 2): its first point raw (each item's
// bytes as in the record), then one arithmetic-coded stream (arithmetic_decoder.h) of the other
// points, item after item per point. A layered chunk (compressor 3): LayeredChunkDecoder
// (layered_chunk.h).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autotour/io/laz/arithmetic_decoder.h"
#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/laz/layered_chunk.h"
#include "autotour/io/laz/pointwise_items.h"

namespace autotour::io::laz {

// Decodes the chunks of one file, one after another, in pieces (so that a 2^32-point pointwise
// stream never needs all its records at once). One object per thread: it keeps the item
// decoders, whose models restart with every chunk.
class ChunkDecoder {
 public:
  // `layers`: the optional layers of a layered chunk to decode (LayeredLayer bits; the fields of
  // the others keep the chunk's first value). Pointwise chunks always decode every field.
  explicit ChunkDecoder(const LaszipInfo& info, std::uint32_t layers = kLayersAll);
  ChunkDecoder(const ChunkDecoder&) = delete;
  ChunkDecoder& operator=(const ChunkDecoder&) = delete;

  // Starts chunk number `index` (for messages): `bytes` holds it (or, without a chunk table, runs
  // to the end of the point data), `count` its points.
  void Begin(std::span<const std::uint8_t> bytes, std::uint32_t count, std::uint64_t index,
             const std::string& where);
  // Decodes the chunk's next `n` points (at most those left) into `records` (n * point_size).
  // Throws InputError when the chunk ends before its points do (truncated or corrupt).
  void Next(std::uint32_t n, std::uint8_t* records);
  // Ends the chunk; returns the bytes it occupied (where the next one starts without a table).
  std::size_t End();

 private:
  void ThrowCorrupt(const std::string& what) const;

  std::size_t point_size_;
  ArithmeticDecoder dec_;
  std::vector<std::unique_ptr<ItemDecoder>> items_;
  std::vector<std::size_t> item_offsets_;
  std::span<const std::uint8_t> bytes_;
  std::uint32_t left_ = 0;                        // points of the chunk still to decode
  bool first_ = true;                             // the raw first point is next
  std::unique_ptr<LayeredChunkDecoder> layered_;  // set for a layered compressor
  std::uint64_t index_ = 0;
  const std::string* where_ = nullptr;
};

// Decodes one chunk of `count` points into `records` (count * point_size bytes). Throws
// InputError (with `where`) on corrupt data.
void DecodeChunk(const LaszipInfo& info, std::span<const std::uint8_t> chunk, std::uint32_t count,
                 std::uint8_t* records, const std::string& where);

// Decodes every chunk of `table` from `file` with up to `threads` threads, in batches of records.
//  * grow(points): called on the calling thread while no chunk is being decoded, before the
//    chunks that end at point `points` are decoded; the caller sizes its output to hold them.
//    The output grows in waves (at most doubling), from `first_wave_points` on, so that a header
//    that lies about its point count costs memory only as fast as real chunks decode.
//  * consume(thread, first_point, records, count): a batch of decoded records of points
//    first_point .. first_point + count - 1; called from the decoding threads, each batch once.
// A table without chunk offsets (ChunkTable::sequential) is decoded on one thread, each chunk
// starting where the previous one ended. `layers` as for ChunkDecoder. Throws InputError (the
// first error of any thread).
using GrowFn = std::function<void(std::uint64_t points)>;
using ConsumeFn = std::function<void(int thread, std::uint64_t first_point,
                                     const std::uint8_t* records, std::uint32_t count)>;
void DecodeChunks(const LaszipInfo& info, const ChunkTable& table,
                  std::span<const std::uint8_t> file, int threads, std::uint64_t first_wave_points,
                  const GrowFn& grow, const ConsumeFn& consume, const std::string& where,
                  std::uint32_t layers = kLayersAll);

}  // namespace autotour::io::laz
