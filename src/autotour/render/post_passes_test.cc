// The post passes (see-through removal, pull-push hole filling) against their plain, per-pixel
// reference versions (the first implementation, kept here as the specification): the vectorised
// strip filters must give the same bytes on every frame.
#include "autotour/render/post_passes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "tests/test_utils.h"

namespace autotour::render {
namespace {

// One pyramid level: colour (3 floats), depth, valid flag.
struct Level {
  int w = 0, h = 0;
  std::vector<float> rgb, depth;
  std::vector<std::uint8_t> valid;
  void Resize(int width, int height) {
    w = width;
    h = height;
    // Colour and depth are read only where `valid` is set, so only that is cleared.
    rgb.resize(3 * static_cast<std::size_t>(w) * h);
    depth.resize(static_cast<std::size_t>(w) * h);
    valid.assign(static_cast<std::size_t>(w) * h, 0);
  }
};

// Relative depth band of the front-most surface within a 2x2 block (10 %).
constexpr float kFrontBand = 1.10f;

void RemoveSeeThroughReference(int radius, double band, Frame* frame, int threads) {
  const int W = frame->width, H = frame->height;
  const float factor = static_cast<float>(1.0 + band);
  // Buffers kept per thread across frames: fresh allocations cost more in page faults (this VM)
  // than the passes themselves.
  // (Bound to references: a lambda run by a worker thread would otherwise see that thread's own
  // thread_local instances.)
  thread_local std::vector<std::uint8_t> hidden_buffer;
  std::vector<std::uint8_t>& hidden = hidden_buffer;
  hidden.assign(frame->pixels(), 0);
  // A nearer scene pixel at (x + d * dx + o * dy, y + d * dy + o * dx), d in [1, radius], o in
  // [-1, 1]: a strip three pixels wide, so that regularly spaced gaps (whole empty rows between
  // the rows of a sparse near surface) are still seen as enclosed.
  auto nearer_towards = [&](int x, int y, int dx, int dy, float limit) {
    for (int d = 1; d <= radius; ++d) {
      for (int o = -1; o <= 1; ++o) {
        const int xx = x + d * dx + o * dy, yy = y + d * dy + o * dx;
        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
        const std::size_t j = static_cast<std::size_t>(yy) * W + xx;
        if (frame->source[j] != PixelSource::kBackground && frame->depth[j] * factor < limit)
          return true;
      }
    }
    return false;
  };
  // Fast rejection: the minimum depth over the (2 radius + 1)^2 window (separable min filter,
  // background at +inf). A pixel no farther than factor * that minimum cannot be hidden.
  thread_local std::vector<float> row_min_buffer, win_min_buffer;
  std::vector<float>& row_min = row_min_buffer;
  std::vector<float>& win_min = win_min_buffer;
  row_min.resize(frame->pixels());
  win_min.resize(frame->pixels());
  for (int y = 0; y < H; ++y) {
    const float* d = frame->depth.data() + static_cast<std::size_t>(y) * W;
    float* out = row_min.data() + static_cast<std::size_t>(y) * W;
    for (int x = 0; x < W; ++x) {
      float m = d[x];
      for (int k = std::max(0, x - radius); k <= std::min(W - 1, x + radius); ++k)
        m = std::min(m, d[k]);
      out[x] = m;
    }
  }
  for (int y = 0; y < H; ++y) {
    float* out = win_min.data() + static_cast<std::size_t>(y) * W;
    for (int x = 0; x < W; ++x) out[x] = row_min[static_cast<std::size_t>(y) * W + x];
    for (int k = std::max(0, y - radius); k <= std::min(H - 1, y + radius); ++k) {
      const float* r = row_min.data() + static_cast<std::size_t>(k) * W;
      for (int x = 0; x < W; ++x) out[x] = std::min(out[x], r[x]);
    }
  }
  {
    const std::size_t y_begin = 0, y_end = static_cast<std::size_t>(H);
    for (int y = static_cast<int>(y_begin); y < static_cast<int>(y_end); ++y) {
      for (int x = 0; x < W; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * W + x;
        if (frame->source[i] == PixelSource::kBackground) continue;
        const float z = frame->depth[i];
        if (!(win_min[i] * factor < z)) continue;
        // A nearer surface on all four sides within the radius: this pixel looks through a gap.
        hidden[i] = nearer_towards(x, y, -1, 0, z) && nearer_towards(x, y, 1, 0, z) &&
                    nearer_towards(x, y, 0, -1, z) && nearer_towards(x, y, 0, 1, z);
      }
    }
  }
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    if (!hidden[i]) continue;
    frame->source[i] = PixelSource::kBackground;
    frame->depth[i] = std::numeric_limits<float>::infinity();
    frame->point_id[i] = kNoPoint;
    frame->rgb[3 * i] = frame->rgb[3 * i + 1] = frame->rgb[3 * i + 2] = 255;
  }
}

void FillHolesReference(int levels, Frame* frame, int threads) {
  if (levels <= 0) return;
  const int W = frame->width, H = frame->height;
  thread_local std::vector<Level> pyramid_buffer;  // reused across frames (see RemoveSeeThrough)
  std::vector<Level>& pyr = pyramid_buffer;
  if (static_cast<int>(pyr.size()) < levels + 1) pyr.resize(levels + 1);
  pyr[0].Resize(W, H);
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    if (frame->source[i] == PixelSource::kBackground) continue;
    pyr[0].valid[i] = 1;
    pyr[0].depth[i] = frame->depth[i];
    for (int c = 0; c < 3; ++c) pyr[0].rgb[3 * i + c] = frame->rgb[3 * i + c];
  }
  // Pull: average the front-most valid children of each 2x2 block.
  for (int l = 1; l <= levels; ++l) {
    const Level& f = pyr[l - 1];
    Level& c = pyr[l];
    c.Resize((f.w + 1) / 2, (f.h + 1) / 2);
    for (int y = 0; y < c.h; ++y) {
      for (int x = 0; x < c.w; ++x) {
        float dmin = std::numeric_limits<float>::infinity();
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int fx = 2 * x + dx, fy = 2 * y + dy;
            if (fx < f.w && fy < f.h && f.valid[fy * f.w + fx])
              dmin = std::min(dmin, f.depth[fy * f.w + fx]);
          }
        if (!std::isfinite(dmin)) continue;
        float sum[3] = {0, 0, 0}, dsum = 0;
        int n = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int fx = 2 * x + dx, fy = 2 * y + dy;
            if (fx >= f.w || fy >= f.h) continue;
            const int fi = fy * f.w + fx;
            if (!f.valid[fi] || f.depth[fi] > dmin * kFrontBand) continue;
            for (int k = 0; k < 3; ++k) sum[k] += f.rgb[3 * fi + k];
            dsum += f.depth[fi];
            ++n;
          }
        const int ci = y * c.w + x;
        c.valid[ci] = 1;
        c.depth[ci] = dsum / n;
        for (int k = 0; k < 3; ++k) c.rgb[3 * ci + k] = sum[k] / n;
      }
    }
  }
  // Push: invalid pixels take their parent's value, from the coarsest level down.
  for (int l = levels; l >= 1; --l) {
    const Level& c = pyr[l];
    Level& f = pyr[l - 1];
    for (int y = 0; y < f.h; ++y) {
      for (int x = 0; x < f.w; ++x) {
        const int fi = y * f.w + x;
        if (f.valid[fi]) continue;
        const int ci = (y / 2) * c.w + (x / 2);
        if (!c.valid[ci]) continue;
        f.valid[fi] = 2;  // filled
        f.depth[fi] = c.depth[ci];
        for (int k = 0; k < 3; ++k) f.rgb[3 * fi + k] = c.rgb[3 * ci + k];
      }
    }
  }
  // Accept a filled pixel only inside a surface: scene pixels on both sides of it, left and right
  // or above and below, within the fill radius R (in bands R/2 wide). Edges of unscanned regions
  // thus stay where they are. Counts come from a summed-area table of the scene mask.
  const int radius = 1 << levels, band = std::max(1, radius / 2);
  const Level& base = pyr[0];
  thread_local std::vector<std::uint32_t> sat_buffer;
  std::vector<std::uint32_t>& sat = sat_buffer;
  sat.assign(static_cast<std::size_t>(W + 1) * (H + 1), 0);
  for (int y = 0; y < H; ++y) {
    std::uint32_t row = 0;
    for (int x = 0; x < W; ++x) {
      row += frame->source[static_cast<std::size_t>(y) * W + x] != PixelSource::kBackground;
      sat[static_cast<std::size_t>(y + 1) * (W + 1) + x + 1] =
          sat[static_cast<std::size_t>(y) * (W + 1) + x + 1] + row;
    }
  }
  // Scene pixels in [x0, x1] x [y0, y1], clipped to the image.
  auto count = [&](int x0, int y0, int x1, int y1) -> std::uint32_t {
    x0 = std::max(x0, 0);
    y0 = std::max(y0, 0);
    x1 = std::min(x1, W - 1);
    y1 = std::min(y1, H - 1);
    if (x0 > x1 || y0 > y1) return 0;
    auto at = [&](int x, int y) { return sat[static_cast<std::size_t>(y) * (W + 1) + x]; };
    return at(x1 + 1, y1 + 1) - at(x0, y1 + 1) - at(x1 + 1, y0) + at(x0, y0);
  };
  thread_local std::vector<std::uint8_t> accept_buffer;
  std::vector<std::uint8_t>& accept = accept_buffer;
  accept.assign(frame->pixels(), 0);
  {
    const std::size_t y_begin = 0, y_end = static_cast<std::size_t>(H);
    for (int y = static_cast<int>(y_begin); y < static_cast<int>(y_end); ++y) {
      for (int x = 0; x < W; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * W + x;
        if (base.valid[i] != 2) continue;
        const bool horizontal = count(x - radius, y - band, x - 1, y + band) > 0 &&
                                count(x + 1, y - band, x + radius, y + band) > 0;
        const bool vertical = count(x - band, y - radius, x + band, y - 1) > 0 &&
                              count(x - band, y + 1, x + band, y + radius) > 0;
        accept[i] = horizontal || vertical;
      }
    }
  }
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    if (!accept[i]) continue;
    frame->source[i] = PixelSource::kFilled;
    frame->depth[i] = base.depth[i];
    frame->point_id[i] = kNoPoint;
    for (int k = 0; k < 3; ++k) {
      frame->rgb[3 * i + k] =
          static_cast<std::uint8_t>(std::clamp(base.rgb[3 * i + k] + 0.5f, 0.0f, 255.0f));
    }
  }
}

