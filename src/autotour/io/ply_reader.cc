// PLY reader: ascii, binary_little_endian and binary_big_endian; any property order, extra
// properties and elements (faces are skipped); float/double or integer coordinates; colours as
// (u)char, (u)short or float under the names red/green/blue, r/g/b or diffuse_red/... .
//
// The common layout of laser-scan exports (binary LE, float x y z at fixed offsets, uchar colour)
// takes a fast path: two threads copy straight from the mapped file into the point array.

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/core/memory.h"
#include "autotour/core/parallel.h"
#include "autotour/io/binary.h"
#include "autotour/io/readers.h"

namespace autotour::io {
namespace {

enum class Type { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::optional<Type> ParseType(std::string_view s) {
  if (s == "char" || s == "int8") return Type::kInt8;
  if (s == "uchar" || s == "uint8") return Type::kUInt8;
  if (s == "short" || s == "int16") return Type::kInt16;
  if (s == "ushort" || s == "uint16") return Type::kUInt16;
  if (s == "int" || s == "int32") return Type::kInt32;
  if (s == "uint" || s == "uint32") return Type::kUInt32;
  if (s == "float" || s == "float32") return Type::kFloat32;
  if (s == "double" || s == "float64") return Type::kFloat64;
  return std::nullopt;
}

std::size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUInt8: return 1;
    case Type::kInt16:
    case Type::kUInt16: return 2;
    case Type::kInt32:
    case Type::kUInt32:
    case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 0;
}

bool IsFloat(Type t) { return t == Type::kFloat32 || t == Type::kFloat64; }

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool is_list = false;
  Type count_type = Type::kUInt8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  bool HasList() const {
    return std::any_of(properties.begin(), properties.end(),
                       [](const Property& p) { return p.is_list; });
  }
  std::size_t FixedStride() const {
    std::size_t s = 0;
    for (const Property& p : properties) s += SizeOf(p.type);
    return s;
  }
};

enum class Encoding { kAscii, kBinaryLE, kBinaryBE };

struct Header {
  Encoding encoding = Encoding::kAscii;
  std::vector<Element> elements;
  std::size_t body_offset = 0;  // first byte after "end_header\n"
};

Header ParseHeader(const InputBytes& file) {
  const std::string_view text(file.chars(), file.size());
  Header header;
  std::size_t pos = 0;
  bool saw_format = false, saw_end = false;
  int line_no = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) break;
    const std::string_view line = TrimSpaces(text.substr(pos, nl - pos));
    pos = nl + 1;
    ++line_no;
    if (line_no == 1) {
      if (line != "ply") throw InputError("not a PLY file (first line is not 'ply')", file.path());
      continue;
    }
    if (line.size() > 4096) throw InputError("malformed PLY header (line too long)", file.path());
    const auto words = SplitWords(line);
    if (words.empty()) continue;
    const std::string_view key = words[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      saw_end = true;
      break;
    }
    const auto bad = [&](const std::string& what) {
      return InputError("malformed PLY header, line " + std::to_string(line_no) + ": " + what,
                        file.path());
    };
    if (key == "format") {
      if (words.size() < 2) throw bad("format without a value");
      if (words[1] == "ascii")
        header.encoding = Encoding::kAscii;
      else if (words[1] == "binary_little_endian")
        header.encoding = Encoding::kBinaryLE;
      else if (words[1] == "binary_big_endian")
        header.encoding = Encoding::kBinaryBE;
      else
        throw bad("unknown format '" + std::string(words[1]) + "'");
      saw_format = true;
    } else if (key == "element") {
      if (words.size() != 3) throw bad("expected 'element <name> <count>'");
      Element e;
      e.name = std::string(words[1]);
      const auto count = ParseDouble(words[2]);
      if (!count || *count < 0 || *count != std::floor(*count) || *count > 1e15) {
        throw bad("bad element count '" + std::string(words[2]) + "'");
      }
      e.count = static_cast<std::uint64_t>(*count);
      header.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (header.elements.empty()) throw bad("property before any element");
      Property p;
      if (words.size() == 5 && words[1] == "list") {
        const auto ct = ParseType(words[2]), vt = ParseType(words[3]);
        if (!ct || !vt || IsFloat(*ct)) throw bad("bad list property types");
        p.is_list = true;
        p.count_type = *ct;
        p.type = *vt;
        p.name = std::string(words[4]);
      } else if (words.size() == 3) {
        const auto t = ParseType(words[1]);
        if (!t) throw bad("unknown property type '" + std::string(words[1]) + "'");
        p.type = *t;
        p.name = std::string(words[2]);
      } else {
        throw bad("expected 'property <type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(p));
    } else {
      throw bad("unknown keyword '" + std::string(key) + "'");
    }
  }
  if (!saw_end) throw InputError("truncated PLY header (no end_header)", file.path());
  if (!saw_format) throw InputError("malformed PLY header (no format line)", file.path());
  header.body_offset = pos;
  return header;
}

double LoadValue(const std::uint8_t* p, Type t, bool big_endian) {
  auto load = [&](auto tag) -> double {
    using T = decltype(tag);
    return static_cast<double>(big_endian ? LoadBE<T>(p) : LoadLE<T>(p));
  };
  switch (t) {
    case Type::kInt8: return load(std::int8_t{});
    case Type::kUInt8: return load(std::uint8_t{});
    case Type::kInt16: return load(std::int16_t{});
    case Type::kUInt16: return load(std::uint16_t{});
    case Type::kInt32: return load(std::int32_t{});
    case Type::kUInt32: return load(std::uint32_t{});
    case Type::kFloat32: return load(float{});
    case Type::kFloat64: return load(double{});
  }
  return 0;
}

// Which vertex properties we use, by index into the element's property list (-1 = absent).
struct VertexLayout {
  int x = -1, y = -1, z = -1, r = -1, g = -1, b = -1, intensity = -1;
  bool has_color() const { return r >= 0 && g >= 0 && b >= 0; }
};

VertexLayout FindLayout(const Element& vertex, const std::string& path) {
  VertexLayout l;
  std::vector<std::string> seen;
  for (int i = 0; i < static_cast<int>(vertex.properties.size()); ++i) {
    const Property& p = vertex.properties[i];
    const std::string& n = p.name;
    if (std::find(seen.begin(), seen.end(), n) != seen.end()) {
      throw InputError("PLY vertex property '" + n + "' declared twice", path);
    }
    seen.push_back(n);
    auto set = [&](int& slot) {
      if (p.is_list) throw InputError("PLY vertex property '" + n + "' is a list", path);
      slot = i;
    };
    if (n == "x")
      set(l.x);
    else if (n == "y")
      set(l.y);
    else if (n == "z")
      set(l.z);
    else if (n == "red" || n == "r" || n == "diffuse_red")
      set(l.r);
    else if (n == "green" || n == "g" || n == "diffuse_green")
      set(l.g);
    else if (n == "blue" || n == "b" || n == "diffuse_blue")
      set(l.b);
    else if (n == "intensity" || n == "scalar_intensity" || n == "scalar_Intensity" ||
             n == "reflectance")
      set(l.intensity);
  }
  if (l.x < 0 || l.y < 0) throw InputError("PLY vertex element has no x/y properties", path);
  if (l.z < 0) throw InputError("PLY vertex element has no z property (2-D data)", path);
  const int colours = (l.r >= 0) + (l.g >= 0) + (l.b >= 0);
  if (colours != 0 && colours != 3) {
    throw InputError("PLY vertex colour is incomplete (needs red, green and blue)", path);
  }
  return l;
}

// Maps a decoded colour value of type t to 8 bits; `shift16` from the whole file for 16-bit.
inline std::uint8_t ToByte(double v, Type t, int shift16, double float_scale) {
  if (IsFloat(t))
    v *= float_scale;
  else if (t == Type::kUInt16 || t == Type::kInt16)
    v = std::floor(v / (1 << shift16));
  if (!(v > 0)) return 0;  // also NaN
  if (v >= 255) return 255;
  return static_cast<std::uint8_t>(IsFloat(t) ? v + 0.5 : v);
}

// Byte-walker over one binary element record, for elements with lists.
std::size_t RecordSize(const Element& e, const std::uint8_t* p, const std::uint8_t* end,
                       bool big_endian, const std::string& path) {
  // Sizes are checked against the bytes left before they are added, so that no count from the
  // file can overflow them (a double count of 1e300 was cast to size_t: UB, and could wrap).
  const std::size_t room = static_cast<std::size_t>(end - p);
  std::size_t size = 0;
  for (const Property& prop : e.properties) {
    if (!prop.is_list) {
      size += SizeOf(prop.type);
      if (size > room) throw InputError("truncated PLY body", path);
      continue;
    }
    const std::size_t cs = SizeOf(prop.count_type);
    if (cs > room - size) throw InputError("truncated PLY body (list count)", path);
    const double n = LoadValue(p + size, prop.count_type, big_endian);
    if (!(n >= 0) || n != std::floor(n)) {  // also NaN (float count types)
      throw InputError("bad PLY list count " + std::to_string(n), path);
    }
    size += cs;
    if (n > static_cast<double>((room - size) / SizeOf(prop.type))) {
      throw InputError("truncated PLY body (a list of " + std::to_string(n) + " values)", path);
    }
    size += static_cast<std::size_t>(n) * SizeOf(prop.type);
  }
  if (p + size > end) throw InputError("truncated PLY body", path);
  return size;
}

struct ColorPlan {
  Type type = Type::kUInt8;
  int shift16 = 0;
  double float_scale = 255.0;
};

void FillInfoColor(const VertexLayout& l, const Element& vertex, const ColorPlan& plan,
                   ScanInfo* info) {
  if (!l.has_color()) return;
  info->has_color = true;
  const Type t = vertex.properties[l.r].type;
  if (IsFloat(t)) {
    info->color_bits = 32;
    info->color_source = ColorSource::kRgbFloat;
  } else if (SizeOf(t) >= 2) {
    info->color_bits = 16;
    info->color_source = plan.shift16 == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
  } else {
    info->color_bits = 8;
    info->color_source = ColorSource::kRgb8;
  }
}

// ---- binary -----------------------------------------------------------------------------------

// Fast path: binary LE, fixed stride, float x/y/z and uchar r/g/b. Returns false if not applicable.
bool ReadBinaryFast(const std::uint8_t* body, const Element& vertex, const VertexLayout& l,
                    CloudBuilder* builder) {
  const auto& props = vertex.properties;
  if (vertex.HasList() || props[l.x].type != Type::kFloat32 || props[l.y].type != Type::kFloat32 ||
      props[l.z].type != Type::kFloat32) {
    return false;
  }
  if (l.has_color() && (props[l.r].type != Type::kUInt8 || props[l.g].type != Type::kUInt8 ||
                        props[l.b].type != Type::kUInt8)) {
    return false;
  }
  std::vector<std::size_t> offset(props.size());
  std::size_t stride = 0;
  for (std::size_t i = 0; i < props.size(); ++i) {
    offset[i] = stride;
    stride += SizeOf(props[i].type);
  }
  const std::size_t ox = offset[l.x], oy = offset[l.y], oz = offset[l.z];
  const bool color = l.has_color();
  const std::size_t orr = color ? offset[l.r] : 0, og = color ? offset[l.g] : 0,
                    ob = color ? offset[l.b] : 0;
  const std::uint64_t n = vertex.count;

  // Origin from the first valid point (same policy as CloudBuilder::Add).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint8_t* p = body + i * stride;
    const double x = LoadLE<float>(p + ox), y = LoadLE<float>(p + oy), z = LoadLE<float>(p + oz);
    if (ValidCoordinate(x) && ValidCoordinate(y) && ValidCoordinate(z)) {
      origin = OriginFor(x, y, z);
      break;
    }
  }
  builder->set_origin(origin);
  const float fx = static_cast<float>(origin.x()), fy = static_cast<float>(origin.y()),
              fz = static_cast<float>(origin.z());
  const bool exact_origin = origin.isZero();

