#include "autotour/io/image_io.h"

#include <png.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "autotour/core/error.h"

namespace autotour::io {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

File OpenForWrite(const std::string& tmp, const std::string& path) {
  File f(std::fopen(tmp.c_str(), "wb"));
  if (!f) throw InputError(std::string("cannot write: ") + std::strerror(errno), path);
  return f;
}

void Commit(File f, const std::string& tmp, const std::string& path, bool ok) {
  ok = (std::fclose(f.release()) == 0) && ok;
  if (!ok) {
    std::filesystem::remove(tmp);
    throw InputError("write failed (disk full?)", path);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

void WritePng(const std::string& path, int width, int height, int channels,
              const std::uint8_t* pixels) {
  AT_CHECK(channels == 1 || channels == 3 || channels == 4);
  const std::string tmp = path + ".tmp";
  File f = OpenForWrite(tmp, path);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  volatile bool ok = png != nullptr && info != nullptr;  // volatile: survives libpng's longjmp
  if (ok && setjmp(png_jmpbuf(png)) == 0) {
    png_init_io(png, f.get());
    png_set_compression_level(png, 3);  // fast; frames are written every step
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
  Commit(std::move(f), tmp, path, ok);
}

PngImage ReadPng(const std::string& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) throw InputError("cannot open PNG", path);
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  PngImage image;
  if (setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InputError("not a readable PNG", path);
  }
  png_init_io(png, f.get());
  png_read_info(png, info);
  png_set_expand(png);
  png_set_strip_16(png);
  png_read_update_info(png, info);
  image.width = static_cast<int>(png_get_image_width(png, info));
  image.height = static_cast<int>(png_get_image_height(png, info));
  image.channels = png_get_channels(png, info);
  image.pixels.resize(static_cast<std::size_t>(image.width) * image.height * image.channels);
  for (int y = 0; y < image.height; ++y) {
    png_read_row(png,
                 image.pixels.data() + static_cast<std::size_t>(y) * image.width * image.channels,
                 nullptr);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

void WritePfm(const std::string& path, int width, int height, const float* values) {
  const std::string tmp = path + ".tmp";
  File f = OpenForWrite(tmp, path);
  // Negative scale = little-endian.
  bool ok = std::fprintf(f.get(), "Pf\n%d %d\n-1.0\n", width, height) > 0;
  for (int y = height - 1; ok && y >= 0; --y) {
    ok = std::fwrite(values + static_cast<std::size_t>(y) * width, sizeof(float), width, f.get()) ==
         static_cast<std::size_t>(width);
  }
  Commit(std::move(f), tmp, path, ok);
}

std::vector<float> ReadPfm(const std::string& path, int* width, int* height) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) throw InputError("cannot open PFM", path);
  char magic[3] = {};
  float scale = 0;
  if (std::fscanf(f.get(), "%2s %d %d %f", magic, width, height, &scale) != 4 ||
      std::strcmp(magic, "Pf") != 0 || *width <= 0 || *height <= 0 || scale >= 0) {
    throw InputError("not a little-endian grey PFM", path);
  }
  std::fgetc(f.get());
  std::vector<float> v(static_cast<std::size_t>(*width) * *height);
  for (int y = *height - 1; y >= 0; --y) {
    if (std::fread(v.data() + static_cast<std::size_t>(y) * *width, sizeof(float), *width,
                   f.get()) != static_cast<std::size_t>(*width)) {
      throw InputError("truncated PFM", path);
    }
  }
  return v;
}

}  // namespace autotour::io