// A random frame: blobs of scene pixels at a few depth layers, with sampling gaps and empty
// regions, like a sparse splatted view.
Frame RandomFrame(int w, int h, std::uint32_t seed, double fill) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Frame f;
  f.Resize(w, h);
  // Depth layers: a far wall everywhere, a near object over a random box.
  const int bx0 = static_cast<int>(u(rng) * w / 2), by0 = static_cast<int>(u(rng) * h / 2);
  const int bx1 = bx0 + w / 3, by1 = by0 + h / 3;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const bool near = x >= bx0 && x < bx1 && y >= by0 && y < by1;
      const bool hole = (x / 13 + y / 11) % 7 == 3;  // unscanned patches
      if (hole || u(rng) > (near ? 0.6 : fill)) {
        f.rgb[3 * i] = f.rgb[3 * i + 1] = f.rgb[3 * i + 2] = 255;
        f.depth[i] = std::numeric_limits<float>::infinity();
        f.point_id[i] = kNoPoint;
        f.source[i] = PixelSource::kBackground;
        continue;
      }
      const float z = near ? 1.0f + 0.05f * u(rng) : 3.0f + 0.5f * u(rng);
      f.depth[i] = z;
      f.point_id[i] = static_cast<std::uint32_t>(i);
      f.source[i] = PixelSource::kPoint;
      for (int k = 0; k < 3; ++k) f.rgb[3 * i + k] = static_cast<std::uint8_t>(rng() % 256);
    }
  }
  return f;
}

