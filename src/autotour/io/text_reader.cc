// Text point clouds: XYZ, XYZRGB, PTS (FARO/Leica), CSV and ASC exports.
//
// One row per point; fields separated by spaces, tabs or commas (", " too); CRLF, blank lines and
// '#' or '//' comment lines are tolerated. Columns come from an optional header line of names
// (X,Y,Z,Intensity,R,G,B / red green blue, any case), else from their count: 3 = x y z,
// 4 = x y z intensity, 6 = x y z r g b, 7 = x y z intensity r g b (the PTS order). A PTS count line
// (a single integer before the rows, one per scan) gives declared_points.
//
// The mapped file is parsed in place with std::from_chars: no iostream, no allocation per row.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autotour/io/binary.h"
#include "autotour/io/readers.h"

namespace autotour::io {
namespace {

// Rows wider than this are not point data (and would make the per-row buffer unbounded).
constexpr std::size_t kMaxColumns = 1024;

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Calls f(field) for each field of `line` (already trimmed); returns the number of fields. A comma
// separates fields, with any spaces around it; otherwise runs of spaces/tabs do. An empty field
// between two commas is passed as "" (and then fails to parse); a trailing comma is ignored.
// *comma is set when a comma separated two fields.
template <typename F>
inline std::size_t ForEachField(std::string_view line, bool* comma, F&& f) {
  std::size_t count = 0;
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    const std::size_t s = i;
    while (i < n && !IsSpace(line[i]) && line[i] != ',') ++i;
    f(line.substr(s, i - s));
    ++count;
    while (i < n && IsSpace(line[i])) ++i;
    if (i < n && line[i] == ',') {
      ++i;
      while (i < n && IsSpace(line[i])) ++i;
      if (i < n) *comma = true;
    }
  }
  return count;
}

bool IsComment(std::string_view line) {
  return line.front() == '#' || (line.size() >= 2 && line[0] == '/' && line[1] == '/');
}

std::string_view StripCommentMark(std::string_view line) {
  if (line.front() == '#')
    line.remove_prefix(1);
  else
    line.remove_prefix(2);
  return TrimSpaces(line);
}

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Which column holds what (-1 = absent).
struct Columns {
  int x = -1, y = -1, z = -1, intensity = -1, r = -1, g = -1, b = -1;
  std::size_t count = 0;    // columns per row
  bool from_names = false;  // mapped from a header line (colour trusted even if odd)
  bool has_color() const { return r >= 0; }
};

Columns ByCount(std::size_t n) {
  Columns c;
  c.count = n;
  c.x = 0;
  c.y = 1;
  c.z = 2;
  if (n == 4) {
    c.intensity = 3;
  } else if (n == 6) {
    c.r = 3, c.g = 4, c.b = 5;
  } else if (n == 7) {
    c.intensity = 3;
    c.r = 4, c.g = 5, c.b = 6;
  }
  return c;
}

// Maps header names to columns. With `strict`, a bad header is an InputError naming the problem;
// otherwise (a comment line that might be a header) it just gives nullopt.
std::optional<Columns> MapNames(const std::vector<std::string_view>& names, bool strict,
                                int line_no, const std::string& path) {
  const auto fail = [&](const std::string& what) -> std::optional<Columns> {
    if (!strict) return std::nullopt;
    throw InputError("text header (line " + std::to_string(line_no) + "): " + what, path);
  };
  Columns c;
  c.count = names.size();
  c.from_names = true;
  std::vector<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::string_view raw = TrimSpaces(names[i]);
    if (raw.size() >= 2 && (raw.front() == '"' || raw.front() == '\'') &&
        raw.back() == raw.front()) {
      raw = raw.substr(1, raw.size() - 2);
    }
    const std::string n = Lower(raw);
    if (std::find(seen.begin(), seen.end(), n) != seen.end()) {
      return fail("duplicate column " + std::string(raw));
    }
    seen.push_back(n);
    const int col = static_cast<int>(i);
    if (n == "x")
      c.x = col;
    else if (n == "y")
      c.y = col;
    else if (n == "z")
      c.z = col;
    else if (n == "r" || n == "red")
      c.r = col;
    else if (n == "g" || n == "green")
      c.g = col;
    else if (n == "b" || n == "blue")
      c.b = col;
    else if (n == "i" || n == "intensity" || n == "reflectance" || n == "scalar_intensity" ||
             n == "scalar_reflectance")
      c.intensity = col;
  }
  if (c.x < 0 || c.y < 0 || c.z < 0) {
    std::string missing;
    if (c.x < 0) missing += " X";
    if (c.y < 0) missing += " Y";
    if (c.z < 0) missing += " Z";
    return fail("no" + missing + " column");
  }
  const int channels = (c.r >= 0) + (c.g >= 0) + (c.b >= 0);
  if (channels != 0 && channels != 3) {
    return fail("colour is incomplete (needs R, G and B columns)");
  }
  return c;
}

