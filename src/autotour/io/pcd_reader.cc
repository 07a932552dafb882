// PCD reader (Point Cloud Library format, v0.5-0.7): DATA ascii, binary and binary_compressed
// (LZF, stored field by field); any field order and extra fields; x/y/z of any numeric type
// (names in any case); colour as a packed `rgb`/`rgba` (bits 0x00RRGGBB in an F4 or U4) or as
// separate red/green/blue fields; intensity for the grey fallback.
//
// NaN coordinates are the missing returns of organised clouds: the builder that ReadScan() gives
// us drops and counts them (info.dropped).

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/io/binary.h"
#include "autotour/io/lzf.h"
#include "autotour/io/readers.h"

namespace autotour::io {
namespace {

// One PCD field as the header declares it.
struct Field {
  std::string name;
  char type = 'F';         // 'I' signed, 'U' unsigned, 'F' floating point
  std::size_t size = 4;    // bytes per value: 1, 2, 4 or 8
  std::size_t count = 1;   // values per point (e.g. 33 for an FPFH histogram)
  std::size_t offset = 0;  // byte offset of the field inside one binary record
  std::size_t column = 0;  // index of its first value in an ascii row
  std::size_t Bytes() const { return size * count; }
};

enum class Data { kAscii, kBinary, kBinaryCompressed };

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0;
  std::uint64_t height = 1;
  std::uint64_t points = 0;
  Data data = Data::kAscii;
  std::size_t record_size = 0;     // bytes per point in binary data (sum of size * count)
  std::size_t values_per_row = 0;  // numbers per point in ascii data (sum of count)
  std::size_t body_offset = 0;     // first byte after the DATA line
  int data_line = 0;               // line number of the DATA line (ascii rows are numbered after)
};

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::optional<std::uint64_t> ParseUint(std::string_view s) {
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

// The keywords of a PCD header; a first line that is none of them means there is no header.
bool IsKeyword(std::string_view k) {
  return k == "VERSION" || k == "FIELDS" || k == "COLUMNS" || k == "SIZE" || k == "TYPE" ||
         k == "COUNT" || k == "WIDTH" || k == "HEIGHT" || k == "VIEWPOINT" || k == "POINTS" ||
         k == "DATA";
}

// Beyond any real scan (10^12 points would be 16 TB of Point); guards the multiplications below.
constexpr std::uint64_t kMaxPoints = 1'000'000'000'000ull;

Header ParseHeader(const InputBytes& file) {
  const std::string_view text(file.chars(), file.size());
  const std::string& path = file.path();
  Header h;
  std::vector<std::string_view> names, sizes, types, counts;
  bool saw_fields = false, saw_size = false, saw_type = false, saw_count = false;
  bool saw_width = false, saw_height = false, saw_points = false, saw_data = false;
  bool saw_any = false;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < text.size() && !saw_data) {
    std::size_t nl = text.find('\n', pos);
    const std::size_t line_end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = TrimSpaces(text.substr(pos, line_end - pos));
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    const auto bad = [&](const std::string& what) {
      return InputError("malformed PCD header, line " + std::to_string(line_no) + ": " + what,
                        path);
    };
    if (line.size() > (1u << 20)) throw bad("line too long");
    const auto words = SplitWords(line);
    const std::string_view key = words[0];
    if (!IsKeyword(key)) {
      if (!saw_any) throw InputError("missing PCD header (VERSION/FIELDS/.../DATA)", path);
      throw bad("unknown keyword '" + std::string(key) + "'");
    }
    saw_any = true;
    const std::vector<std::string_view> args(words.begin() + 1, words.end());
    auto once = [&](bool& seen) {
      if (seen) throw bad(std::string(key) + " given twice");
      seen = true;
    };
    auto uint_arg = [&]() -> std::uint64_t {
      if (args.size() != 1) throw bad(std::string(key) + " needs one value");
      const auto v = ParseUint(args[0]);
      if (!v || *v > kMaxPoints) {
        throw bad("bad " + std::string(key) + " value '" + std::string(args[0]) + "'");
      }
      return *v;
    };
    if (key == "VERSION") {
      // 0.5 to 0.7 (also written ".7"); nothing in the layout depends on it.
    } else if (key == "FIELDS" || key == "COLUMNS") {
      once(saw_fields);
      names = args;
    } else if (key == "SIZE") {
      once(saw_size);
      sizes = args;
    } else if (key == "TYPE") {
      once(saw_type);
      types = args;
    } else if (key == "COUNT") {
      once(saw_count);
      counts = args;
    } else if (key == "WIDTH") {
      once(saw_width);
      h.width = uint_arg();
    } else if (key == "HEIGHT") {
      once(saw_height);
      h.height = uint_arg();
    } else if (key == "POINTS") {
      once(saw_points);
      h.points = uint_arg();
    } else if (key == "VIEWPOINT") {
      // The sensor pose (tx ty tz qw qx qy qz). PCL does not apply it to the points, nor do we.
      if (args.size() != 7) throw bad("VIEWPOINT needs 7 values");
      for (auto a : args) {
        if (!ParseDouble(a)) throw bad("bad VIEWPOINT value '" + std::string(a) + "'");
      }
    } else {  // DATA
      if (args.size() != 1) throw bad("DATA needs one value (ascii, binary or binary_compressed)");
      const std::string d = Lower(args[0]);
      if (d == "ascii")
        h.data = Data::kAscii;
      else if (d == "binary")
        h.data = Data::kBinary;
      else if (d == "binary_compressed")
        h.data = Data::kBinaryCompressed;
      else
        throw bad("unknown DATA encoding '" + std::string(args[0]) + "'");
      saw_data = true;
      h.data_line = line_no;
    }
  }
  if (!saw_any) throw InputError("missing PCD header (VERSION/FIELDS/.../DATA)", path);
  if (!saw_data) throw InputError("truncated PCD header (no DATA line)", path);
  h.body_offset = pos;

  const auto bad = [&](const std::string& what) {
    return InputError("malformed PCD header: " + what, path);
  };
  if (!saw_fields || names.empty()) throw bad("no FIELDS line");
  if (!saw_size) throw bad("no SIZE line");
  if (!saw_type) throw bad("no TYPE line");
  if (!saw_width) throw bad("no WIDTH line");
  const std::size_t n = names.size();
  auto check_len = [&](const std::vector<std::string_view>& v, const char* what) {
    if (v.size() != n) {
      throw bad(std::string(what) + " has " + std::to_string(v.size()) + " entries, FIELDS has " +
                std::to_string(n));
    }
  };
  check_len(sizes, "SIZE");
  check_len(types, "TYPE");
  if (saw_count) check_len(counts, "COUNT");
  h.fields.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Field& f = h.fields[i];
    f.name = std::string(names[i]);
    const auto size = ParseUint(sizes[i]);
    if (types[i].size() != 1) throw bad("bad TYPE '" + std::string(types[i]) + "'");
    f.type = static_cast<char>(std::toupper(static_cast<unsigned char>(types[i][0])));
    if (!size) throw bad("bad SIZE '" + std::string(sizes[i]) + "'");
    f.size = static_cast<std::size_t>(*size);
    const bool int_ok = (f.type == 'I' || f.type == 'U') &&
                        (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8);
    const bool float_ok = f.type == 'F' && (f.size == 4 || f.size == 8);
    if (!int_ok && !float_ok) {
      throw bad("field '" + f.name + "' has TYPE " + std::string(types[i]) + " with SIZE " +
                std::string(sizes[i]) + " (expected I/U with 1, 2, 4, 8 or F with 4, 8)");
    }
    if (saw_count) {
      const auto c = ParseUint(counts[i]);
      if (!c || *c == 0 || *c > (1u << 20)) {
        throw bad("bad COUNT '" + std::string(counts[i]) + "' for field '" + f.name + "'");
      }
      f.count = static_cast<std::size_t>(*c);
    }
    f.offset = h.record_size;
    f.column = h.values_per_row;
    h.record_size += f.Bytes();
    h.values_per_row += f.count;
  }
  if (h.width > kMaxPoints || h.height > kMaxPoints ||
      (h.height != 0 && h.width > kMaxPoints / h.height)) {
    throw bad("WIDTH * HEIGHT is too large");
  }
  const std::uint64_t wh = h.width * h.height;
  if (!saw_points) {
    h.points = wh;
  } else if (h.points != wh) {
    throw bad("POINTS " + std::to_string(h.points) +
              " but WIDTH * HEIGHT = " + std::to_string(h.width) + " * " +
              std::to_string(h.height) + " = " + std::to_string(wh));
  }
  return h;
}

