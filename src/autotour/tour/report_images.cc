#include "autotour/tour/report_images.h"

#include <png.h>

#include <algorithm>
#include <cmath>

#include "autotour/core/error.h"

namespace autotour::tour {
namespace {

void AppendToString(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), length);
}

void NoFlush(png_structp) {}

}  // namespace

Thumbnail MakeThumbnail(int step, const render::Frame& frame, int max_width) {
  if (frame.width <= 0 || frame.height <= 0 || frame.rgb.size() < frame.pixels() * 3) {
    Thumbnail t;
    t.step = step;
    return t;
  }
  return MakeThumbnail(step, frame.width, frame.height, frame.rgb.data(), max_width);
}

Thumbnail MakeThumbnail(int step, int width, int height, const std::uint8_t* rgb, int max_width) {
  AT_CHECK(max_width >= 1);
  Thumbnail t;
  t.step = step;
  if (width <= 0 || height <= 0) return t;
  const int f = std::max(1, (width + max_width - 1) / max_width);
  t.width = std::max(1, width / f);
  t.height = std::max(1, height / f);
  if (f == 1) {
    t.rgb.assign(rgb, rgb + static_cast<std::size_t>(width) * height * 3);
    return t;
  }
  t.rgb.resize(static_cast<std::size_t>(t.width) * t.height * 3);
  for (int y = 0; y < t.height; ++y) {
    for (int x = 0; x < t.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        int sum = 0, n = 0;
        for (int dy = 0; dy < f; ++dy) {
          for (int dx = 0; dx < f; ++dx) {
            const int sx = x * f + dx, sy = y * f + dy;
            if (sx >= width || sy >= height) continue;
            sum += rgb[(static_cast<std::size_t>(sy) * width + sx) * 3 + c];
            ++n;
          }
        }
        t.rgb[(static_cast<std::size_t>(y) * t.width + x) * 3 + c] =
            static_cast<std::uint8_t>((sum + n / 2) / std::max(n, 1));
      }
    }
  }
  return t;
}

CoverageOverlay ComputeCoverageOverlay(const std::vector<Eigen::Vector3d>& seen,
                                       const std::vector<Eigen::Vector3d>& unseen,
                                       const CameraFrame& frame, double cell, int max_side) {
  CoverageOverlay o;
  if (seen.empty() && unseen.empty()) return o;
  double a_lo = std::numeric_limits<double>::infinity(), a_hi = -a_lo, b_lo = a_lo, b_hi = -a_lo;
  for (const auto* list : {&seen, &unseen}) {
    for (const Eigen::Vector3d& x : *list) {
      a_lo = std::min(a_lo, x.dot(frame.f0));
      a_hi = std::max(a_hi, x.dot(frame.f0));
      b_lo = std::min(b_lo, x.dot(frame.l0));
      b_hi = std::max(b_hi, x.dot(frame.l0));
    }
  }
  o.cell = std::max({cell, (a_hi - a_lo) / max_side, (b_hi - b_lo) / max_side, 1e-9});
  o.a_min = a_lo - 0.5 * o.cell;
  o.b_min = b_lo - 0.5 * o.cell;
  o.width = std::clamp(static_cast<int>(std::ceil((a_hi - a_lo) / o.cell)) + 1, 1, max_side + 1);
  o.height = std::clamp(static_cast<int>(std::ceil((b_hi - b_lo) / o.cell)) + 1, 1, max_side + 1);
  std::vector<std::uint32_t> count_seen(static_cast<std::size_t>(o.width) * o.height, 0),
      total(count_seen.size(), 0);
  auto cell_of = [&](const Eigen::Vector3d& x) {
    const int i =
        std::clamp(static_cast<int>((x.dot(frame.f0) - o.a_min) / o.cell), 0, o.width - 1);
    const int j =
        std::clamp(static_cast<int>((x.dot(frame.l0) - o.b_min) / o.cell), 0, o.height - 1);
    return static_cast<std::size_t>(o.height - 1 - j) * o.width + i;
  };
  for (const Eigen::Vector3d& x : seen) {
    const std::size_t c = cell_of(x);
    ++count_seen[c];
    ++total[c];
  }
  for (const Eigen::Vector3d& x : unseen) ++total[cell_of(x)];
  o.rgba.assign(4 * total.size(), 0);
  for (std::size_t c = 0; c < total.size(); ++c) {
    if (total[c] == 0) continue;
    const double f = static_cast<double>(count_seen[c]) / total[c];
    o.rgba[4 * c + 0] = static_cast<std::uint8_t>(std::lround(220 * (1 - f) + 20 * f));
    o.rgba[4 * c + 1] = static_cast<std::uint8_t>(std::lround(50 * (1 - f) + 170 * f));
    o.rgba[4 * c + 2] = static_cast<std::uint8_t>(std::lround(40 * (1 - f) + 70 * f));
    o.rgba[4 * c + 3] = 120;
  }
  return o;
}

