#include "autotour/features/max_filter.h"

#include <algorithm>

namespace autotour::features {

void MaxFilter(int width, int height, int r, std::vector<float>* data, std::vector<float>* tmp) {
  if (r <= 0) return;
  tmp->resize(data->size());
  float* d = data->data();
  float* t = tmp->data();
  for (int v = 0; v < height; ++v) {
    const float* src = d + static_cast<std::size_t>(v) * width;
    float* dst = t + static_cast<std::size_t>(v) * width;
    std::copy(src, src + width, dst);
    for (int j = 1; j <= r; ++j) {
      // dst[u] = max(dst[u], src[u + j], src[u - j]) where those exist (the clamped index
      // repeats an edge pixel, already in the window).
      for (int u = 0; u + j < width; ++u) dst[u] = std::max(dst[u], src[u + j]);
      for (int u = j; u < width; ++u) dst[u] = std::max(dst[u], src[u - j]);
    }
  }
  for (int v = 0; v < height; ++v) {
    float* dst = d + static_cast<std::size_t>(v) * width;
    const int lo = std::max(0, v - r), hi = std::min(height - 1, v + r);
    std::copy(t + static_cast<std::size_t>(lo) * width,
              t + static_cast<std::size_t>(lo + 1) * width, dst);
    for (int j = lo + 1; j <= hi; ++j) {
      const float* src = t + static_cast<std::size_t>(j) * width;
      for (int u = 0; u < width; ++u) dst[u] = std::max(dst[u], src[u]);
    }
  }
}

}  // namespace autotour::features
