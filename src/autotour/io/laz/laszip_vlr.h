#pragma once

// The LASzip VLR and chunk table: how a LAZ file says what it compressed and where its chunks
// are. Layout (LASzip's laszip.hpp / laszip.cpp, the de-facto specification of LAZ; the VLR has
// user id "laszip encoded", record id 22204), little endian:
//   u16 compressor   0 none, 1 pointwise, 2 pointwise chunked, 3 layered chunked (LAS 1.4 items)
//   u16 coder        0 arithmetic (the only one)
//   u8  version major, u8 version minor, u16 revision   of the LASzip that wrote the file
//   u32 options      (unused by the decoder)
//   u32 chunk size   points per chunk; 0xFFFFFFFF: variable, the chunk table gives each count
//   i64 number of special EVLRs, i64 offset of special EVLRs   (-1 / unused)
//   u16 item count, then per item: u16 type, u16 size (bytes), u16 version
// The items, in order, make up one point record: their sizes sum to the LAS record length.
//
// Chunked files (compressor 2, 3) start the point data with an i64: the byte offset of the chunk
// table (-1 when the writer could not seek back: then the offset is the file's last 8 bytes). The
// chunk table: u32 version (0), u32 chunk count, then, arithmetic-coded with an
// IntegerDecompressor(32 bits, 2 contexts) predicting each value from the previous one, per
// chunk its point count (context 0, variable chunks only) and its byte size (context 1). The
// first chunk starts right after the i64. Pointwise files (compressor 1, LASzip 1.x) have no
// table: one stream of all points starts at the point data.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace autotour::io::laz {

// LASzip's item types (LASitem::Type).
enum class ItemType : std::uint16_t {
  kByte = 0,  // extra bytes (LAS 1.0-1.3)
  kShort = 1,
  kInt = 2,
  kLong = 3,
  kFloat = 4,
  kDouble = 5,
  kPoint10 = 6,    // the 20 core bytes of PDRF 0-5
  kGpsTime11 = 7,  // the 8-byte GPS time of PDRF 1, 3, 4, 5
  kRgb12 = 8,      // the 6-byte R, G, B of PDRF 2, 3, 5
  kWavePacket13 = 9,
  kPoint14 = 10,   // the 30 core bytes of PDRF 6-10 (with GPS time)
  kRgb14 = 11,     // R, G, B of PDRF 7, 10
  kRgbNir14 = 12,  // R, G, B, NIR of PDRF 8, 10
  kWavePacket14 = 13,
  kByte14 = 14,  // extra bytes (LAS 1.4 layered)
};

enum class Compressor : std::uint16_t {
  kNone = 0,
  kPointwise = 1,
  kPointwiseChunked = 2,
  kLayeredChunked = 3,
};

struct LaszipItem {
  ItemType type;
  std::uint16_t size;     // bytes of the record it covers
  std::uint16_t version;  // 1, 2 (pointwise) or 3, 4 (layered)
};

// The chunk size that means "variable": each chunk's point count is in the chunk table.
inline constexpr std::uint32_t kVariableChunkSize = 0xFFFFFFFFu;

// The parsed LASzip VLR.
struct LaszipInfo {
  Compressor compressor = Compressor::kNone;
  std::uint16_t coder = 0;
  int version_major = 0, version_minor = 0, revision = 0;
  std::uint32_t options = 0;
  std::uint32_t chunk_size = 0;  // kVariableChunkSize for variable chunks
  std::vector<LaszipItem> items;

  // Bytes of one point record: the sum of the item sizes.
  std::size_t point_size() const;
  bool variable_chunks() const { return chunk_size == kVariableChunkSize; }
  // "LASzip 2.2r0, pointwise chunked": the writer and the compressor, for info.format.
  std::string Describe() const;
};

// Parses the payload of the LASzip VLR (user "laszip encoded", record 22204). Throws InputError
// (with `where`) when it is short, lists no items or an unknown compressor or coder.
LaszipInfo ParseLaszipVlr(std::span<const std::uint8_t> payload, const std::string& where);

// Checks that the items are what LAS point data record format `pdrf` with `record_length`-byte
// records needs and that this decoder knows them (pointwise items of version 1 and 2, layered
// items of version 3 and 4), their sizes summing to the record length. Throws InputError.
void CheckItems(const LaszipInfo& info, int pdrf, std::size_t record_length,
                const std::string& where);

// One chunk of the point data: `bytes` bytes at byte `offset` of the file, holding `count`
// points, the first of which is point `first_point` of the file.
struct Chunk {
  std::uint64_t offset = 0;
  std::uint64_t bytes = 0;
  std::uint64_t first_point = 0;
  std::uint32_t count = 0;
};

// Where the chunks are.
struct ChunkTable {
  std::vector<Chunk> chunks;
  // No usable chunk table (the writer was interrupted before writing it, LASzip's "missing chunk
  // table"): only the first chunk's offset is known, each `bytes` runs to the end of the point
  // data, and every following chunk starts where the decoder stopped reading the previous one,
  // so the chunks must be decoded in order.
  bool sequential = false;
  // Whether each chunk's `bytes` is its exact size (from the table), so that a decoder stopping
  // elsewhere proves corruption. Not for a pointwise stream (it runs to the end of the point
  // data, which may hold padding) nor without a table.
  bool exact_sizes = true;
  std::string warning;  // why the table was not used ("" when it was)
};

// Builds the chunk list of the point data [points_begin, points_end) of `file` (points_end: the
// end of the file or the start of the extended VLRs) holding `point_count` points. Reads and
// validates the chunk table against the bytes present before allocating from its counts.
// Throws InputError (with `where`) when the table is truncated or lies (offsets beyond the data,
// chunks that overlap, point counts that do not add up to point_count).
ChunkTable ReadChunkTable(const LaszipInfo& info, std::span<const std::uint8_t> file,
                          std::size_t points_begin, std::size_t points_end,
                          std::uint64_t point_count, const std::string& where);

}  // namespace autotour::io::laz