TopDownMap ComputeTopDownMap(const PointCloud& cloud, const CameraFrame& frame, int max_side) {
  AT_CHECK(max_side >= 1);
  TopDownMap map;
  if (cloud.empty()) return map;
  // Coordinates relative to the origin in float-friendly doubles; the origin's (a, b) added back.
  const Eigen::Vector3d f0 = frame.f0, l0 = frame.l0;
  double a_lo = std::numeric_limits<double>::infinity(), a_hi = -a_lo, b_lo = a_lo, b_hi = -a_lo;
  for (const Point& p : cloud.points) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    const double a = x.dot(f0), b = x.dot(l0);
    a_lo = std::min(a_lo, a);
    a_hi = std::max(a_hi, a);
    b_lo = std::min(b_lo, b);
    b_hi = std::max(b_hi, b);
  }
  const double extent = std::max({a_hi - a_lo, b_hi - b_lo, 1e-9});
  map.cell = extent / max_side;
  map.width = std::clamp(static_cast<int>(std::ceil((a_hi - a_lo) / map.cell)), 1, max_side);
  map.height = std::clamp(static_cast<int>(std::ceil((b_hi - b_lo) / map.cell)), 1, max_side);
  std::vector<std::uint32_t> count(static_cast<std::size_t>(map.width) * map.height, 0);
  for (const Point& p : cloud.points) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    const int i = std::clamp(static_cast<int>((x.dot(f0) - a_lo) / map.cell), 0, map.width - 1);
    const int j = std::clamp(static_cast<int>((x.dot(l0) - b_lo) / map.cell), 0, map.height - 1);
    ++count[static_cast<std::size_t>(map.height - 1 - j) * map.width + i];
  }
  // A 3x3 box filter: at a cell size near the point spacing, single (empty or full) cells are
  // sampling noise; a cell is white only when its whole neighbourhood is empty.
  std::vector<float> density(count.size(), 0.0f);
  for (int y = 0; y < map.height; ++y) {
    for (int x = 0; x < map.width; ++x) {
      float sum = 0.0f;
      int n = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= map.width || yy >= map.height) continue;
          sum += static_cast<float>(count[static_cast<std::size_t>(yy) * map.width + xx]);
          ++n;
        }
      }
      density[static_cast<std::size_t>(y) * map.width + x] = sum / static_cast<float>(n);
    }
  }
  const float max_density = *std::max_element(density.begin(), density.end());
  const double norm = std::log1p(static_cast<double>(max_density));
  map.grey.resize(count.size());
  for (std::size_t k = 0; k < count.size(); ++k) {
    // White = empty; occupied cells from light grey (sparse) to near black (the densest).
    const double d =
        density[k] == 0.0f ? 0.0 : 0.12 + 0.73 * std::log1p(static_cast<double>(density[k])) / norm;
    map.grey[k] = static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - d)));
  }
  map.a_min = a_lo + cloud.origin.dot(f0);
  map.b_min = b_lo + cloud.origin.dot(l0);
  return map;
}

std::string EncodePng(int width, int height, int channels, const std::uint8_t* pixels) {
  AT_CHECK(channels == 1 || channels == 3 || channels == 4);
  AT_CHECK(width > 0 && height > 0);
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  volatile bool ok = png != nullptr && info != nullptr;  // volatile: survives libpng's longjmp
  if (ok && setjmp(png_jmpbuf(png)) == 0) {
    png_set_write_fn(png, &out, AppendToString, NoFlush);
    png_set_compression_level(png, 9);  // small report; encoded once
    const int type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                     : channels == 3 ? PNG_COLOR_TYPE_RGB
                                     : PNG_COLOR_TYPE_RGBA;
    png_set_IHDR(png, info, width, height, 8, type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < height; ++y) {
      png_write_row(png,
                    const_cast<png_bytep>(pixels + static_cast<std::size_t>(y) * width * channels));
    }
    png_write_end(png, nullptr);
  } else {
    ok = false;
  }
  png_destroy_write_struct(&png, &info);
  AT_CHECK_MSG(ok, "PNG encoding to memory failed");
  return out;
}

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (static_cast<std::uint8_t>(bytes[i]) << 16) |
                            (static_cast<std::uint8_t>(bytes[i + 1]) << 8) |
                            static_cast<std::uint8_t>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string PngDataUri(int width, int height, int channels, const std::uint8_t* pixels) {
  return "data:image/png;base64," + Base64(EncodePng(width, height, channels, pixels));
}

}  // namespace autotour::tour