void ExpectSameFrame(const Frame& a, const Frame& b) {
  ASSERT_EQ(a.pixels(), b.pixels());
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.point_id, b.point_id);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(std::memcmp(a.depth.data(), b.depth.data(), a.pixels() * sizeof(float)), 0);
}

TEST(PostPasses, SeeThroughRemovalMatchesTheReference) {
  std::size_t removed = 0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const int w = 40 + static_cast<int>(seed * 13 % 200), h = 30 + static_cast<int>(seed * 7 % 150);
    for (const int radius : {1, 2, 4}) {
      Frame fast = RandomFrame(w, h, seed, 0.5 + 0.02 * seed), slow = fast;
      RemoveSeeThrough(radius, 0.1, &fast);
      RemoveSeeThroughReference(radius, 0.1, &slow, 1);
      ExpectSameFrame(fast, slow);
      Frame before = RandomFrame(w, h, seed, 0.5 + 0.02 * seed);
      for (std::size_t i = 0; i < fast.pixels(); ++i) removed += before.source[i] != fast.source[i];
    }
  }
  EXPECT_GT(removed, 1000u);  // the frames do exercise the removal
}

TEST(PostPasses, HoleFillingMatchesTheReference) {
  std::size_t filled = 0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const int w = 40 + static_cast<int>(seed * 13 % 200), h = 30 + static_cast<int>(seed * 7 % 150);
    for (const int levels : {1, 2, 3, 4}) {
      Frame fast = RandomFrame(w, h, seed, 0.3 + 0.03 * seed), slow = fast;
      FillHoles(levels, &fast);
      FillHolesReference(levels, &slow, 1);
      ExpectSameFrame(fast, slow);
      for (std::size_t i = 0; i < fast.pixels(); ++i)
        filled += fast.source[i] == PixelSource::kFilled;
    }
  }
  EXPECT_GT(filled, 10000u);
}

}  // namespace
}  // namespace autotour::render