// Which fields we use, by index into Header::fields (-1 = absent).
struct Layout {
  int x = -1, y = -1, z = -1;
  int rgb = -1;                // packed 0x00RRGGBB (rgb) or 0xAARRGGBB (rgba)
  int r = -1, g = -1, b = -1;  // separate channels
  int intensity = -1;
  bool packed() const { return rgb >= 0; }
  bool separate() const { return r >= 0; }
  bool has_color() const { return packed() || separate(); }
};

Layout FindLayout(const Header& h, const std::string& path) {
  Layout l;
  for (int i = 0; i < static_cast<int>(h.fields.size()); ++i) {
    const Field& f = h.fields[i];
    const std::string n = Lower(f.name);
    int* slot = nullptr;
    if (n == "x")
      slot = &l.x;
    else if (n == "y")
      slot = &l.y;
    else if (n == "z")
      slot = &l.z;
    else if (n == "rgb" || n == "rgba")
      slot = &l.rgb;
    else if (n == "red" || n == "r")
      slot = &l.r;
    else if (n == "green" || n == "g")
      slot = &l.g;
    else if (n == "blue" || n == "b")
      slot = &l.b;
    else if (n == "intensity" || n == "reflectance")
      slot = &l.intensity;
    if (slot == nullptr) continue;  // padding ("_"), normals, curvature, labels, ...
    if (*slot >= 0) {
      const std::string& other = h.fields[*slot].name;
      throw InputError("PCD field '" + f.name + "' declared twice" +
                           (other == f.name ? std::string() : " (as '" + other + "' before)"),
                       path);
    }
    if (f.count != 1 && slot != &l.intensity) {
      throw InputError(
          "PCD field '" + f.name + "' has COUNT " + std::to_string(f.count) + " (expected 1)",
          path);
    }
    *slot = i;
  }
  if (l.intensity >= 0 && h.fields[l.intensity].count != 1) l.intensity = -1;
  if (l.x < 0 || l.y < 0 || l.z < 0) throw InputError("PCD file has no x, y and z fields", path);
  if (l.rgb >= 0 && h.fields[l.rgb].size != 4) {
    throw InputError("PCD field '" + h.fields[l.rgb].name + "' must have SIZE 4 (packed colour)",
                     path);
  }
  const int channels = (l.r >= 0) + (l.g >= 0) + (l.b >= 0);
  if (channels != 0 && channels != 3) {
    throw InputError("PCD colour is incomplete (needs red, green and blue fields)", path);
  }
  if (l.rgb >= 0 && channels == 3) l.r = l.g = l.b = -1;  // both given: the packed one wins
  return l;
}

