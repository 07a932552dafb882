#pragma once

// The per-format readers behind ReadScan() (internal to io). Each one parses the whole mapped
// file into builder->scan(): points, and info.format / declared_points / has_color / color_bits /
// color_source. When the file has no colour, a reader that finds an intensity puts one value per
// *kept* point into `intensity` (for the grey fallback); otherwise it leaves it empty and the
// height ramp is used. Errors are InputError with the path as `where`.

#include <vector>

#include "autotour/core/mapped_file.h"
#include "autotour/io/cloud_builder.h"

namespace autotour::io {

void ReadPly(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity);
void ReadPcd(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity);
void ReadLas(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity);
void ReadText(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity);

// Helpers shared by the readers.
// 16-bit colour channels hold either 8-bit values (max <= 255, common in LAS) or full 16-bit
// values; returns the right shift (0 or 8) that maps them to 8 bits.
inline int ColorShiftFor16Bit(unsigned max_value) { return max_value <= 255 ? 0 : 8; }

}  // namespace autotour::io
