#pragma once

// A small E57 writer, for the tests and the benchmark: it builds valid files (pages with their
// CRC-32C, the XML section, one CompressedVector per scan, bit-packed by the rules the reader
// decodes) with the few layouts they need, so that edge cases can be made on demand. It is not
// a general E57 writer: coordinates are Float (single or double), colour is 8-bit Integer, the
// invalid state a 2-bit Integer (not byte-aligned, on purpose).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "autotour/io/e57/e57_xml.h"

namespace autotour::io::e57 {

struct WriterScan {
  std::string name;
  Pose pose;               // written as the scan's pose
  bool spherical = false;  // the columns are range, azimuth, elevation (radians)
  bool single = false;     // Float precision single instead of double
  std::array<std::vector<double>, 3> coordinates;  // x y z (or range azimuth elevation)
  std::vector<std::array<std::uint8_t, 3>> rgb;    // empty: no colour fields
  std::vector<std::uint8_t> invalid_state;         // empty: no invalid-state field
  // Records per data packet (the last one may hold fewer); also the bit-packing boundary test.
  std::size_t records_per_packet = 2000;
};

// The bytes of an E57 file holding `scans` in data3D. An empty and an index packet are written
// around the data packets of every scan, as a reader must skip both.
std::string WriteE57(const std::vector<WriterScan>& scans);

}  // namespace autotour::io::e57
