#pragma once

// Decoders of the pointwise LASzip items (LAS 1.0-1.3 point formats 0-3), versions 1 and 2:
// POINT10 (the 20 core bytes), GPSTIME11 (8), RGB12 (6) and BYTE (extra bytes). Each decodes one
// item of the next point from the shared arithmetic decoder, predicting it from the previous
// point's item (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013:
// x and y from the median of the last differences in the same return context, z from the last z
// of the same return level, GPS time from the last time difference times a small multiplier,
// colour bytes from the change of the red bytes). The per-version details follow LASzip's
// lasreaditemcompressed_v1/v2.cpp, which define the format.
//
// A chunk starts with Init(first point's bytes, as stored raw) and fresh models.

#include <cstdint>
#include <memory>

#include "autotour/io/laz/arithmetic_decoder.h"
#include "autotour/io/laz/laszip_vlr.h"

namespace autotour::io::laz {

class ItemDecoder {
 public:
  virtual ~ItemDecoder() = default;
  // Starts a chunk whose first point's item is `first` (size() bytes).
  virtual void Init(const std::uint8_t* first) = 0;
  // Decodes the next point's item into `item` (size() bytes).
  virtual void Decode(std::uint8_t* item) = 0;
};

// The decoder of `item` reading from `dec` (which must outlive it). `item` must have passed
// CheckItems() as a pointwise item.
std::unique_ptr<ItemDecoder> MakePointwiseItemDecoder(const LaszipItem& item,
                                                      ArithmeticDecoder* dec);

}  // namespace autotour::io::laz
