#include "autotour/io/laz/chunk_decoder.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstring>

#include "autotour/core/error.h"
#include "autotour/core/parallel.h"
#include "autotour/io/laz/layered_chunk.h"

namespace autotour::io::laz {
namespace {

// Points decoded per batch: enough to amortise a call, few enough that the batch's records
// (34 bytes each for PDRF 3) stay in the L2 cache while the caller converts them.
constexpr std::uint32_t kBatchPoints = 4096;

}  // namespace

ChunkDecoder::ChunkDecoder(const LaszipInfo& info, std::uint32_t layers)
    : point_size_(info.point_size()) {
  if (info.compressor == Compressor::kLayeredChunked) {
    layered_ = std::make_unique<LayeredChunkDecoder>(info, layers);
    return;
  }
  std::size_t offset = 0;
  for (const LaszipItem& item : info.items) {
    items_.push_back(MakePointwiseItemDecoder(item, &dec_));
    item_offsets_.push_back(offset);
    offset += item.size;
  }
}

void ChunkDecoder::ThrowCorrupt(const std::string& what) const {
  throw InputError(fmt::format("corrupt LAZ chunk {} ({} bytes): {}", index_, bytes_.size(), what),
                   *where_);
}

void ChunkDecoder::Begin(std::span<const std::uint8_t> bytes, std::uint32_t count,
                         std::uint64_t index, const std::string& where) {
  bytes_ = bytes;
  left_ = count;
  first_ = true;
  index_ = index;
  where_ = &where;
  if (layered_) {
    layered_->Begin(bytes, count, where);
    return;
  }
  if (count > 0 && bytes.size() < point_size_ + 4) {
    ThrowCorrupt(fmt::format("its {} points need at least {} bytes", count, point_size_ + 4));
  }
}

void ChunkDecoder::Next(std::uint32_t n, std::uint8_t* records) {
  AT_CHECK(n <= left_);
  left_ -= n;
  if (layered_) {
    layered_->Next(n, records);
    return;
  }
  if (n == 0) return;
  std::uint32_t i = 0;
  if (first_) {
    // The first point is stored raw; it seeds every item's predictor, then the arithmetic
    // stream starts right after it.
    std::memcpy(records, bytes_.data(), point_size_);
    for (std::size_t k = 0; k < items_.size(); ++k) items_[k]->Init(records + item_offsets_[k]);
    dec_.Init(bytes_.subspan(point_size_));
    first_ = false;
    i = 1;
  }
  // A LASzip stream is read exactly to its end, never beyond: an overrun means the chunk is cut
  // short or its bytes are not what the encoder wrote. Checked after every point (a predictable
  // branch), so a cut or garbled chunk stops where its bytes end, not thousands of points later.
  for (; i < n; ++i) {
    std::uint8_t* record = records + i * point_size_;
    for (std::size_t k = 0; k < items_.size(); ++k) items_[k]->Decode(record + item_offsets_[k]);
    if (dec_.overrun() > 0) {
      ThrowCorrupt(fmt::format("the compressed stream ends before its points ({} left)",
                               left_ + (n - i - 1)));
    }
  }
}

std::size_t ChunkDecoder::End() {
  AT_CHECK(left_ == 0);
  if (layered_) return bytes_.size();
  if (first_) return 0;  // an empty chunk
  return point_size_ + dec_.position();
}

void DecodeChunk(const LaszipInfo& info, std::span<const std::uint8_t> chunk, std::uint32_t count,
                 std::uint8_t* records, const std::string& where) {
  ChunkDecoder decoder(info);
  decoder.Begin(chunk, count, 0, where);
  decoder.Next(count, records);
  decoder.End();
}

namespace {

// Throws unless the decoder consumed exactly the chunk's bytes. The encoder pads its stream so
// that the decoder's reads end exactly at the chunk's end: anything else means the bytes are not
// the stream that was written (only checked where the table gives the size).
void CheckConsumed(const ChunkTable& table, std::size_t used, const Chunk& chunk, std::size_t index,
                   const std::string& where) {
  if (table.exact_sizes && used != chunk.bytes) {
    throw InputError(fmt::format("corrupt LAZ chunk {} ({} bytes): its {} points decode from {} "
                                 "bytes",
                                 index, chunk.bytes, chunk.count, used),
                     where);
  }
}

}  // namespace

void DecodeChunks(const LaszipInfo& info, const ChunkTable& table,
                  std::span<const std::uint8_t> file, int threads, std::uint64_t first_wave_points,
                  const GrowFn& grow, const ConsumeFn& consume, const std::string& where,
                  std::uint32_t layers) {
  const std::vector<Chunk>& chunks = table.chunks;
  if (chunks.empty()) return;
  const std::size_t point_size = info.point_size();
  threads = std::max(1, std::min<int>(threads, static_cast<int>(chunks.size())));
  std::vector<std::unique_ptr<ChunkDecoder>> decoders;
  std::vector<std::vector<std::uint8_t>> buffers;
  for (int t = 0; t < threads; ++t) {
    decoders.push_back(std::make_unique<ChunkDecoder>(info, layers));
    buffers.emplace_back(std::size_t{kBatchPoints} * point_size);
  }
  // Points the caller's output holds so far; it at most doubles before each step, and only
  // after the points before it have really decoded.
  std::uint64_t grown = 0;
  auto allowance = [&] { return std::max(grown * 2, first_wave_points); };

  // One chunk on the calling thread, growing the output batch by batch: for a chunk larger than
  // the allowance (a pointwise file is one chunk of all points) and for chunks without offsets.
  // Returns the bytes the chunk occupied.
  auto decode_alone = [&](std::span<const std::uint8_t> bytes, const Chunk& chunk,
                          std::size_t index) {
    ChunkDecoder& decoder = *decoders[0];
    decoder.Begin(bytes, chunk.count, index, where);
    for (std::uint32_t done = 0; done < chunk.count;) {
      const std::uint32_t n = std::min(kBatchPoints, chunk.count - done);
      const std::uint64_t end = chunk.first_point + done + n;
      if (end > grown) {
        grown =
            std::min<std::uint64_t>(chunk.first_point + chunk.count, std::max(end, allowance()));
        grow(grown);
      }
      decoder.Next(n, buffers[0].data());
      consume(0, chunk.first_point + done, buffers[0].data(), n);
      done += n;
    }
    return decoder.End();
  };

  if (table.sequential) {
    // No chunk offsets: each chunk starts where the previous one ended.
    std::uint64_t offset = chunks.front().offset;
    const std::uint64_t end = chunks.front().offset + chunks.front().bytes;
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      if (offset >= end) {
        throw InputError(fmt::format("truncated LAZ file: chunk {} of {} would start at byte {}, "
                                     "the point data ends at {}",
                                     c, chunks.size(), offset, end),
                         where);
      }
      offset += decode_alone(file.subspan(offset, end - offset), chunks[c], c);
    }
    return;
  }