  builder->CheckMemoryFor(n);
  PointVector& out = builder->scan().cloud.points;
  out.resize(n);
  AdviseHugePages(out.data(), n * sizeof(Point));
  std::array<std::uint64_t, 64> non_finite{};
  // Below 2^16 vertices a thread costs more than it saves (and small files are the common case
  // of tests and of the fuzz targets, where a thread per read dominated the time).
  const int threads = n >= (1u << 16) ? std::min(DefaultThreadCount(), 64) : 1;
  ParallelChunks(n, threads, [&](std::size_t begin, std::size_t end, int chunk) {
    std::uint64_t bad = 0;
    Point* dst = out.data();
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint8_t* p = body + i * stride;
      float x = LoadLE<float>(p + ox), y = LoadLE<float>(p + oy), z = LoadLE<float>(p + oz);
      const bool valid = ValidCoordinate(x) && ValidCoordinate(y) && ValidCoordinate(z);
      bad += !valid;
      if (!exact_origin) {
        x = static_cast<float>(static_cast<double>(x) - fx);
        y = static_cast<float>(static_cast<double>(y) - fy);
        z = static_cast<float>(static_cast<double>(z) - fz);
      }
      Point q;
      q.x = x;
      q.y = y;
      q.z = z;
      if (color) {
        q.r = p[orr];
        q.g = p[og];
        q.b = p[ob];
      } else {
        q.r = q.g = q.b = 0;
      }
      q.spacing_code = 0;
      dst[i] = q;
    }
    non_finite[chunk] = bad;
  });
  std::uint64_t bad = 0;
  for (auto c : non_finite) bad += c;
  if (bad > 0) {
    // Rare: compact, applying the builder's rules (drop or reject) point by point to the file's
    // own coordinates (the stored offsets of an invalid point mean nothing).
    std::size_t w = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const std::uint8_t* p = body + i * stride;
      const float x = LoadLE<float>(p + ox), y = LoadLE<float>(p + oy), z = LoadLE<float>(p + oz);
      if (ValidCoordinate(x) && ValidCoordinate(y) && ValidCoordinate(z)) {
        out[w++] = out[i];
      } else {
        builder->HandleInvalid(x, y, z, i);
      }
    }
    out.resize(w);
  }
  return true;
}

