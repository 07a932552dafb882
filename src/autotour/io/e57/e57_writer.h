#pragma once

// A small E57 writer, for the tests and the benchmark: it builds valid files (pages with their
// CRC-32C, the XML section, one CompressedVector per scan, bit-packed by the rules the reader
// decodes) with the few layouts they need, so that edge cases can be made on demand. It is not
// a general E57 writer: coordinates are Float (single or double) or ScaledInteger, colour is 8-bit
// Integer, the invalid state a 2-bit Integer (not byte-aligned, on purpose), the intensity a 12-bit
// Integer.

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
  // > 0: the coordinates are ScaledInteger with this scale (offset 0), stored as round(v / scale)
  // in ceil(log2(max - min + 1)) bits between the stored extremes (rarely byte-aligned).
  double scale = 0;
  std::array<std::vector<double>, 3> coordinates;  // x y z (or range azimuth elevation)
  std::vector<std::array<std::uint8_t, 3>> rgb;    // empty: no colour fields
  std::vector<std::uint8_t> invalid_state;         // empty: no invalid-state field
  std::vector<std::uint16_t> intensity;            // empty: none; else Integer 0..4095
  // Records per data packet (the last one may hold fewer); also the bit-packing boundary test.
  std::size_t records_per_packet = 2000;
};

// The bytes of an E57 file holding `scans` in data3D. An empty and an index packet are written
// around the data packets of every scan, as a reader must skip both.
std::string WriteE57(const std::vector<WriterScan>& scans);

}  // namespace autotour::io::e57
