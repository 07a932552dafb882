#pragma once

// The XML section of an E57 file (ASTM E2807-11, sections 8-9): the element tree that describes
// the file's 3D scans (`/data3D`, a Vector of Structures) and images (`/images2D`). Only what a
// reader of coloured points needs is kept: per scan its name, guid, pose and the CompressedVector
// of its points (binary section offset, record count and the record prototype, whose terminal
// fields are the bytestreams of the binary section, in depth-first order, E2807 section 9.9).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace autotour::io::e57 {

enum class FieldType { kInteger, kScaledInteger, kFloat };

// One terminal field of a point record (a bytestream of the binary section).
struct Field {
  std::string name;  // the element name, e.g. "cartesianX" (with its namespace prefix, if any)
  FieldType type = FieldType::kInteger;
  // Integer and ScaledInteger: the stored integer lies in [minimum, maximum] and is packed as
  // (value - minimum) in `bits` = ceil(log2(maximum - minimum + 1)) bits (E2807 9.10.2).
  std::int64_t minimum = 0;
  std::int64_t maximum = 0;
  double scale = 1.0;  // ScaledInteger: value = stored * scale + offset
  double offset = 0.0;
  // Float: precision single (32-bit IEEE) or double (64-bit); the declared bounds (infinite when
  // absent), used for colour fields without colorLimits.
  bool single = false;
  double float_minimum = 0.0;
  double float_maximum = 0.0;
  int bits = 0;  // bits per record in the bytestream (0 for a constant Integer)

  // The field's value range in its own units (after scale and offset), for colour and intensity
  // scaling when the scan declares no limits; nullopt when unbounded.
  std::optional<std::array<double, 2>> Range() const;
};

struct Pose {
  std::array<double, 4> rotation_wxyz = {1, 0, 0, 0};  // unit quaternion, world_from_scan
  std::array<double, 3> translation = {0, 0, 0};
};

// One `/data3D/N` entry.
struct ScanDescription {
  std::string name;
  std::string guid;
  Pose pose;                       // the identity when the scan has none
  std::uint64_t file_offset = 0;   // physical offset of the CompressedVector's binary section
  std::uint64_t record_count = 0;  // records declared by the CompressedVector
  std::vector<Field> fields;       // the prototype's terminal fields, in bytestream order
  // colorLimits / intensityLimits (E2807 tables 23 and 24), when declared with max > min.
  std::optional<std::array<double, 2>> color_limits[3];
  std::optional<std::array<double, 2>> intensity_limits;

  int FieldIndex(std::string_view name) const;  // -1 when absent
};

struct Document {
  std::vector<ScanDescription> scans;
  std::size_t images = 0;  // entries of /images2D
};

// Parses the XML section; throws InputError (with `path` as where) on malformed XML, a missing
// or ill-typed element the reader needs, or a field type it cannot decode (String).
Document ParseXml(std::string_view xml, const std::string& path);

}  // namespace autotour::io::e57
