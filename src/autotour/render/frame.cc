#include "autotour/render/frame.h"

namespace autotour::render {

void Frame::Resize(int w, int h) {
  width = w;
  height = h;
  const std::size_t n = pixels();
  rgb.resize(3 * n);
  luminance.resize(n);
  depth.resize(n);
  point_id.resize(n);
  source.resize(n);
}

double Frame::Coverage() const {
  if (pixels() == 0) return 0.0;
  std::size_t covered = 0;
  for (PixelSource s : source) covered += s != PixelSource::kBackground;
  return static_cast<double>(covered) / static_cast<double>(pixels());
}

}  // namespace autotour::render