  // Waves of consecutive chunks: the output grows before each (no decode running), then the
  // wave's chunks are shared out dynamically between the threads (chunks differ in cost).
  std::size_t wave_begin = 0;
  while (wave_begin < chunks.size()) {
    const Chunk& head = chunks[wave_begin];
    if (head.first_point + head.count > allowance()) {
      CheckConsumed(table, decode_alone(file.subspan(head.offset, head.bytes), head, wave_begin),
                    head, wave_begin, where);
      ++wave_begin;
      continue;
    }
    std::size_t wave_end = wave_begin;
    while (wave_end < chunks.size() &&
           chunks[wave_end].first_point + chunks[wave_end].count <= allowance()) {
      ++wave_end;
    }
    grown = chunks[wave_end - 1].first_point + chunks[wave_end - 1].count;
    grow(grown);
    std::atomic<std::size_t> next{wave_begin};
    std::atomic<bool> failed{false};
    ParallelChunks(
        static_cast<std::size_t>(threads), threads, [&](std::size_t, std::size_t, int t) {
          ChunkDecoder& decoder = *decoders[t];
          std::uint8_t* records = buffers[t].data();
          try {
            for (std::size_t c = next++; c < wave_end && !failed; c = next++) {
              const Chunk& chunk = chunks[c];
              decoder.Begin(file.subspan(chunk.offset, chunk.bytes), chunk.count, c, where);
              for (std::uint32_t done = 0; done < chunk.count;) {
                const std::uint32_t n = std::min(kBatchPoints, chunk.count - done);
                decoder.Next(n, records);
                consume(t, chunk.first_point + done, records, n);
                done += n;
              }
              CheckConsumed(table, decoder.End(), chunk, c, where);
            }
          } catch (...) {
            failed = true;  // the other threads stop at their next chunk
            throw;
          }
        });
    wave_begin = wave_end;
  }
}

}  // namespace autotour::io::laz
