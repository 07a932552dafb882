#include "autotour/io/e57/e57_xml.h"

#include <fmt/format.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <limits>
#include <pugixml.hpp>

#include "autotour/core/error.h"
#include "autotour/io/binary.h"

namespace autotour::io::e57 {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string_view Trimmed(const char* s) {
  std::string_view v(s);
  while (!v.empty() &&
         (v.front() == ' ' || v.front() == '\n' || v.front() == '\t' || v.front() == '\r'))
    v.remove_prefix(1);
  while (!v.empty() &&
         (v.back() == ' ' || v.back() == '\n' || v.back() == '\t' || v.back() == '\r'))
    v.remove_suffix(1);
  return v;
}

std::optional<std::int64_t> ParseInt64(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> ParseUint64(std::string_view s) {
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

class Parser {
 public:
  explicit Parser(const std::string& path) : path_(path) {}

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError("malformed E57 XML section: " + what, path_);
  }

  std::string Where(const pugi::xml_node& node) const { return node.path('/'); }

  // The numeric value of an Integer, ScaledInteger or Float element (its text; empty means 0,
  // E2807 8.4.4), as double.
  double Number(const pugi::xml_node& node) const {
    const std::string_view type = node.attribute("type").value();
    const std::string_view text = Trimmed(node.child_value());
    if (type == "Integer" || type == "ScaledInteger") {
      const std::optional<std::int64_t> v = text.empty() ? 0 : ParseInt64(text);
      if (!v) Fail(fmt::format("{} holds '{}', not an integer", Where(node), text));
      if (type == "Integer") return static_cast<double>(*v);
      return static_cast<double>(*v) * node.attribute("scale").as_double(1.0) +
             node.attribute("offset").as_double(0.0);
    }
    if (type == "Float") {
      const std::optional<double> v = text.empty() ? 0.0 : ParseDouble(text);
      if (!v || !std::isfinite(*v))
        Fail(fmt::format("{} holds '{}', not a finite number", Where(node), text));
      return *v;
    }
    Fail(fmt::format("{} has type '{}', a number was expected", Where(node), type));
  }

  std::int64_t IntAttribute(const pugi::xml_node& node, const char* name,
                            std::int64_t fallback) const {
    const pugi::xml_attribute a = node.attribute(name);
    if (!a) return fallback;
    const std::optional<std::int64_t> v = ParseInt64(Trimmed(a.value()));
    if (!v)
      Fail(fmt::format("{}: {}=\"{}\" is not a 64-bit integer", Where(node), name, a.value()));
    return *v;
  }

  double DoubleAttribute(const pugi::xml_node& node, const char* name, double fallback) const {
    const pugi::xml_attribute a = node.attribute(name);
    if (!a) return fallback;
    const std::optional<double> v = ParseDouble(Trimmed(a.value()));
    if (!v || std::isnan(*v)) {
      Fail(fmt::format("{}: {}=\"{}\" is not a number", Where(node), name, a.value()));
    }
    return *v;
  }

  // Depth-first over the prototype: every terminal node is one bytestream (E2807 9.9.3).
  void Flatten(const pugi::xml_node& node, std::vector<Field>* fields, int depth) const {
    if (depth > 16) Fail(Where(node) + ": prototype nested deeper than 16 structures");
    const std::string_view type = node.attribute("type").value();
    if (type == "Structure") {
      for (const pugi::xml_node& c : node.children()) {
        if (c.type() == pugi::node_element) Flatten(c, fields, depth + 1);
      }
      return;
    }
    Field f;
    f.name = node.name();
    if (type == "Integer" || type == "ScaledInteger") {
      f.type = type == "Integer" ? FieldType::kInteger : FieldType::kScaledInteger;
      f.minimum = IntAttribute(node, "minimum", std::numeric_limits<std::int64_t>::min());
      f.maximum = IntAttribute(node, "maximum", std::numeric_limits<std::int64_t>::max());
      if (f.minimum > f.maximum) {
        Fail(fmt::format("{}: minimum {} exceeds maximum {}", Where(node), f.minimum, f.maximum));
      }
      // The unsigned difference is exact even for the full int64 range.
      const std::uint64_t range =
          static_cast<std::uint64_t>(f.maximum) - static_cast<std::uint64_t>(f.minimum);
      f.bits = range == 0 ? 0 : 64 - std::countl_zero(range);
      if (f.type == FieldType::kScaledInteger) {
        f.scale = DoubleAttribute(node, "scale", 1.0);
        f.offset = DoubleAttribute(node, "offset", 0.0);
        if (!std::isfinite(f.scale) || f.scale == 0.0 || !std::isfinite(f.offset)) {
          Fail(fmt::format("{}: scale {} and offset {} must be finite, the scale non-zero",
                           Where(node), f.scale, f.offset));
        }
      }
    } else if (type == "Float") {
      f.type = FieldType::kFloat;
      const std::string_view precision = node.attribute("precision").as_string("double");
      if (precision != "single" && precision != "double") {
        Fail(fmt::format("{}: precision '{}' (single or double expected)", Where(node), precision));
      }
      f.single = precision == "single";
      f.bits = f.single ? 32 : 64;
      f.float_minimum = DoubleAttribute(node, "minimum", -kInf);
      f.float_maximum = DoubleAttribute(node, "maximum", kInf);
    } else {
      Fail(
          fmt::format("{}: point fields of type '{}' are not supported (Integer, "
                      "ScaledInteger and Float are)",
                      Where(node), type));
    }
    fields->push_back(std::move(f));
  }

  // A Structure with <prefix>Minimum / <prefix>Maximum children, e.g. colorRedMinimum.
  std::optional<std::array<double, 2>> Limits(const pugi::xml_node& limits,
                                              const std::string& prefix) const {
    const pugi::xml_node lo = limits.child((prefix + "Minimum").c_str());
    const pugi::xml_node hi = limits.child((prefix + "Maximum").c_str());
    if (!lo || !hi) return std::nullopt;
    const double a = Number(lo), b = Number(hi);
    if (!(b > a)) return std::nullopt;  // e.g. PDAL's intensity limits 0..0: unusable
    return std::array<double, 2>{a, b};
  }

  ScanDescription Scan(const pugi::xml_node& node) const {
    ScanDescription s;
    if (std::string_view(node.attribute("type").value()) != "Structure") {
      Fail(Where(node) + " is not a Structure");
    }
    s.name = node.child("name").child_value();
    s.guid = node.child("guid").child_value();
    if (const pugi::xml_node pose = node.child("pose")) {
      if (const pugi::xml_node r = pose.child("rotation")) {
        const char* names[4] = {"w", "x", "y", "z"};
        for (int i = 0; i < 4; ++i) {
          const pugi::xml_node c = r.child(names[i]);
          if (!c) Fail(Where(r) + " lacks its " + names[i]);
          s.pose.rotation_wxyz[i] = Number(c);
        }
      }
      if (const pugi::xml_node t = pose.child("translation")) {
        const char* names[3] = {"x", "y", "z"};
        for (int i = 0; i < 3; ++i) {
          const pugi::xml_node c = t.child(names[i]);
          if (!c) Fail(Where(t) + " lacks its " + names[i]);
          s.pose.translation[i] = Number(c);
        }
      }
    }
    if (const pugi::xml_node c = node.child("colorLimits")) {
      s.color_limits[0] = Limits(c, "colorRed");
      s.color_limits[1] = Limits(c, "colorGreen");
      s.color_limits[2] = Limits(c, "colorBlue");
    }
    if (const pugi::xml_node c = node.child("intensityLimits")) {
      s.intensity_limits = Limits(c, "intensity");
    }
    const pugi::xml_node points = node.child("points");
    if (!points) Fail(Where(node) + " has no points");
    if (std::string_view(points.attribute("type").value()) != "CompressedVector") {
      Fail(Where(points) + " is not a CompressedVector");
    }
    const std::optional<std::uint64_t> offset =
        ParseUint64(Trimmed(points.attribute("fileOffset").value()));
    const std::optional<std::uint64_t> count =
        ParseUint64(Trimmed(points.attribute("recordCount").value()));
    if (!offset || !count) {
      Fail(Where(points) + " lacks a valid fileOffset or recordCount");
    }
    s.file_offset = *offset;
    s.record_count = *count;
    const pugi::xml_node prototype = points.child("prototype");
    if (!prototype) Fail(Where(points) + " has no prototype");
    Flatten(prototype, &s.fields, 0);
    return s;
  }

 private:
  const std::string& path_;
};

}  // namespace

std::optional<std::array<double, 2>> Field::Range() const {
  switch (type) {
    case FieldType::kInteger:
      return std::array<double, 2>{static_cast<double>(minimum), static_cast<double>(maximum)};
    case FieldType::kScaledInteger: {
      const double a = static_cast<double>(minimum) * scale + offset;
      const double b = static_cast<double>(maximum) * scale + offset;
      return std::array<double, 2>{std::min(a, b), std::max(a, b)};
    }
    case FieldType::kFloat:
      if (std::isfinite(float_minimum) && std::isfinite(float_maximum)) {
        return std::array<double, 2>{float_minimum, float_maximum};
      }
      return std::nullopt;
  }
  return std::nullopt;
}

int ScanDescription::FieldIndex(std::string_view wanted) const {
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].name == wanted) return static_cast<int>(i);
  }
  return -1;
}

Document ParseXml(std::string_view xml, const std::string& path) {
  pugi::xml_document doc;
  const pugi::xml_parse_result result = doc.load_buffer(xml.data(), xml.size());
  if (!result) {
    throw InputError(fmt::format("malformed E57 XML section: {} at XML byte {}",
                                 result.description(), result.offset),
                     path);
  }
  const Parser parser(path);
  const pugi::xml_node root = doc.child("e57Root");
  if (!root) parser.Fail("no e57Root element");
  Document d;
  if (const pugi::xml_node data3d = root.child("data3D")) {
    for (const pugi::xml_node& c : data3d.children()) {
      if (c.type() == pugi::node_element) d.scans.push_back(parser.Scan(c));
    }
  }
  if (const pugi::xml_node images = root.child("images2D")) {
    for (const pugi::xml_node& c : images.children()) {
      if (c.type() == pugi::node_element) ++d.images;
    }
  }
  return d;
}

}  // namespace autotour::io::e57
