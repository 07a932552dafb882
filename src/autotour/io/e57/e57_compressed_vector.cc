#include "autotour/io/e57/e57_compressed_vector.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstring>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"

namespace autotour::io::e57 {
namespace {

constexpr std::size_t kSectionHeaderSize = 32;
constexpr std::uint8_t kCompressedVectorSectionId = 1;
constexpr std::uint8_t kIndexPacket = 0, kDataPacket = 1, kEmptyPacket = 2;
constexpr std::size_t kPacketHeaderSize = 4;      // type, flags, uint16 length - 1
constexpr std::size_t kDataPacketHeaderSize = 6;  // + uint16 bytestream count

// The w-bit value (w <= 64) at bit position `bit` of a least-significant-bit-first stream. Reads
// up to 9 bytes from bit / 8 on: the stream keeps zero padding after its data for this.
inline std::uint64_t ExtractBits(const std::uint8_t* bytes, std::uint64_t bit, int w) {
  const std::uint8_t* p = bytes + (bit >> 3);
  const int s = static_cast<int>(bit & 7);
  std::uint64_t v = LoadLE<std::uint64_t>(p) >> s;
  if (s != 0 && w > 64 - s) v |= static_cast<std::uint64_t>(p[8]) << (64 - s);
  return w == 64 ? v : v & ((std::uint64_t{1} << w) - 1);
}

}  // namespace

CompressedVectorReader::CompressedVectorReader(const PagedFile& file, const ScanDescription& scan,
                                               std::string label)
    : file_(file), scan_(scan), label_(std::move(label)), records_left_(scan.record_count) {
  streams_.resize(scan.fields.size());
  for (Stream& s : streams_) s.bytes.assign(kPadding, 0);
  const std::uint64_t start =
      file.LogicalFromPhysical(scan.file_offset, "the binary section of " + label_);
  std::uint8_t h[kSectionHeaderSize];
  file.Read(start, kSectionHeaderSize, h, "the CompressedVector header of " + label_);
  if (h[0] != kCompressedVectorSectionId) {
    Fail(fmt::format("invalid CompressedVector header at byte {}: section id {}, {} expected",
                     scan.file_offset, h[0], kCompressedVectorSectionId));
  }
  const std::uint64_t length = LoadLE<std::uint64_t>(h + 8);
  const std::uint64_t data_physical = LoadLE<std::uint64_t>(h + 16);
  if (length < kSectionHeaderSize || length > file.logical_size() - start) {
    Fail(
        fmt::format("invalid CompressedVector header at byte {}: section length {} does not fit "
                    "in the file",
                    scan.file_offset, length));
  }
  section_begin_ = start;
  section_end_ = start + length;
  if (records_left_ == 0) return;
  next_packet_ = file.LogicalFromPhysical(data_physical, "the data packets of " + label_);
  if (next_packet_ < start + kSectionHeaderSize || next_packet_ >= section_end_) {
    Fail(
        fmt::format("invalid CompressedVector header at byte {}: its data offset {} lies outside "
                    "the section",
                    scan.file_offset, data_physical));
  }
  // Every record takes the sum of the fields' bits, so the section's bytes bound the record
  // count: checked before anything is sized from it.
  std::uint64_t record_bits = 0;
  for (const Field& f : scan.fields) record_bits += static_cast<std::uint64_t>(f.bits);
  if (record_bits == 0) {
    Fail(fmt::format("{} records of constant fields only (0 bits each) are not supported",
                     records_left_));
  }
  const std::uint64_t holds = (section_end_ - next_packet_) * 8 / record_bits;
  if (records_left_ > holds) {
    Fail(fmt::format("declares {} records of {} bits, its {}-byte section holds at most {}",
                     records_left_, record_bits, section_end_ - next_packet_, holds));
  }
}

void CompressedVectorReader::Fail(const std::string& what) const {
  throw InputError("E57 " + label_ + ": " + what, file_.path());
}

void CompressedVectorReader::ReadPacket() {
  // Drop what was consumed, so that a stream holds at most about one packet beyond its records.
  for (Stream& s : streams_) {
    const std::size_t drop = static_cast<std::size_t>(s.bit >> 3);
    if (drop == 0) continue;
    std::memmove(s.bytes.data(), s.bytes.data() + drop, s.size - drop + kPadding);
    s.size -= drop;
    s.bit -= drop * 8;
  }
  for (;;) {
    if (section_end_ - next_packet_ < kPacketHeaderSize) {
      Fail(fmt::format("its CompressedVector ends with {} of its {} records missing", records_left_,
                       scan_.record_count));
    }
    std::uint8_t h[kPacketHeaderSize];
    file_.Read(next_packet_, kPacketHeaderSize, h, "a packet header of " + label_);
    const std::size_t length = std::size_t{LoadLE<std::uint16_t>(h + 2)} + 1;
    if (length < kPacketHeaderSize || length > section_end_ - next_packet_) {
      Fail(fmt::format("the packet at logical byte {} ({} bytes) overruns its section",
                       next_packet_, length));
    }
    if (h[0] == kIndexPacket || h[0] == kEmptyPacket) {
      next_packet_ += length;
      continue;
    }
    if (h[0] != kDataPacket) {
      Fail(fmt::format("the packet at logical byte {} has unknown type {}", next_packet_, h[0]));
    }
    packet_.resize(length);
    file_.Read(next_packet_, length, packet_.data(), "a data packet of " + label_);
    const std::size_t count = length >= kDataPacketHeaderSize
                                  ? LoadLE<std::uint16_t>(packet_.data() + 4)
                                  : std::size_t{0};
    if (length < kDataPacketHeaderSize || count != streams_.size()) {
      Fail(
          fmt::format("the data packet at logical byte {} has {} bytestreams, the prototype {} "
                      "fields",
                      next_packet_, count, streams_.size()));
    }
    const std::size_t header = kDataPacketHeaderSize + 2 * count;
    std::size_t total = 0;
    if (header <= length) {
      for (std::size_t i = 0; i < count; ++i) {
        total += LoadLE<std::uint16_t>(packet_.data() + kDataPacketHeaderSize + 2 * i);
      }
    }
    if (header > length || total > length - header) {
      Fail(fmt::format("the data packet at logical byte {} declares more bytes than its {}",
                       next_packet_, length));
    }
    const std::uint8_t* data = packet_.data() + header;
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t n = LoadLE<std::uint16_t>(packet_.data() + kDataPacketHeaderSize + 2 * i);
      Stream& s = streams_[i];
      s.bytes.resize(s.size + n + kPadding);
      std::memcpy(s.bytes.data() + s.size, data, n);
      std::fill(s.bytes.begin() + static_cast<std::ptrdiff_t>(s.size + n), s.bytes.end(), 0);
      s.size += n;
      data += n;
    }
    next_packet_ += length;
    return;
  }
}

