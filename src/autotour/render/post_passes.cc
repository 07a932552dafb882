// The passes after the z-buffer is resolved: see-through removal, depth-aware pull-push hole
// filling (RenderOptions::see_through_band, fill_levels) and luminance.

#include "autotour/render/post_passes.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

namespace autotour::render {

void ComputeLuminance(Frame* frame) {
  const std::uint8_t* rgb = frame->rgb.data();
  float* y = frame->luminance.data();
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    y[i] = 0.299f * rgb[3 * i] + 0.587f * rgb[3 * i + 1] + 0.114f * rgb[3 * i + 2];
  }
}

namespace {

// Strip filters shared by the two post passes. For every pixel (x, y) they reduce (by `op`, min or
// max) the source image over four strips around it:
//   left  = columns [x - reach, x - 1] x rows [y - across, y + across],
//   right = columns [x + 1, x + reach] x rows [y - across, y + across],
//   up    = rows [y - reach, y - 1] x columns [x - across, x + across],
//   down  = rows [y + 1, y + reach] x columns [x - across, x + across],
// clipped to the image (outside pixels count as `pad`, the identity of `op`). Each strip is a
// separable box: first across the strip (rows or columns), then along it. Every inner loop runs
// along x over contiguous memory, so the compiler vectorises it (8 floats or 32 bytes per op).
// row_fn(y, left, right, up, down) receives the four reduced rows of output row y.
template <typename T>
struct StripBuffers {
  std::vector<T> across_cols, across_rows, padded, left, right, up, down;
};

template <typename T, typename Op, typename RowFn>
void StripFilters(const T* src, int W, int H, int across, int reach, T pad, Op op, RowFn row_fn) {
  // Reused across frames (fresh pages cost more than these passes in this VM).
  thread_local StripBuffers<T> b;
  const std::size_t n = static_cast<std::size_t>(W) * H;
  b.across_cols.resize(n);
  b.across_rows.resize(n);
  const int P = std::max(across, reach);
  b.padded.assign(static_cast<std::size_t>(W) + 2 * P, pad);
  for (auto* v : {&b.left, &b.right, &b.up, &b.down}) v->resize(W);
  // Reduces `in` over columns [x + lo, x + hi] into out (W values); in has W values.
  auto along_row = [&](const T* in, T* __restrict out, int lo, int hi) {
    T* __restrict p = b.padded.data() + P;
    std::copy(in, in + W, p);
    std::copy(p + lo, p + lo + W, out);
    for (int k = lo + 1; k <= hi; ++k) {
      const T* __restrict q = p + k;
      for (int x = 0; x < W; ++x) out[x] = op(out[x], q[x]);
    }
  };
  // Reduces rows [y + lo, y + hi] (clipped) of `in` into out.
  auto along_col = [&](const T* in, T* __restrict out, int y, int lo, int hi) {
    std::fill(out, out + W, pad);
    for (int k = std::max(0, y + lo); k <= std::min(H - 1, y + hi); ++k) {
      const T* __restrict r = in + static_cast<std::size_t>(k) * W;
      for (int x = 0; x < W; ++x) out[x] = op(out[x], r[x]);
    }
  };
  for (int y = 0; y < H; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * W;
    along_col(src, b.across_cols.data() + row, y, -across, across);
    along_row(src + row, b.across_rows.data() + row, -across, across);
  }
  for (int y = 0; y < H; ++y) {
    const T* cols = b.across_cols.data() + static_cast<std::size_t>(y) * W;
    along_row(cols, b.left.data(), -reach, -1);
    along_row(cols, b.right.data(), 1, reach);
    along_col(b.across_rows.data(), b.up.data(), y, -reach, -1);
    along_col(b.across_rows.data(), b.down.data(), y, 1, reach);
    row_fn(y, b.left.data(), b.right.data(), b.up.data(), b.down.data());
  }
}

struct MinOp {
  float operator()(float a, float b) const { return b < a ? b : a; }
};
struct MaxOp {
  std::uint8_t operator()(std::uint8_t a, std::uint8_t b) const { return a < b ? b : a; }
};

// One pull-push pyramid level (levels >= 1): colour (3 floats), depth, valid flag.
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

// Pull: the parent of each 2x2 block of valid children averages those within kFrontBand of the
// front-most one. `child_depth(i)` is +inf for an invalid child; `child_rgb(i, k)` its colour.
template <typename DepthFn, typename RgbFn>
void Pull(int fw, int fh, DepthFn child_depth, RgbFn child_rgb, Level* c) {
  c->Resize((fw + 1) / 2, (fh + 1) / 2);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int y = 0; y < c->h; ++y) {
    for (int x = 0; x < c->w; ++x) {
      int idx[4];
      float d[4];
      for (int k = 0; k < 4; ++k) {
        const int fx = 2 * x + (k & 1), fy = 2 * y + (k >> 1);
        const bool inside = fx < fw && fy < fh;
        idx[k] = inside ? fy * fw + fx : 0;
        d[k] = inside ? child_depth(idx[k]) : kInf;
      }
      const float dmin = std::min(std::min(d[0], d[1]), std::min(d[2], d[3]));
      if (dmin == kInf) continue;
      const float limit = dmin * kFrontBand;
      float sum[3] = {0, 0, 0}, dsum = 0;
      int n = 0;
      for (int k = 0; k < 4; ++k) {
        if (!(d[k] <= limit)) continue;
        for (int j = 0; j < 3; ++j) sum[j] += child_rgb(idx[k], j);
        dsum += d[k];
        ++n;
      }
      const int ci = y * c->w + x;
      c->valid[ci] = 1;
      c->depth[ci] = dsum / n;
      for (int j = 0; j < 3; ++j) c->rgb[3 * ci + j] = sum[j] / n;
    }
  }
}

}  // namespace

