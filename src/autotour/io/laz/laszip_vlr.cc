#include "autotour/io/laz/laszip_vlr.h"

#include <fmt/format.h>

#include <array>
#include <limits>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"
#include "autotour/io/laz/arithmetic_decoder.h"
#include "autotour/io/laz/integer_decompressor.h"

namespace autotour::io::laz {
namespace {

// Bytes of the VLR payload before the item list, and per item.
constexpr std::size_t kVlrFixedSize = 34;
constexpr std::size_t kVlrItemSize = 6;

const char* ItemName(ItemType t) {
  switch (t) {
    case ItemType::kByte: return "BYTE";
    case ItemType::kShort: return "SHORT";
    case ItemType::kInt: return "INT";
    case ItemType::kLong: return "LONG";
    case ItemType::kFloat: return "FLOAT";
    case ItemType::kDouble: return "DOUBLE";
    case ItemType::kPoint10: return "POINT10";
    case ItemType::kGpsTime11: return "GPSTIME11";
    case ItemType::kRgb12: return "RGB12";
    case ItemType::kWavePacket13: return "WAVEPACKET13";
    case ItemType::kPoint14: return "POINT14";
    case ItemType::kRgb14: return "RGB14";
    case ItemType::kRgbNir14: return "RGBNIR14";
    case ItemType::kWavePacket14: return "WAVEPACKET14";
    case ItemType::kByte14: return "BYTE14";
  }
  return "unknown";
}

std::string ItemLabel(const LaszipItem& item) {
  return fmt::format("{} (type {}, {} bytes, version {})", ItemName(item.type),
                     static_cast<int>(item.type), item.size, item.version);
}

}  // namespace

std::size_t LaszipInfo::point_size() const {
  std::size_t size = 0;
  for (const LaszipItem& item : items) size += item.size;
  return size;
}

std::string LaszipInfo::Describe() const {
  static constexpr std::array<const char*, 4> kNames = {"uncompressed", "pointwise",
                                                        "pointwise chunked", "layered chunked"};
  const auto c = static_cast<std::size_t>(compressor);
  return fmt::format("LASzip {}.{}r{}, {}", version_major, version_minor, revision,
                     c < kNames.size() ? kNames[c] : "unknown");
}

LaszipInfo ParseLaszipVlr(std::span<const std::uint8_t> payload, const std::string& where) {
  if (payload.size() < kVlrFixedSize) {
    throw InputError(fmt::format("malformed LASzip VLR: {} bytes, at least {} expected",
                                 payload.size(), kVlrFixedSize),
                     where);
  }
  const std::uint8_t* d = payload.data();
  LaszipInfo info;
  const std::uint16_t compressor = LoadLE<std::uint16_t>(d);
  info.coder = LoadLE<std::uint16_t>(d + 2);
  info.version_major = d[4];
  info.version_minor = d[5];
  info.revision = LoadLE<std::uint16_t>(d + 6);
  info.options = LoadLE<std::uint32_t>(d + 8);
  info.chunk_size = LoadLE<std::uint32_t>(d + 12);
  // d + 16, d + 24: special EVLR count and offset, unused by LASzip's own reader.
  const std::size_t item_count = LoadLE<std::uint16_t>(d + 32);
  if (compressor < 1 || compressor > 3) {
    throw InputError(fmt::format("unsupported LASzip compressor {} (1 pointwise, 2 pointwise "
                                 "chunked, 3 layered chunked exist)",
                                 compressor),
                     where);
  }
  info.compressor = static_cast<Compressor>(compressor);
  if (info.coder != 0) {
    throw InputError(
        fmt::format("unsupported LASzip coder {} (only 0, arithmetic, exists)", info.coder), where);
  }
  if (item_count == 0) throw InputError("malformed LASzip VLR: no items", where);
  if ((payload.size() - kVlrFixedSize) / kVlrItemSize < item_count) {
    throw InputError(
        fmt::format("malformed LASzip VLR: {} items declared, {} bytes hold {}", item_count,
                    payload.size(), (payload.size() - kVlrFixedSize) / kVlrItemSize),
        where);
  }
  for (std::size_t i = 0; i < item_count; ++i) {
    const std::uint8_t* p = d + kVlrFixedSize + kVlrItemSize * i;
    info.items.push_back({static_cast<ItemType>(LoadLE<std::uint16_t>(p)),
                          LoadLE<std::uint16_t>(p + 2), LoadLE<std::uint16_t>(p + 4)});
  }
  // LASzip reads a chunk size of 0 in a chunked file as its default, variable chunks.
  if (info.compressor != Compressor::kPointwise && info.chunk_size == 0) {
    info.chunk_size = kVariableChunkSize;
  }
  return info;
}

void CheckItems(const LaszipInfo& info, int pdrf, std::size_t record_length,
                const std::string& where) {
  const bool layered = info.compressor == Compressor::kLayeredChunked;
  // The items each point data record format is made of, before any extra bytes.
  std::vector<ItemType> expected;
  switch (pdrf) {
    case 0: expected = {ItemType::kPoint10}; break;
    case 1: expected = {ItemType::kPoint10, ItemType::kGpsTime11}; break;
    case 2: expected = {ItemType::kPoint10, ItemType::kRgb12}; break;
    case 3: expected = {ItemType::kPoint10, ItemType::kGpsTime11, ItemType::kRgb12}; break;
    case 6: expected = {ItemType::kPoint14}; break;
    case 7: expected = {ItemType::kPoint14, ItemType::kRgb14}; break;
    case 8: expected = {ItemType::kPoint14, ItemType::kRgbNir14}; break;
    default:
      throw InputError(fmt::format("LAZ with point data record format {} is not supported "
                                   "(formats 0-3 and 6-8: wave packets are not decoded)",
                                   pdrf),
                       where);
  }
  if (layered != (pdrf >= 6)) {
    throw InputError(fmt::format("LAZ point data record format {} with the {} compressor: "
                                 "formats 0-5 are compressed pointwise, 6-10 layered",
                                 pdrf, layered ? "layered" : "pointwise"),
                     where);
  }
  if (info.items.size() < expected.size()) {
    throw InputError(fmt::format("LASzip VLR lists {} items, point data record format {} needs {}",
                                 info.items.size(), pdrf, expected.size()),
                     where);
  }
  for (std::size_t i = 0; i < info.items.size(); ++i) {
    const LaszipItem& item = info.items[i];
    const ItemType want =
        i < expected.size() ? expected[i] : (layered ? ItemType::kByte14 : ItemType::kByte);
    if (item.type != want) {
      throw InputError(fmt::format("LASzip item {} is {}, {} expected for point data record "
                                   "format {}",
                                   i, ItemLabel(item), ItemName(want), pdrf),
                       where);
    }
    std::size_t size = 0;
    switch (item.type) {
      case ItemType::kPoint10: size = 20; break;
      case ItemType::kGpsTime11: size = 8; break;
      case ItemType::kRgb12: size = 6; break;
      case ItemType::kPoint14: size = 30; break;
      case ItemType::kRgb14: size = 6; break;
      case ItemType::kRgbNir14: size = 8; break;
      default: size = item.size; break;  // extra bytes: any count
    }
    if (item.size != size || size == 0) {
      throw InputError(fmt::format("malformed LASzip item {}: {} bytes expected", ItemLabel(item),
                                   size == 0 ? std::string("at least 1") : std::to_string(size)),
                       where);
    }
    const bool known = layered ? (item.version == 3 || item.version == 4)
                               : (item.version == 1 || item.version == 2);
    if (!known) {
      throw InputError(fmt::format("unsupported LASzip item {} (versions {} are decoded)",
                                   ItemLabel(item), layered ? "3 and 4" : "1 and 2"),
                       where);
    }
  }
  if (info.point_size() != record_length) {
    throw InputError(fmt::format("LASzip items cover {} bytes, the LAS point record has {}",
                                 info.point_size(), record_length),
                     where);
  }
}

ChunkTable ReadChunkTable(const LaszipInfo& info, std::span<const std::uint8_t> file,
                          std::size_t points_begin, std::size_t points_end,
                          std::uint64_t point_count, const std::string& where) {
  AT_CHECK(points_begin <= points_end && points_end <= file.size());
  ChunkTable table;
  if (point_count == 0) return table;
  const std::size_t point_size = info.point_size();
  if (info.compressor == Compressor::kPointwise) {
    // LASzip 1.x: one stream of all points, no chunk table.
    if (point_count > std::numeric_limits<std::uint32_t>::max()) {
      throw InputError(fmt::format("LAZ without chunks holds at most 2^32 - 1 points, the header "
                                   "declares {}",
                                   point_count),
                       where);
    }
    table.chunks.push_back(
        {points_begin, points_end - points_begin, 0, static_cast<std::uint32_t>(point_count)});
    return table;
  }

  if (points_end - points_begin < 8) {
    throw InputError(fmt::format("truncated LAZ file: the point data at byte {} has {} bytes, no "
                                 "room for the 8-byte chunk table offset",
                                 points_begin, points_end - points_begin),
                     where);
  }
  const std::size_t chunks_begin = points_begin + 8;
  std::int64_t table_offset = LoadLE<std::int64_t>(file.data() + points_begin);
  if (table_offset == -1 && file.size() >= 8) {
    // The writer could not seek back: it appended the offset as the file's last 8 bytes.
    table_offset = LoadLE<std::int64_t>(file.data() + file.size() - 8);
  }

  // Chunks of a fixed size: their count follows from the point count.
  const bool variable = info.variable_chunks();
  const std::uint64_t fixed_chunks =
      variable ? 0 : (point_count + info.chunk_size - 1) / info.chunk_size;
  auto sequential = [&](std::string why) {
    // LASzip's reading without a table: decode the chunks one after the other.
    if (variable) {
      throw InputError(fmt::format("LAZ with variable chunks has no usable chunk table: {}", why),
                       where);
    }
    if (fixed_chunks > (points_end - chunks_begin) / (point_size + 4) + 1) {
      throw InputError(fmt::format("LAZ header declares {} points in {} chunks, the {} bytes of "
                                   "point data cannot hold them",
                                   point_count, fixed_chunks, points_end - chunks_begin),
                       where);
    }
    table.sequential = true;
    table.exact_sizes = false;
    table.warning = std::move(why);
    for (std::uint64_t i = 0; i < fixed_chunks; ++i) {
      const std::uint64_t first = i * info.chunk_size;
      table.chunks.push_back({i == 0 ? chunks_begin : 0, points_end - chunks_begin, first,
                              static_cast<std::uint32_t>(
                                  std::min<std::uint64_t>(info.chunk_size, point_count - first))});
    }
    return table;
  };

  if (table_offset == static_cast<std::int64_t>(points_begin)) {
    return sequential("the writer was interrupted before writing the chunk table");
  }
  if (table_offset < static_cast<std::int64_t>(chunks_begin) ||
      static_cast<std::uint64_t>(table_offset) > file.size() - 8) {
    if (table_offset > 0 && static_cast<std::uint64_t>(table_offset) >= file.size()) {
      throw InputError(fmt::format("truncated LAZ file: the chunk table at byte {} lies beyond "
                                   "the file's {} bytes",
                                   table_offset, file.size()),
                       where);
    }
    throw InputError(fmt::format("corrupt LAZ chunk table offset {} (the chunks start at byte {}, "
                                 "the file has {} bytes)",
                                 table_offset, chunks_begin, file.size()),
                     where);
  }
  const std::size_t table_at = static_cast<std::size_t>(table_offset);
  const std::uint32_t version = LoadLE<std::uint32_t>(file.data() + table_at);
  const std::uint32_t count = LoadLE<std::uint32_t>(file.data() + table_at + 4);
  if (version != 0) {
    throw InputError(fmt::format("unsupported LAZ chunk table version {} at byte {} (0 exists)",
                                 version, table_at),
                     where);
  }
  // Every chunk holds >= 1 point and starts with its first point uncompressed, so the count is
  // bounded by the points and by the bytes before the table: check before allocating.
  const std::uint64_t room = (table_at - chunks_begin) / point_size;
  if (count == 0 || count > point_count || count > room || (!variable && count != fixed_chunks)) {
    throw InputError(
        fmt::format("corrupt LAZ chunk table: {} chunks listed for {} points{} in {} bytes", count,
                    point_count,
                    variable
                        ? std::string()
                        : fmt::format(" ({} chunks of {} expected)", fixed_chunks, info.chunk_size),
                    table_at - chunks_begin),
        where);
  }
  ArithmeticDecoder dec(file.subspan(table_at + 8));
  IntegerDecompressor ic(&dec, 32, 2);
  table.chunks.resize(count);
  std::uint32_t last_count = 0, last_bytes = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (variable) {
      last_count =
          static_cast<std::uint32_t>(ic.Decompress(static_cast<std::int32_t>(last_count), 0));
    }
    last_bytes =
        static_cast<std::uint32_t>(ic.Decompress(static_cast<std::int32_t>(last_bytes), 1));
    table.chunks[i].count = variable ? last_count : 0;
    table.chunks[i].bytes = last_bytes;
  }
  if (dec.overrun() > 0) {
    throw InputError(fmt::format("truncated LAZ chunk table at byte {}: {} chunks listed, the "
                                 "file ends inside the list",
                                 table_at, count),
                     where);
  }
  std::uint64_t offset = chunks_begin, first = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    Chunk& c = table.chunks[i];
    if (!variable) {
      c.count =
          static_cast<std::uint32_t>(std::min<std::uint64_t>(info.chunk_size, point_count - first));
    }
    if (c.count == 0 || c.bytes < point_size || c.bytes > table_at - offset ||
        point_count - first < c.count) {
      throw InputError(
          fmt::format("corrupt LAZ chunk table: chunk {} of {} ({} points, {} bytes "
                      "at byte {}) does not fit the {} points and the chunks' {} "
                      "bytes",
                      i, count, c.count, c.bytes, offset, point_count, table_at - chunks_begin),
          where);
    }
    c.offset = offset;
    c.first_point = first;
    offset += c.bytes;
    first += c.count;
  }
  if (first != point_count) {
    throw InputError(fmt::format("corrupt LAZ chunk table: its {} chunks hold {} points, the "
                                 "header declares {}",
                                 count, first, point_count),
                     where);
  }
  return table;
}

}  // namespace autotour::io::laz