void CompressedVectorReader::Decode(std::size_t field, std::size_t n, double* out) {
  const Field& f = scan_.fields[field];
  Stream& s = streams_[field];
  const std::uint8_t* b = s.bytes.data();
  const int w = f.bits;
  if (f.type == FieldType::kFloat) {
    if ((s.bit & 7) == 0) {  // the usual case: whole values, byte-aligned loads
      const std::uint8_t* p = b + (s.bit >> 3);
      if (f.single) {
        for (std::size_t j = 0; j < n; ++j) out[j] = LoadLE<float>(p + 4 * j);
      } else {
        for (std::size_t j = 0; j < n; ++j) out[j] = LoadLE<double>(p + 8 * j);
      }
    } else {
      for (std::size_t j = 0; j < n; ++j) {
        const std::uint64_t v = ExtractBits(b, s.bit + j * static_cast<std::uint64_t>(w), w);
        out[j] = f.single ? static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(v)))
                          : std::bit_cast<double>(v);
      }
    }
  } else {
    // value = minimum + raw, in wrapping unsigned arithmetic: exact over the whole int64 range.
    const std::uint64_t minimum = static_cast<std::uint64_t>(f.minimum);
    const bool scaled = f.type == FieldType::kScaledInteger;
    const double scale = scaled ? f.scale : 1.0, offset = scaled ? f.offset : 0.0;
    // Byte-aligned 8-, 16- and 32-bit values (colour, intensity, 32-bit scaled coordinates) are
    // loaded whole; any other width goes through ExtractBits.
    auto whole = [&]<typename U>(U) {
      const std::uint8_t* p = b + (s.bit >> 3);
      for (std::size_t j = 0; j < n; ++j) {
        const std::uint64_t raw = LoadLE<U>(p + sizeof(U) * j);
        out[j] = static_cast<double>(static_cast<std::int64_t>(minimum + raw)) * scale + offset;
      }
    };
    if ((s.bit & 7) == 0 && w == 8) {
      whole(std::uint8_t{});
    } else if ((s.bit & 7) == 0 && w == 16) {
      whole(std::uint16_t{});
    } else if ((s.bit & 7) == 0 && w == 32) {
      whole(std::uint32_t{});
    } else {
      std::uint64_t bit = s.bit;
      for (std::size_t j = 0; j < n; ++j, bit += static_cast<std::uint64_t>(w)) {
        const std::uint64_t raw = w == 0 ? 0 : ExtractBits(b, bit, w);
        out[j] = static_cast<double>(static_cast<std::int64_t>(minimum + raw)) * scale + offset;
      }
    }
  }
  s.bit += n * static_cast<std::uint64_t>(w);
}

std::size_t CompressedVectorReader::Next(std::size_t max, const std::vector<double*>& columns) {
  if (records_left_ == 0 || max == 0) return 0;
  for (;;) {
    std::uint64_t n = std::min<std::uint64_t>(records_left_, max);
    for (std::size_t i = 0; i < streams_.size(); ++i) {
      const int w = scan_.fields[i].bits;
      if (w == 0) continue;
      const Stream& s = streams_[i];
      n = std::min<std::uint64_t>(n, (s.size * 8 - s.bit) / static_cast<std::uint64_t>(w));
    }
    if (n > 0) {
      for (std::size_t i = 0; i < streams_.size(); ++i) {
        if (columns[i] != nullptr) {
          Decode(i, n, columns[i]);
        } else {
          streams_[i].bit += n * static_cast<std::uint64_t>(scan_.fields[i].bits);
        }
      }
      records_left_ -= n;
      return n;
    }
    ReadPacket();
  }
}

}  // namespace autotour::io::e57