double LoadValue(const std::uint8_t* p, const Field& f) {
  switch (f.type) {
    case 'F': return f.size == 4 ? LoadLE<float>(p) : LoadLE<double>(p);
    case 'U':
      switch (f.size) {
        case 1: return p[0];
        case 2: return LoadLE<std::uint16_t>(p);
        case 4: return LoadLE<std::uint32_t>(p);
        default: return static_cast<double>(LoadLE<std::uint64_t>(p));
      }
    default:
      switch (f.size) {
        case 1: return static_cast<std::int8_t>(p[0]);
        case 2: return LoadLE<std::int16_t>(p);
        case 4: return LoadLE<std::int32_t>(p);
        default: return static_cast<double>(LoadLE<std::int64_t>(p));
      }
  }
}

// A packed colour written as ascii text: PCL writes it as the uint32 of its bits ("4278190080");
// old writers printed the float itself ("2.35098856e-38"). Integers are the former.
std::uint32_t PackedFromText(double v) {
  if (v >= 0 && v <= 4294967295.0 && v == std::floor(v)) return static_cast<std::uint32_t>(v);
  const float f = static_cast<float>(v);
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  return bits;
}

// Colour of separate red/green/blue fields wider than a byte (U2, or floats) cannot be mapped to
// 8 bits until the whole range is known; the raw values of kept points wait here.
class SeparateColor {
 public:
  SeparateColor(const Field& red, std::uint64_t reserve) : field_(red) {
    deferred_ = !(field_.size == 1 && field_.type != 'F');
    if (deferred_) raw_.reserve(3 * reserve);
  }
  bool deferred() const { return deferred_; }
  // Byte value of a 1-byte channel.
  static std::uint8_t Byte(double v) {
    return v <= 0 ? 0 : v >= 255 ? 255 : static_cast<std::uint8_t>(v);
  }
  void Keep(double r, double g, double b) {
    raw_.push_back(static_cast<float>(r));
    raw_.push_back(static_cast<float>(g));
    raw_.push_back(static_cast<float>(b));
  }
  // Writes the colours of the kept points, from `first` on; fills info's colour fields.
  void Finish(PointVector* points, std::size_t first, ScanInfo* info) const {
    info->has_color = true;
    if (!deferred_) {
      info->color_bits = 8;
      info->color_source = ColorSource::kRgb8;
      return;
    }
    float max_value = 0;
    for (float v : raw_) max_value = std::max(max_value, v);  // NaN compares false: ignored
    const bool is_float = field_.type == 'F';
    const double scale = is_float && max_value <= 1.0f ? 255.0 : 1.0;
    const int shift =
        is_float ? 0 : ColorShiftFor16Bit(static_cast<unsigned>(std::min(max_value, 65535.0f)));
    if (is_float) {
      info->color_bits = 32;
      info->color_source = ColorSource::kRgbFloat;
    } else {
      info->color_bits = 16;  // U2 (U4/I4 channels are mapped like 16-bit ones)
      info->color_source = shift == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
    }
    auto to_byte = [&](float v) -> std::uint8_t {
      double d = v;
      d = is_float ? d * scale + 0.5 : std::floor(d / (1 << shift));
      if (!(d > 0)) return 0;
      return d >= 255 ? 255 : static_cast<std::uint8_t>(d);
    };
    for (std::size_t k = 0; k * 3 < raw_.size(); ++k) {
      Point& p = (*points)[first + k];
      p.r = to_byte(raw_[3 * k]);
      p.g = to_byte(raw_[3 * k + 1]);
      p.b = to_byte(raw_[3 * k + 2]);
    }
  }