void RemoveSeeThrough(int radius, double band, Frame* frame, int threads) {
  (void)threads;  // vectorised single pass: ~0.1 ms at 320x240, not worth a thread
  const int W = frame->width, H = frame->height;
  const float factor = static_cast<float>(1.0 + band);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Depth of the scene pixels, +inf elsewhere.
  thread_local std::vector<float> scene_buffer;
  std::vector<float>& scene = scene_buffer;
  scene.resize(frame->pixels());
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    scene[i] = frame->source[i] == PixelSource::kBackground ? kInf : frame->depth[i];
  }
  // A pixel at depth z looks through a gap of a nearer surface when, on each of its four sides
  // within `radius` (in a strip three pixels wide, so that regularly spaced gaps such as whole
  // empty rows between the rows of a sparse near surface are still seen as enclosed), some scene
  // pixel has depth d with d (1 + band) < z, i.e. the strip's minimum depth m has m (1 + band) < z.
  StripFilters(
      scene.data(), W, H, /*across=*/1, radius, kInf, MinOp{},
      [&](int y, const float* left, const float* right, const float* up, const float* down) {
        const std::size_t row = static_cast<std::size_t>(y) * W;
        for (int x = 0; x < W; ++x) {
          const float z = scene[row + x];
          if (z == kInf || !(left[x] * factor < z) || !(right[x] * factor < z) ||
              !(up[x] * factor < z) || !(down[x] * factor < z)) {
            continue;
          }
          const std::size_t i = row + x;
          frame->source[i] = PixelSource::kBackground;
          frame->depth[i] = kInf;
          frame->point_id[i] = kNoPoint;
          frame->rgb[3 * i] = frame->rgb[3 * i + 1] = frame->rgb[3 * i + 2] = 255;
        }
      });
}

void FillHoles(int levels, Frame* frame, int threads) {
  (void)threads;  // ~0.3 ms at 320x240 on one core
  if (levels <= 0) return;
  const int W = frame->width, H = frame->height;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Levels 1..levels (level 0 is the frame itself); reused across frames.
  thread_local std::vector<Level> pyramid_buffer;
  std::vector<Level>& pyr = pyramid_buffer;
  if (static_cast<int>(pyr.size()) < levels + 1) pyr.resize(levels + 1);
  // Pull: level 1 from the frame's scene pixels, then each level from the one below.
  const PixelSource* source = frame->source.data();
  const float* depth = frame->depth.data();
  const std::uint8_t* rgb = frame->rgb.data();
  Pull(
      W, H, [&](int i) { return source[i] == PixelSource::kBackground ? kInf : depth[i]; },
      [&](int i, int k) { return static_cast<float>(rgb[3 * i + k]); }, &pyr[1]);
  for (int l = 2; l <= levels; ++l) {
    const Level& f = pyr[l - 1];
    Pull(
        f.w, f.h, [&](int i) { return f.valid[i] ? f.depth[i] : kInf; },
        [&](int i, int k) { return f.rgb[3 * i + k]; }, &pyr[l]);
  }
  // Push: invalid pixels take their parent's value, from the coarsest level down to level 1
  // (level 0 takes level 1's value below, where accepted).
  for (int l = levels; l >= 2; --l) {
    const Level& c = pyr[l];
    Level& f = pyr[l - 1];
    for (int y = 0; y < f.h; ++y) {
      for (int x = 0; x < f.w; ++x) {
        const int fi = y * f.w + x;
        const int ci = (y / 2) * c.w + (x / 2);
        if (f.valid[fi] || !c.valid[ci]) continue;
        f.valid[fi] = 2;  // filled
        f.depth[fi] = c.depth[ci];
        for (int k = 0; k < 3; ++k) f.rgb[3 * fi + k] = c.rgb[3 * ci + k];
      }
    }
  }
  // Accept a background pixel only inside a surface: scene pixels on both sides of it, left and
  // right or above and below, within the fill radius R (in bands R/2 wide). Edges of unscanned
  // regions thus stay where they are. The four strips are reduced by max over the scene mask.
  const int radius = 1 << levels, band = std::max(1, radius / 2);
  thread_local std::vector<std::uint8_t> mask_buffer;
  std::vector<std::uint8_t>& mask = mask_buffer;
  mask.resize(frame->pixels());
  for (std::size_t i = 0; i < frame->pixels(); ++i) mask[i] = source[i] != PixelSource::kBackground;
  const Level& l1 = pyr[1];
  StripFilters(mask.data(), W, H, band, radius, std::uint8_t{0}, MaxOp{},
               [&](int y, const std::uint8_t* left, const std::uint8_t* right,
                   const std::uint8_t* up, const std::uint8_t* down) {
                 const std::size_t row = static_cast<std::size_t>(y) * W;
                 const std::size_t parent_row = static_cast<std::size_t>(y / 2) * l1.w;
                 for (int x = 0; x < W; ++x) {
                   const std::size_t i = row + x;
                   if (mask[i] || !((left[x] & right[x]) | (up[x] & down[x]))) continue;
                   const std::size_t ci = parent_row + x / 2;
                   if (!l1.valid[ci]) continue;
                   frame->source[i] = PixelSource::kFilled;
                   frame->depth[i] = l1.depth[ci];
                   frame->point_id[i] = kNoPoint;
                   for (int k = 0; k < 3; ++k) {
                     frame->rgb[3 * i + k] = static_cast<std::uint8_t>(
                         std::clamp(l1.rgb[3 * ci + k] + 0.5f, 0.0f, 255.0f));
                   }
                 }
               });
}

}  // namespace autotour::render