void ReadBinaryGeneric(const std::uint8_t* body, const std::uint8_t* end, const Element& vertex,
                       const VertexLayout& l, bool big_endian, CloudBuilder* builder,
                       IntensityVector* intensity) {
  const auto& props = vertex.properties;
  const std::string& path = builder->scan().info.path;
  const bool fixed = !vertex.HasList();
  const std::size_t stride = vertex.FixedStride();
  std::vector<std::size_t> offset(props.size());
  auto offsets_for = [&](const std::uint8_t* p) {
    std::size_t o = 0;
    for (std::size_t i = 0; i < props.size(); ++i) {
      offset[i] = o;
      if (props[i].is_list) {
        // RecordSize has checked this count (an integer >= 0 that fits the bytes left).
        const double cnt = LoadValue(p + o, props[i].count_type, big_endian);
        o += SizeOf(props[i].count_type) + static_cast<std::size_t>(cnt) * SizeOf(props[i].type);
      } else {
        o += SizeOf(props[i].type);
      }
    }
    return o;
  };
  if (fixed) offsets_for(body);

  // Pass 1 (colour only): the maximum 16-bit value and float range decide the 8-bit mapping.
  ColorPlan plan;
  if (l.has_color()) {
    plan.type = props[l.r].type;
    if (SizeOf(plan.type) >= 2 || IsFloat(plan.type)) {
      double max_value = 0;
      const std::uint8_t* p = body;
      for (std::uint64_t i = 0; i < vertex.count; ++i) {
        const std::size_t size = fixed ? stride : RecordSize(vertex, p, end, big_endian, path);
        if (!fixed) offsets_for(p);
        for (int c : {l.r, l.g, l.b})
          max_value = std::max(max_value, LoadValue(p + offset[c], props[c].type, big_endian));
        p += size;
      }
      if (IsFloat(plan.type))
        plan.float_scale = max_value > 1.0 + 1e-6 ? 1.0 : 255.0;
      else
        plan.shift16 = ColorShiftFor16Bit(static_cast<unsigned>(std::min(max_value, 65535.0)));
    }
  }
  FillInfoColor(l, vertex, plan, &builder->scan().info);

  builder->Reserve(vertex.count);
  const bool want_intensity = !l.has_color() && l.intensity >= 0;
  if (want_intensity) intensity->reserve(vertex.count);
  const std::uint8_t* p = body;
  for (std::uint64_t i = 0; i < vertex.count; ++i) {
    const std::size_t size = fixed ? stride : RecordSize(vertex, p, end, big_endian, path);
    if (!fixed) offsets_for(p);
    const double x = LoadValue(p + offset[l.x], props[l.x].type, big_endian);
    const double y = LoadValue(p + offset[l.y], props[l.y].type, big_endian);
    const double z = LoadValue(p + offset[l.z], props[l.z].type, big_endian);
    std::uint8_t r = 0, g = 0, b = 0;
    if (l.has_color()) {
      r = ToByte(LoadValue(p + offset[l.r], props[l.r].type, big_endian), props[l.r].type,
                 plan.shift16, plan.float_scale);
      g = ToByte(LoadValue(p + offset[l.g], props[l.g].type, big_endian), props[l.g].type,
                 plan.shift16, plan.float_scale);
      b = ToByte(LoadValue(p + offset[l.b], props[l.b].type, big_endian), props[l.b].type,
                 plan.shift16, plan.float_scale);
    }
    if (builder->Add(x, y, z, r, g, b, i) && want_intensity) {
      intensity->push_back(static_cast<float>(
          LoadValue(p + offset[l.intensity], props[l.intensity].type, big_endian)));
    }
    p += size;
  }
}