 private:
  Field field_;
  bool deferred_ = false;
  std::vector<float> raw_;
};

// Packed colour holds 8 bits per channel.
void FinishPackedInfo(ScanInfo* info) {
  info->has_color = true;
  info->color_bits = 8;
  info->color_source = ColorSource::kRgb8;
}

// Binary data, row-major or field by field: field f of point i starts at
// base + start[f] + i * step[f].
void ReadBinaryPoints(const std::uint8_t* base, const Header& h, const Layout& l, bool by_field,
                      CloudBuilder* builder, IntensityVector* intensity) {
  const std::size_t nf = h.fields.size();
  std::vector<std::size_t> start(nf), step(nf);
  std::size_t soa_offset = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    if (by_field) {
      start[f] = soa_offset;
      step[f] = h.fields[f].Bytes();
      soa_offset += h.fields[f].Bytes() * h.points;
    } else {
      start[f] = h.fields[f].offset;
      step[f] = h.record_size;
    }
  }
  auto at = [&](int f, std::uint64_t i) { return base + start[f] + i * step[f]; };
  const Field &fx = h.fields[l.x], &fy = h.fields[l.y], &fz = h.fields[l.z];
  std::optional<SeparateColor> separate;
  if (l.separate()) separate.emplace(h.fields[l.r], h.points);
  const bool want_intensity = !l.has_color() && l.intensity >= 0;
  PointVector& points = builder->scan().cloud.points;
  const std::size_t first = points.size();
  builder->Reserve(first + h.points);
  if (want_intensity) intensity->reserve(h.points);
  for (std::uint64_t i = 0; i < h.points; ++i) {
    const double x = LoadValue(at(l.x, i), fx), y = LoadValue(at(l.y, i), fy),
                 z = LoadValue(at(l.z, i), fz);
    std::uint8_t r = 0, g = 0, b = 0;
    double cr = 0, cg = 0, cb = 0;
    if (l.packed()) {
      const std::uint32_t bits = LoadLE<std::uint32_t>(at(l.rgb, i));
      r = static_cast<std::uint8_t>(bits >> 16);
      g = static_cast<std::uint8_t>(bits >> 8);
      b = static_cast<std::uint8_t>(bits);
    } else if (separate) {
      cr = LoadValue(at(l.r, i), h.fields[l.r]);
      cg = LoadValue(at(l.g, i), h.fields[l.g]);
      cb = LoadValue(at(l.b, i), h.fields[l.b]);
      if (!separate->deferred()) {
        r = SeparateColor::Byte(cr);
        g = SeparateColor::Byte(cg);
        b = SeparateColor::Byte(cb);
      }
    }
    if (!builder->Add(x, y, z, r, g, b, i)) continue;
    if (separate && separate->deferred()) separate->Keep(cr, cg, cb);
    if (want_intensity) {
      intensity->push_back(
          static_cast<float>(LoadValue(at(l.intensity, i), h.fields[l.intensity])));
    }
  }
  ScanInfo& info = builder->scan().info;
  if (l.packed()) FinishPackedInfo(&info);
  if (separate) separate->Finish(&points, first, &info);
}

