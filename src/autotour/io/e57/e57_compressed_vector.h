#pragma once

// Decoding of a CompressedVector binary section (ASTM E2807-11, "CompressedVector binary
// section"): a 32-byte section header, then packets in the logical byte stream. Data packets
// carry one buffer per bytestream (one bytestream per terminal field of the prototype); index
// and empty packets carry nothing a sequential reader needs and are skipped. Each bytestream is
// the bit-packed sequence of its field's values ("bitPackCodec", the only codec the standard
// defines): Integer and ScaledInteger as (value - minimum) in ceil(log2(max - min + 1)) bits, Float
// as 32- or 64-bit IEEE 754, least significant bit first; a record's values can sit in different
// packets, since each bytestream advances at its own pace.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "autotour/io/e57/e57_pages.h"
#include "autotour/io/e57/e57_xml.h"

namespace autotour::io::e57 {

class CompressedVectorReader {
 public:
  // Reads and checks the section header of `scan`'s points (an InputError names the scan and
  // what is wrong). `label` names the scan in errors, e.g. "scan 0 ('station 1')".
  CompressedVectorReader(const PagedFile& file, const ScanDescription& scan, std::string label);

  // Decodes the next records, at most `max`: for every field i with columns[i] != nullptr, its
  // values (after scale and offset) go to columns[i][0..n); the other fields' bits are skipped.
  // Returns n, 0 once all record_count records are read. Throws InputError when the section
  // ends first or a packet is malformed.
  std::size_t Next(std::size_t max, const std::vector<double*>& columns);

  std::uint64_t records_left() const { return records_left_; }
  // The section's logical byte range [begin, end) (no two scans may share bytes of it).
  std::uint64_t section_begin() const { return section_begin_; }
  std::uint64_t section_end() const { return section_end_; }

 private:
  // A field's bytestream: the bytes received so far (with kPadding zero bytes after `size`, so
  // that a 64-bit load at any bit position stays inside) and the bits consumed.
  struct Stream {
    std::vector<std::uint8_t> bytes;
    std::size_t size = 0;
    std::uint64_t bit = 0;
  };
  static constexpr std::size_t kPadding = 16;

  void ReadPacket();  // appends the next data packet's buffers to the streams
  [[noreturn]] void Fail(const std::string& what) const;
  void Decode(std::size_t field, std::size_t n, double* out);

  const PagedFile& file_;
  const ScanDescription& scan_;
  std::string label_;
  std::uint64_t section_begin_ = 0;  // logical offset of the section header
  std::uint64_t section_end_ = 0;    // logical offset just past the section
  std::uint64_t next_packet_ = 0;    // logical offset of the next packet to read
  std::uint64_t records_left_ = 0;
  std::vector<Stream> streams_;
  std::vector<std::uint8_t> packet_;  // the current packet's bytes
};

}  // namespace autotour::io::e57