// ---- ascii ------------------------------------------------------------------------------------

class LineCursor {
 public:
  LineCursor(std::string_view text, std::size_t pos) : text_(text), pos_(pos) {}
  // Next non-empty line, or nullopt at the end.
  std::optional<std::string_view> Next() {
    while (pos_ < text_.size()) {
      std::size_t nl = text_.find('\n', pos_);
      if (nl == std::string_view::npos) nl = text_.size();
      const std::string_view line = TrimSpaces(text_.substr(pos_, nl - pos_));
      pos_ = nl + 1;
      ++line_;
      if (!line.empty()) return line;
    }
    return std::nullopt;
  }
  std::size_t line() const { return line_; }

 private:
  std::string_view text_;
  std::size_t pos_;
  std::size_t line_ = 0;
};

void ReadAscii(const InputBytes& file, const Header& header, std::size_t vertex_index,
               const VertexLayout& l, CloudBuilder* builder, IntensityVector* intensity) {
  const std::string_view text(file.chars(), file.size());
  LineCursor cursor(text, header.body_offset);
  const std::string& path = file.path();
  // Skip the elements before the vertices, one line per record.
  for (std::size_t e = 0; e < vertex_index; ++e) {
    for (std::uint64_t i = 0; i < header.elements[e].count; ++i) {
      if (!cursor.Next())
        throw InputError("truncated PLY body (element '" + header.elements[e].name + "')", path);
    }
  }
  const Element& vertex = header.elements[vertex_index];
  const auto& props = vertex.properties;
  // Decode every vertex into doubles first: colours need the file-wide range.
  std::vector<double> values(props.size());
  std::vector<std::array<double, 3>> rgb;
  std::vector<std::array<double, 3>> xyz;
  std::vector<float> inten;
  xyz.reserve(vertex.count);
  if (l.has_color()) rgb.reserve(vertex.count);
  for (std::uint64_t i = 0; i < vertex.count; ++i) {
    const auto line = cursor.Next();
    if (!line) {
      throw InputError("truncated PLY body: " + std::to_string(vertex.count) +
                           " vertices declared, " + std::to_string(i) + " present",
                       path);
    }
    const auto words = SplitWords(*line);
    std::size_t w = 0;
    for (std::size_t k = 0; k < props.size(); ++k) {
      if (w >= words.size())
        throw InputError("PLY vertex " + std::to_string(i) + " has too few values", path);
      const auto v = ParseDouble(words[w++]);
      if (!v)
        throw InputError("PLY vertex " + std::to_string(i) + ": not a number '" +
                             std::string(words[w - 1]) + "'",
                         path);
      values[k] = *v;
      if (props[k].is_list) {
        // The count is a number from the file: compared as a double before any cast (a count of
        // 1e58 does not fit size_t; NaN and negatives count as 0).
        const double count = std::max(0.0, *v);
        if (count > static_cast<double>(words.size() - w)) {
          throw InputError("PLY vertex " + std::to_string(i) + " has too few values", path);
        }
        w += static_cast<std::size_t>(count);
      }
    }
    xyz.push_back({values[l.x], values[l.y], values[l.z]});
    if (l.has_color()) rgb.push_back({values[l.r], values[l.g], values[l.b]});
    if (l.intensity >= 0) inten.push_back(static_cast<float>(values[l.intensity]));
  }
  ColorPlan plan;
  if (l.has_color()) {
    plan.type = props[l.r].type;
    double max_value = 0;
    for (const auto& c : rgb) max_value = std::max({max_value, c[0], c[1], c[2]});
    if (IsFloat(plan.type))
      plan.float_scale = max_value > 1.0 + 1e-6 ? 1.0 : 255.0;
    else
      plan.shift16 = ColorShiftFor16Bit(static_cast<unsigned>(std::clamp(max_value, 0.0, 65535.0)));
  }
  FillInfoColor(l, vertex, plan, &builder->scan().info);
  builder->Reserve(xyz.size());
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    std::uint8_t r = 0, g = 0, b = 0;
    if (l.has_color()) {
      r = ToByte(rgb[i][0], props[l.r].type, plan.shift16, plan.float_scale);
      g = ToByte(rgb[i][1], props[l.g].type, plan.shift16, plan.float_scale);
      b = ToByte(rgb[i][2], props[l.b].type, plan.shift16, plan.float_scale);
    }
    if (builder->Add(xyz[i][0], xyz[i][1], xyz[i][2], r, g, b, i) && !l.has_color() &&
        l.intensity >= 0) {
      intensity->push_back(inten[i]);
    }
  }
}

}  // namespace