void ReadAscii(const InputBytes& file, const Header& h, const Layout& l, CloudBuilder* builder,
               IntensityVector* intensity) {
  const std::string& path = file.path();
  const std::string_view text(file.chars(), file.size());
  const std::size_t body_size = text.size() - h.body_offset;
  // Each value takes at least two bytes ("0 "): bound the row width and the count before any
  // allocation (COUNT can make a row of millions of values).
  if (h.points > 0 && h.values_per_row > body_size / 2 + 1) {
    throw InputError("truncated PCD ascii data: a row of " + std::to_string(h.values_per_row) +
                         " values cannot fit in the file's " + std::to_string(body_size) +
                         " bytes of ascii data",
                     path);
  }
  const std::uint64_t room = body_size / (2 * h.values_per_row) + 1;
  if (h.points > room) {
    throw InputError("PCD header declares " + std::to_string(h.points) +
                         " points, more than the file's " + std::to_string(body_size) +
                         " bytes of ascii data can hold",
                     path);
  }
  const std::size_t nv = h.values_per_row;
  const std::size_t cx = h.fields[l.x].column, cy = h.fields[l.y].column, cz = h.fields[l.z].column;
  std::optional<SeparateColor> separate;
  if (l.separate()) separate.emplace(h.fields[l.r], h.points);
  const bool want_intensity = !l.has_color() && l.intensity >= 0;
  if (want_intensity) intensity->reserve(h.points);
  PointVector& points = builder->scan().cloud.points;
  const std::size_t first = points.size();
  builder->Reserve(first + h.points);

  std::vector<double> values(nv);
  std::size_t pos = h.body_offset;
  int line_no = h.data_line;
  std::uint64_t row = 0;
  while (row < h.points && pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t line_end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = text.substr(pos, line_end - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    // Split on whitespace straight into `values`, counting every field even past nv.
    std::size_t k = 0, i = 0;
    std::string_view bad_token;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      const std::size_t s = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
      if (i == s) break;
      if (k < nv) {
        const auto v = ParseDouble(line.substr(s, i - s));
        if (v)
          values[k] = *v;
        else if (bad_token.empty())
          bad_token = line.substr(s, i - s);
      }
      ++k;
    }
    if (k == 0) continue;  // blank line
    // Built only on error: no allocation per row.
    const auto where = [&] {
      return "PCD row " + std::to_string(row + 1) + " (line " + std::to_string(line_no) + ")";
    };
    if (k != nv) {
      throw InputError(where() + ": " + std::to_string(k) + (k == 1 ? " field, " : " fields, ") +
                           std::to_string(nv) +
                           " expected (DATA ascii rows are separated by "
                           "spaces or tabs)",
                       path);
    }
    if (!bad_token.empty()) {
      throw InputError(where() + ": not a number '" + std::string(bad_token) + "'", path);
    }
    std::uint8_t r = 0, g = 0, b = 0;
    if (l.packed()) {
      const std::uint32_t bits = PackedFromText(values[h.fields[l.rgb].column]);
      r = static_cast<std::uint8_t>(bits >> 16);
      g = static_cast<std::uint8_t>(bits >> 8);
      b = static_cast<std::uint8_t>(bits);
    } else if (separate && !separate->deferred()) {
      r = SeparateColor::Byte(values[h.fields[l.r].column]);
      g = SeparateColor::Byte(values[h.fields[l.g].column]);
      b = SeparateColor::Byte(values[h.fields[l.b].column]);
    }
    const std::uint64_t index = row++;
    if (!builder->Add(values[cx], values[cy], values[cz], r, g, b, index)) continue;
    if (separate && separate->deferred()) {
      separate->Keep(values[h.fields[l.r].column], values[h.fields[l.g].column],
                     values[h.fields[l.b].column]);
    }
    if (want_intensity)
      intensity->push_back(static_cast<float>(values[h.fields[l.intensity].column]));
  }
  if (row < h.points) {
    throw InputError("truncated PCD ascii data: " + std::to_string(h.points) +
                         " points declared, " + std::to_string(row) + " rows present",
                     path);
  }
  // Anything but blank lines after the declared rows is data the header does not account for.
  if (text.substr(pos).find_first_not_of(" \t\r\n") != std::string_view::npos) {
    builder->Warn("PCD ascii data has more rows than the " + std::to_string(h.points) +
                  " points declared; the extra rows were ignored");
  }
  ScanInfo& info = builder->scan().info;
  if (l.packed()) FinishPackedInfo(&info);
  if (separate) separate->Finish(&points, first, &info);
}

}  // namespace

