#pragma once

// The per-format readers behind ReadScan() and ReadScanFromBytes() (internal to io; the fuzz
// targets in fuzz/ call them directly). Each one parses the whole input into builder->scan():
// points, and info.format / declared_points / has_color / color_bits / color_source. When the file
// has no colour, a reader that finds an intensity puts one value per *kept* point into `intensity`
// (for the grey fallback); otherwise it leaves it empty and the height ramp is used. Errors are
// InputError with the path as `where`.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "autotour/io/cloud_builder.h"

namespace autotour::io {

// The whole input of a reader: its bytes (a mapped file or a buffer in memory, not owned) and the
// name it is reported under (the path, or a label for in-memory input). Readers never read past
// size() and never assume a terminating NUL.
class InputBytes {
 public:
  InputBytes(std::span<const std::uint8_t> bytes, std::string path)
      : bytes_(bytes), path_(std::move(path)) {}
  std::span<const std::uint8_t> bytes() const { return bytes_; }
  const char* chars() const { return reinterpret_cast<const char*>(bytes_.data()); }
  std::size_t size() const { return bytes_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::span<const std::uint8_t> bytes_;
  std::string path_;
};

void ReadPly(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity);
void ReadPcd(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity);
void ReadLas(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity);
void ReadText(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity);

// The point records of a LAZ file decoded back to the uncompressed LAS layout (header record
// length each, in file order): what ReadLas converts. For the tests (which compare them with the
// uncompressed twin byte for byte) and the benchmark. Throws InputError.
std::vector<std::uint8_t> DecodeLazRecords(const InputBytes& file);

// Helpers shared by the readers.
// 16-bit colour channels hold either 8-bit values (max <= 255, common in LAS) or full 16-bit
// values; returns the right shift (0 or 8) that maps them to 8 bits.
inline int ColorShiftFor16Bit(unsigned max_value) { return max_value <= 255 ? 0 : 8; }

}  // namespace autotour::io