void ReadPly(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity) {
  const Header header = ParseHeader(file);
  const std::string& path = file.path();
  std::size_t vertex_index = header.elements.size();
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    if (header.elements[e].name == "vertex") {
      vertex_index = e;
      break;
    }
  }
  if (vertex_index == header.elements.size())
    throw InputError("PLY file has no vertex element", path);
  const Element& vertex = header.elements[vertex_index];
  const VertexLayout layout = FindLayout(vertex, path);
  ScanInfo& info = builder->scan().info;
  info.declared_points = vertex.count;
  const char* enc = header.encoding == Encoding::kAscii      ? "ascii"
                    : header.encoding == Encoding::kBinaryLE ? "binary_little_endian"
                                                             : "binary_big_endian";
  info.format = std::string("ply ") + enc;

  const std::size_t body_size = file.size() - header.body_offset;
  if (header.encoding == Encoding::kAscii) {
    // Each value takes at least two bytes ("0 "): bound the count before any allocation.
    const std::size_t per_vertex = 2 * std::max<std::size_t>(1, vertex.properties.size());
    if (vertex.count > body_size / per_vertex + 1) {
      throw InputError("PLY header declares " + std::to_string(vertex.count) +
                           " vertices, more than the file's " + std::to_string(body_size) +
                           " bytes of body can hold",
                       path);
    }
    ReadAscii(file, header, vertex_index, layout, builder, intensity);
    return;
  }
  const bool big_endian = header.encoding == Encoding::kBinaryBE;
  const std::uint8_t* body = file.bytes().data() + header.body_offset;
  const std::uint8_t* end = file.bytes().data() + file.size();
  // Skip the elements before the vertices.
  for (std::size_t e = 0; e < vertex_index; ++e) {
    const Element& el = header.elements[e];
    if (!el.HasList()) {
      const std::size_t size = el.FixedStride();
      if (el.count > static_cast<std::uint64_t>(end - body) / std::max<std::size_t>(size, 1)) {
        throw InputError("truncated PLY body (element '" + el.name + "')", path);
      }
      body += el.count * size;
    } else {
      for (std::uint64_t i = 0; i < el.count; ++i)
        body += RecordSize(el, body, end, big_endian, path);
    }
  }
  // A header that claims more vertices than the bytes can hold is an error before allocation.
  const std::size_t min_stride = std::max<std::size_t>(1, vertex.FixedStride());
  const std::uint64_t room = static_cast<std::uint64_t>(end - body) / min_stride;
  if (vertex.count > room) {
    throw InputError("truncated PLY body: header declares " + std::to_string(vertex.count) +
                         " vertices, the file holds at most " + std::to_string(room),
                     path);
  }
  // The fast path handles coloured clouds and colourless ones without intensity (the grey
  // fallback needs the intensity values, which only the generic path decodes).
  const bool fast_ok = !big_endian && (layout.has_color() || layout.intensity < 0);
  if (fast_ok && ReadBinaryFast(body, vertex, layout, builder)) {
    FillInfoColor(layout, vertex, ColorPlan{}, &info);
    return;
  }
  ReadBinaryGeneric(body, end, vertex, layout, big_endian, builder, intensity);
}

}  // namespace autotour::io