void ReadPcd(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity) {
  const std::string& path = file.path();
  const Header h = ParseHeader(file);
  const Layout l = FindLayout(h, path);
  ScanInfo& info = builder->scan().info;
  info.declared_points = h.points;
  info.format = h.data == Data::kAscii    ? "pcd ascii"
                : h.data == Data::kBinary ? "pcd binary"
                                          : "pcd binary_compressed";
  if (h.data == Data::kAscii) {
    ReadAscii(file, h, l, builder, intensity);
    return;
  }
  const std::uint8_t* body = file.bytes().data() + h.body_offset;
  const std::size_t body_size = file.size() - h.body_offset;
  if (h.data == Data::kBinary) {
    // A header that claims more points than the bytes can hold is an error before allocation.
    const std::uint64_t room = body_size / h.record_size;
    if (h.points > room) {
      throw InputError("truncated PCD binary data: header declares " + std::to_string(h.points) +
                           " points of " + std::to_string(h.record_size) +
                           " bytes, the file holds " + std::to_string(room),
                       path);
    }
    if (body_size != h.points * h.record_size) {
      builder->Warn("PCD binary data has " + std::to_string(body_size - h.points * h.record_size) +
                    " bytes after the declared points; ignored");
    }
    ReadBinaryPoints(body, h, l, /*by_field=*/false, builder, intensity);
    return;
  }

  // binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data.
  if (body_size < 8)
    throw InputError("truncated PCD binary_compressed data (no block sizes)", path);
  const std::uint32_t compressed = LoadLE<std::uint32_t>(body);
  const std::uint32_t uncompressed = LoadLE<std::uint32_t>(body + 4);
  if (compressed > body_size - 8) {
    throw InputError("truncated PCD binary_compressed data: the block claims " +
                         std::to_string(compressed) + " bytes, the file holds " +
                         std::to_string(body_size - 8),
                     path);
  }
  // POINTS <= 10^12 and record_size <= 8 * 2^20 * fields: no overflow in uint64 for sane headers,
  // and anything past 4 GiB cannot match the uint32 size anyway.
  const std::uint64_t expected =
      h.points > (UINT64_MAX / h.record_size) ? UINT64_MAX : h.points * h.record_size;
  if (uncompressed != expected) {
    throw InputError("PCD binary_compressed block holds " + std::to_string(uncompressed) +
                         " bytes, the header's " + std::to_string(h.points) + " points of " +
                         std::to_string(h.record_size) + " bytes need " + std::to_string(expected),
                     path);
  }
  // LZF expands at most 264 bytes (the longest back-reference) per 3 input bytes: a larger ratio
  // is a corrupt size, refused before allocating it.
  if (uncompressed / 88 > compressed + 1) {
    throw InputError("corrupt PCD binary_compressed block: " + std::to_string(compressed) +
                         " compressed bytes cannot hold " + std::to_string(uncompressed),
                     path);
  }
  std::vector<std::uint8_t> data(uncompressed);
  if (uncompressed > 0 && !LzfDecompress(body + 8, compressed, data.data(), data.size())) {
    throw InputError("corrupt PCD binary_compressed block (LZF decompression failed)", path);
  }
  ReadBinaryPoints(data.data(), h, l, /*by_field=*/true, builder, intensity);
}

}  // namespace autotour::io
