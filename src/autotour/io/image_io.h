#pragma once

// Image files: 8-bit RGB/grey PNG (libpng) and float PFM (Netpbm's portable float map, the
// standard single-channel float image read by OpenCV, GIMP and ImageMagick). Writes go to
// "<path>.tmp" and are renamed, so a reader never sees a partial image.

#include <cstdint>
#include <string>
#include <vector>

namespace autotour::io {

// `pixels` row-major, top row first, `channels` 1 (grey), 3 (RGB) or 4 (RGBA).
void WritePng(const std::string& path, int width, int height, int channels,
              const std::uint8_t* pixels);

struct PngImage {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
};
// Reads an 8-bit PNG (grey, RGB or RGBA; palettes and 16 bits are converted).
PngImage ReadPng(const std::string& path);

// Single-channel PFM ("Pf"), little-endian; rows stored bottom-to-top as the format requires.
// Non-finite values (background at +inf) are written as they are.
void WritePfm(const std::string& path, int width, int height, const float* values);
std::vector<float> ReadPfm(const std::string& path, int* width, int* height);

}  // namespace autotour::io
