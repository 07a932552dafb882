#pragma once

// A rendered view: what the controller sees at one pose. All buffers are row-major, top row first,
// width * height entries (rgb: 3 per pixel). Pixel (u, v) has its centre at integer coordinates.

#include <cstdint>
#include <vector>

namespace autotour::render {

inline constexpr std::uint32_t kNoPoint = 0xffffffffu;

enum class PixelSource : std::uint8_t {
  kBackground = 0,  // no point: white, depth +inf (unscanned, sky, outside the scan)
  kPoint = 1,       // covered by a point's splat
  kFilled = 2,      // a sampling gap closed by hole filling (colour and depth interpolated)
};

struct Frame {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;        // 8-bit RGB; background white (255, 255, 255)
  std::vector<float> luminance;         // Y = 0.299 R + 0.587 G + 0.114 B on 0..255
  std::vector<float> depth;             // pinhole: z in the camera frame; equirectangular: range;
                                        // scene units; +inf on background
  std::vector<std::uint32_t> point_id;  // index of the point seen (kNoPoint if none)
  std::vector<PixelSource> source;      // how each pixel got its value

  std::size_t pixels() const { return static_cast<std::size_t>(width) * height; }
  void Resize(int w, int h);
  // Fraction of pixels that show the scene (kPoint or kFilled).
  double Coverage() const;
};

}  // namespace autotour::render