struct LineCursor {
  std::string_view text;
  std::size_t pos = 0;
  int line_no = 0;
  // Next line, trimmed (CR included); false at the end.
  bool Next(std::string_view* line) {
    if (pos >= text.size()) return false;
    const void* nl = std::memchr(text.data() + pos, '\n', text.size() - pos);
    const std::size_t end = nl ? static_cast<const char*>(nl) - text.data() : text.size();
    *line = TrimSpaces(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    return true;
  }
};

// A lone non-negative integer: a PTS count line.
std::optional<std::uint64_t> CountLine(const std::vector<std::string_view>& fields) {
  if (fields.size() != 1) return std::nullopt;
  const auto v = ParseDouble(fields[0]);
  if (!v || *v < 0 || *v != std::floor(*v) || *v > 1e15) return std::nullopt;
  return static_cast<std::uint64_t>(*v);
}

std::string LowerExtension(const std::string& path) {
  return Lower(std::filesystem::path(path).extension().string());
}

}  // namespace

void ReadText(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity) {
  const std::string& path = file.path();
  std::string_view text(file.chars(), file.size());
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) text.remove_prefix(3);
  const std::string ext = LowerExtension(path);
  LineCursor cursor{text};
  ScanInfo& info = builder->scan().info;

  // ---- Before the first data row: header, comments, PTS count lines. ----
  std::vector<std::string_view> fields;
  std::vector<std::string_view> header;  // names of the header line, if any
  int header_line = 0;
  std::vector<std::string_view> comment_header;  // last comment line, maybe "//X,Y,Z,R,G,B"
  int comment_line = 0;
  int extra_word_line = 0;  // a second line of words before any data
  std::string_view extra_word;
  std::uint64_t declared = 0;
  bool saw_count_line = false;
  bool comma = false;
  std::string_view line;
  bool have_row = false;
  while (cursor.Next(&line)) {
    if (line.empty()) continue;
    fields.clear();
    // At most kMaxColumns + 1 fields are kept: a huge line of garbage must not allocate much.
    const auto keep = [&](std::string_view f) {
      if (fields.size() <= kMaxColumns) fields.push_back(f);
    };
    bool c = false;
    if (IsComment(line)) {
      ForEachField(StripCommentMark(line), &c, keep);
      comment_header = fields;
      comment_line = cursor.line_no;
      continue;
    }
    ForEachField(line, &c, keep);
    std::optional<std::string_view> word;  // the first field that is not a number
    for (auto f : fields) {
      if (!ParseDouble(f)) {
        word = f;
        break;
      }
    }
    if (word) {
      if (header.empty() && header_line == 0) {
        header = fields;
        header_line = cursor.line_no;
      } else if (extra_word_line == 0) {
        extra_word_line = cursor.line_no;
        extra_word = *word;
      }
      continue;
    }
    if (const auto n = CountLine(fields)) {
      declared += *n;
      saw_count_line = true;
      continue;
    }
    comma = c;
    have_row = true;
    break;
  }
  if (!have_row) {
    throw InputError(header_line > 0 ? "no numeric rows (a text point cloud needs rows of numbers "
                                       "x y z ...; line " +
                                           std::to_string(header_line) + " is words)"
                                     : std::string("no numeric rows"),
                     path);
  }
  if (extra_word_line > 0) {
    throw InputError("line " + std::to_string(extra_word_line) + ": not a number '" +
                         std::string(extra_word) + "' (only one header line is allowed)",
                     path);
  }
  const int first_row_line = cursor.line_no;
  const std::size_t ncols = fields.size();
  if (ncols > kMaxColumns) {
    throw InputError("line " + std::to_string(first_row_line) + ": more than " +
                         std::to_string(kMaxColumns) + " columns",
                     path);
  }

  // ---- Column mapping. ----
  const bool is_pts = saw_count_line || ext == ".pts";
  Columns cols;
  if (header_line > 0) {
    cols = *MapNames(header, /*strict=*/true, header_line, path);
    if (cols.count != ncols) {
      throw InputError("text header (line " + std::to_string(header_line) + ") names " +
                           std::to_string(cols.count) + " columns, line " +
                           std::to_string(first_row_line) + " has " + std::to_string(ncols),
                       path);
    }
  } else if (auto c = comment_header.empty()
                          ? std::nullopt
                          : MapNames(comment_header, /*strict=*/false, comment_line, path);
             c && c->count == ncols) {
    cols = *c;  // e.g. CloudCompare's "//X,Y,Z,R,G,B"
  } else {
    if (ncols < 3) {
      throw InputError("line " + std::to_string(first_row_line) + ": " + std::to_string(ncols) +
                           (ncols == 1 ? " column" : " columns") + ", at least 3 (x y z) expected",
                       path);
    }
    cols = ByCount(ncols);
    if (ncols == 4 && !is_pts) {
      builder->Warn("no header line: columns taken as x y z intensity");
    } else if (ncols == 7 && !is_pts) {
      builder->Warn("no header line: columns taken as x y z intensity r g b");
    } else if (ncols == 5 || ncols > 7) {
      builder->Warn("no header line: " + std::to_string(ncols) +
                    " columns, taken as x y z (the others are ignored)");
    }
  }

  // ---- Rows. ----
  // Estimated row count from the first row's length, for one allocation; bounded by the file
  // (a row takes at least 6 bytes, "0 0 0\n").
  const std::size_t row_start = cursor.pos - std::min(cursor.pos, line.size() + 1);
  const std::size_t remaining = text.size() - std::min(text.size(), row_start);
  const std::size_t estimate =
      std::min<std::size_t>(remaining / 6 + 1, remaining / (line.size() + 1) * 21 / 20 + 16);
  PointVector& points = builder->scan().cloud.points;
  const std::size_t first = points.size();
  builder->Reserve(first + estimate);
  std::vector<float> raw_color;  // r g b of each kept point, mapped to 8 bits at the end
  if (cols.has_color()) raw_color.reserve(3 * estimate);
  IntensityVector inten(intensity->get_allocator());  // of each kept point, used without colour
  if (cols.intensity >= 0) inten.reserve(estimate);
  float color_min = 0, color_max = 0;

  std::vector<double> values(ncols);
  std::uint64_t rows = 0;
  bool first_row = true;
  do {
    if (!first_row) {
      if (line.empty() || IsComment(line)) continue;
    }
    // Parse in place: fields beyond ncols are counted, not stored.
    std::size_t k = 0;
    std::string_view bad;  // the first field that is not a number
    bool has_bad = false;
    bool c = false;
    const std::size_t n = ForEachField(line, &c, [&](std::string_view f) {
      if (k < ncols) {
        const auto v = ParseDouble(f);
        if (v) {
          values[k] = *v;
        } else if (!has_bad) {
          bad = f;
          has_bad = true;
        }
      }
      ++k;
    });
    first_row = false;
    if (n == 1 && ncols > 1 && !has_bad) {
      // Another scan's count line in a multi-scan PTS file.
      const double v = values[0];
      if (v >= 0 && v == std::floor(v) && v <= 1e15) {
        declared += static_cast<std::uint64_t>(v);
        saw_count_line = true;
        continue;
      }
    }
    if (n != ncols) {
      throw InputError("line " + std::to_string(cursor.line_no) + ": " + std::to_string(n) +
                           (n == 1 ? " column, " : " columns, ") + std::to_string(ncols) +
                           " expected (as in line " + std::to_string(first_row_line) + ")",
                       path);
    }
    if (has_bad) {
      throw InputError("line " + std::to_string(cursor.line_no) +
                           (bad.empty() ? std::string(": empty field")
                                        : ": not a number '" + std::string(bad) + "'"),
                       path);
    }
    const std::uint64_t index = rows++;
    if (!builder->Add(values[cols.x], values[cols.y], values[cols.z], 0, 0, 0, index)) continue;
    if (cols.has_color()) {
      for (int ch : {cols.r, cols.g, cols.b}) {
        const float v = static_cast<float>(values[ch]);
        raw_color.push_back(v);
        color_min = std::min(color_min, v);
        color_max = std::max(color_max, v);
      }
    }
    if (cols.intensity >= 0) inten.push_back(static_cast<float>(values[cols.intensity]));
  } while (cursor.Next(&line));

  // ---- Colour. ----
  bool has_color = cols.has_color();
  if (has_color && color_min < 0 && !cols.from_names) {
    // Guessed from the column count, but colours are never negative: normals, most likely.
    builder->Warn("columns " + std::to_string(cols.r + 1) + "-" + std::to_string(cols.b + 1) +
                  " hold negative values, so they are not taken as r g b");
    has_color = false;
  }
  if (has_color) {
    // 0-255 integers; > 255 means 16-bit values (>> 8); all within [0, 1] means float colours.
    double scale = 1.0;
    int shift = 0;
    if (color_max > 255.0f) {
      shift = ColorShiftFor16Bit(static_cast<unsigned>(std::min(color_max, 65535.0f)));
      info.color_bits = 16;
      info.color_source = ColorSource::kRgb16;
    } else if (color_max > 0.0f && color_max <= 1.0f) {
      scale = 255.0;
      info.color_bits = 32;
      info.color_source = ColorSource::kRgbFloat;
    } else {
      info.color_bits = 8;
      info.color_source = ColorSource::kRgb8;
    }
    auto to_byte = [&](float v) -> std::uint8_t {
      double d = shift > 0 ? std::floor(v / (1 << shift)) : v * scale + 0.5;
      if (!(d > 0)) return 0;  // also NaN
      return d >= 255 ? 255 : static_cast<std::uint8_t>(d);
    };
    for (std::size_t k = 0; 3 * k < raw_color.size(); ++k) {
      Point& p = points[first + k];
      p.r = to_byte(raw_color[3 * k]);
      p.g = to_byte(raw_color[3 * k + 1]);
      p.b = to_byte(raw_color[3 * k + 2]);
    }
    info.has_color = true;
  } else if (cols.intensity >= 0) {
    *intensity = std::move(inten);
  }

  // ---- Info. ----
  if (saw_count_line) {
    info.declared_points = declared;
    if (declared != rows) {
      builder->Warn("PTS count line declares " + std::to_string(declared) + " points, " +
                    std::to_string(rows) + " rows present");
    }
  }
  if (is_pts)
    info.format = "text pts";
  else if (comma || ext == ".csv")
    info.format = "text csv";
  else if (has_color)
    info.format = "text xyzrgb";
  else
    info.format = "text xyz";
}

}  // namespace autotour::io
