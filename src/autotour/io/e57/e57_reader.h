#pragma once

// The E57 reader's lower layer, for ReadE57 (readers.h) and for callers that want the points in
// full double precision (the tests compare them with other files exactly): opens the file (pages,
// XML) and decodes one scan at a time into batches of world-coordinate points.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "autotour/io/e57/e57_pages.h"
#include "autotour/io/e57/e57_xml.h"

namespace autotour::io::e57 {

// One batch of a scan's kept points (valid, i.e. invalid state 0), in world coordinates: the
// scan's pose applied (world = R(q) p + t) and spherical coordinates converted.
struct Batch {
  std::size_t size = 0;
  const double* x = nullptr;
  const double* y = nullptr;
  const double* z = nullptr;
  // 8-bit colour, scaled from the declared limits; null when the scan has no colour.
  const std::uint8_t* r = nullptr;
  const std::uint8_t* g = nullptr;
  const std::uint8_t* b = nullptr;
  const float* intensity = nullptr;       // the raw intensity; null when the scan has none
  const std::uint64_t* record = nullptr;  // each point's record index in its scan (for errors)
};

// How a scan's records map to points, from its prototype (Reader::Plan).
struct ScanPlan {
  bool spherical = false;            // sphericalRange/Azimuth/Elevation instead of cartesianX/Y/Z
  std::array<int, 3> coordinates{};  // field indices of x y z, or range azimuth elevation
  int invalid_state = -1;            // cartesianInvalidState or sphericalInvalidState, or -1
  std::array<int, 3> color{-1, -1, -1};
  std::array<std::array<double, 2>, 3> color_limits{};
  bool color_limits_guessed = false;  // neither colorLimits nor field bounds: 0..255 assumed
  int color_bits = 0;                 // 8, 16 or 32 (Float), 0 without colour
  int intensity = -1;
  bool has_color() const { return color[0] >= 0; }
};

class Reader {
 public:
  // Checks the header and page 0, reads and parses the XML section. Throws InputError.
  explicit Reader(const InputBytes& file);

  const Document& document() const { return document_; }
  const PagedFile& pages() const { return pages_; }
  // "scan 1 ('station 2')": how errors and warnings name scan i.
  std::string Label(std::size_t i) const;
  // The fields scan i is read from; throws when it has no coordinates.
  ScanPlan Plan(std::size_t i) const;
  // Decodes scan i, calling `sink` for every batch of kept points. Returns the records dropped
  // for their invalid state (2: no point, 1 in cartesian: a direction only, 1 in spherical: no
  // range). Throws InputError on a malformed binary section.
  std::uint64_t Decode(std::size_t i, const std::function<void(const Batch&)>& sink) const;

 private:
  const InputBytes& file_;
  PagedFile pages_;
  Document document_;
};

}  // namespace autotour::io::e57
