#include "autotour/render/splat_renderer.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "autotour/cloud/local_spacing.h"
#include "autotour/core/error.h"
#include "autotour/core/parallel.h"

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

bool RenderOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(splat_scale > 0)) return fail("splat_scale must be > 0");
  if (max_splat_px < 1 || max_splat_px > 256) return fail("max_splat_px must be in [1, 256]");
  if (fill_levels < 0 || fill_levels > 8) return fail("fill_levels must be in [0, 8]");
  if (!(near >= 0) || !(far > near)) return fail("need 0 <= near < far");
  if (threads < 0) return fail("threads must be >= 0");
  return true;
}

namespace {

constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};

struct Transform {
  float r[9];
  float t[3];
};

// cam_from_cloud = cam_from_world * world_from_cloud, world_from_cloud = translation by origin.
// The translation is computed in double (the origin may be at 10^6) and only then cast to float.
Transform CamFromCloud(const Rigid3& cam_from_world, const Eigen::Vector3d& origin) {
  Transform tf;
  const Eigen::Vector3d t = cam_from_world.rotation * origin + cam_from_world.translation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) tf.r[3 * i + j] = static_cast<float>(cam_from_world.rotation(i, j));
    tf.t[i] = static_cast<float>(t[i]);
  }
  return tf;
}

inline void DepthTest(std::uint64_t* keys, std::size_t pixel, std::uint64_t key) {
  if (key < keys[pixel]) keys[pixel] = key;
}

// Draws a side x side square around pixel (ui, vi), clipped to the image, as a paraboloid splat:
// the depth tested at a pixel grows with its squared distance d^2 (pixels) from the projected
// centre (u, v), key depth = z + z_per_px2 * d^2. On a surface, each pixel is thus won by the
// point whose centre is nearest (splats of neighbours do not overwrite it), while a surface more
// than a splat radius in front still occludes what is behind it (Botsch et al. 2005, "High-quality
// surface splatting"). The key's low half is the point index; the true depth is recomputed from it.
inline void DrawSplat(std::uint64_t* keys, int width, int height, float u, float v, int ui, int vi,
                      int side, float z, float z_per_px2, std::uint32_t id) {
  const int half = side / 2;
  const int x0 = std::max(0, ui - half), x1 = std::min(width - 1, ui - half + side - 1);
  const int y0 = std::max(0, vi - half), y1 = std::min(height - 1, vi - half + side - 1);
  for (int y = y0; y <= y1; ++y) {
    std::uint64_t* row = keys + static_cast<std::size_t>(y) * width;
    const float dy = static_cast<float>(y) - v;
    for (int x = x0; x <= x1; ++x) {
      const float dx = static_cast<float>(x) - u;
      const float depth = z + z_per_px2 * (dx * dx + dy * dy);
      const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(depth)) << 32) | id;
      if (key < row[x]) row[x] = key;
    }
  }
}

struct PinholeParams {
  float fx, fy, cx, cy, inv_fx;
  float depth_band;  // relative depth offset at the splat's rim (RenderOptions::depth_band)
  // side_px = size_k / z with size_k = splat_scale * spacing * fx; per point from its spacing
  // code (size_k_of_code[code]), or the span's spacing for code 0.
  const float* size_k_of_code;
  float near, far;
  int width, height, max_side;
};

// The hot loop. Blocks of kBlock points: a branch-free, vectorisable pass projects them into
// (pixel, depth bits, side) arrays, then a scalar pass does the depth tests.
void SplatPinhole(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                  const PinholeParams& p, std::uint64_t* keys) {
  constexpr std::size_t kBlock = 256;
  alignas(64) std::int32_t ui[kBlock], vi[kBlock], side[kBlock];
  alignas(64) float uf[kBlock], vf[kBlock], zf[kBlock];
  alignas(64) std::uint8_t ok[kBlock];
  const float margin = 0.5f * static_cast<float>(p.max_side);
  const float umin = -0.5f - margin, umax = static_cast<float>(p.width) - 0.5f + margin;
  const float vmin = -0.5f - margin, vmax = static_cast<float>(p.height) - 0.5f + margin;
  const float* r = tf.r;
  for (std::size_t b = 0; b < count; b += kBlock) {
    const std::size_t n = std::min(kBlock, count - b);
    const Point* q = pts + b;
    for (std::size_t i = 0; i < n; ++i) {
      const float x = q[i].x, y = q[i].y, z = q[i].z;
      const float xc = r[0] * x + r[1] * y + r[2] * z + tf.t[0];
      const float yc = r[3] * x + r[4] * y + r[5] * z + tf.t[1];
      const float zc = r[6] * x + r[7] * y + r[8] * z + tf.t[2];
      const float inv = 1.0f / zc;
      const float u = p.fx * xc * inv + p.cx, v = p.fy * yc * inv + p.cy;
      const bool valid = zc > p.near && zc < p.far && u >= umin && u < umax && v >= vmin && v < vmax;
      ok[i] = valid;
      uf[i] = u;
      vf[i] = v;
      zf[i] = zc;
      ui[i] = valid ? static_cast<std::int32_t>(std::floor(u + 0.5f)) : 0;
      vi[i] = valid ? static_cast<std::int32_t>(std::floor(v + 0.5f)) : 0;
      const float size_k = p.size_k_of_code[q[i].spacing_code];
      const float s = valid ? std::min(size_k * inv + 0.5f, static_cast<float>(p.max_side)) : 1.0f;
      side[i] = std::max(1, static_cast<std::int32_t>(s));
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!ok[i]) continue;
      const auto id = static_cast<std::uint32_t>(first_id + b + i);
      if (side[i] == 1) {
        if (static_cast<unsigned>(ui[i]) < static_cast<unsigned>(p.width) &&
            static_cast<unsigned>(vi[i]) < static_cast<unsigned>(p.height)) {
          const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(zf[i])) << 32) | id;
          DepthTest(keys, static_cast<std::size_t>(vi[i]) * p.width + ui[i], key);
        }
      } else {
        // Paraboloid of the splat's sphere: radius rho = (side/2) z/fx in scene units, depth
        // offset rho (d/R)^2 at d pixels from the centre, R = side/2 pixels.
        const float radius_px = 0.5f * static_cast<float>(side[i]);
        const float z_per_px2 = zf[i] * std::max(p.inv_fx * radius_px, p.depth_band) / (radius_px * radius_px);
        DrawSplat(keys, p.width, p.height, uf[i], vf[i], ui[i], vi[i], side[i], zf[i], z_per_px2, id);
      }
    }
  }
}

// 360-degree view around the camera: longitude atan2(x, z) across the width (forward at the
// centre, +x to the right), latitude asin(y / r) down the height (+y, down, at the bottom); the
// depth is the range r.
void SplatEquirect(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                   float spacing, float splat_scale, float near, float far, int width, int height,
                   int max_side, std::uint64_t* keys) {
  const float* r = tf.r;
  const float su = static_cast<float>(width) / (2.0f * static_cast<float>(M_PI));
  const float sv = static_cast<float>(height) / static_cast<float>(M_PI);
  const float size_k = splat_scale * spacing * su;
  for (std::size_t i = 0; i < count; ++i) {
    const float x = pts[i].x, y = pts[i].y, z = pts[i].z;
    const float xc = r[0] * x + r[1] * y + r[2] * z + tf.t[0];
    const float yc = r[3] * x + r[4] * y + r[5] * z + tf.t[1];
    const float zc = r[6] * x + r[7] * y + r[8] * z + tf.t[2];
    const float range = std::sqrt(xc * xc + yc * yc + zc * zc);
    if (!(range > near && range < far)) continue;
    const float u = (std::atan2(xc, zc) + static_cast<float>(M_PI)) * su - 0.5f;
    const float v = (std::asin(std::clamp(yc / range, -1.0f, 1.0f)) + 0.5f * static_cast<float>(M_PI)) * sv - 0.5f;
    const int ui = std::clamp(static_cast<int>(std::floor(u + 0.5f)), 0, width - 1);
    const int vi = std::clamp(static_cast<int>(std::floor(v + 0.5f)), 0, height - 1);
    const float point_k = pts[i].spacing_code != 0
                              ? splat_scale * static_cast<float>(DecodeSpacing(pts[i].spacing_code)) * su
                              : size_k;
    const int side = std::clamp(static_cast<int>(point_k / range + 0.5f), 1, max_side);
    const float z_per_px2 = side > 1 ? range / (su * 0.5f * static_cast<float>(side)) : 0.0f;
    DrawSplat(keys, width, height, u, v, ui, vi, side, range, z_per_px2, static_cast<std::uint32_t>(first_id + i));
  }
}

}  // namespace

SplatRenderer::SplatRenderer(RenderOptions options) : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("invalid render options: " + why);
}

void SplatRenderer::Render(const PointCloud& cloud, float spacing, const Rigid3& cam_from_world,
                           const Intrinsics& intrinsics, Frame* frame) {
  const PointSpan span{0, cloud.size(), spacing};
  Render(std::span<const Point>(cloud.points.data(), cloud.size()), std::span<const PointSpan>(&span, 1),
         cloud.origin, cam_from_world, intrinsics, frame);
}

void SplatRenderer::Render(std::span<const Point> points, std::span<const PointSpan> spans,
                           const Eigen::Vector3d& origin, const Rigid3& cam_from_world,
                           const Intrinsics& intrinsics, Frame* frame) {
  const int width = intrinsics.width, height = intrinsics.height;
  AT_CHECK(width > 0 && height > 0);
  AT_CHECK(points.size() < std::size_t{0xffffffffu});
  frame->Resize(width, height);
  const std::size_t npix = frame->pixels();
  std::size_t total = 0;
  for (const PointSpan& s : spans) {
    AT_CHECK(s.begin + s.count <= points.size());
    total += s.count;
  }
  // Small views are not worth a second thread.
  const int threads = total < 20000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  if (static_cast<int>(keys_.size()) < threads) {
    keys_.resize(threads);
    size_lut_.resize(threads);
  }
  const Transform tf = CamFromCloud(cam_from_world, origin);

  ParallelChunks(static_cast<std::size_t>(threads), threads, [&](std::size_t t0, std::size_t t1, int) {
    for (std::size_t t = t0; t < t1; ++t) {
      std::vector<std::uint64_t>& keys = keys_[t];
      keys.assign(npix, kEmptyKey);
      for (const PointSpan& s : spans) {
        const std::size_t b = s.count * t / threads, e = s.count * (t + 1) / threads;
        const Point* base = points.data() + s.begin + b;
        const auto first = static_cast<std::uint32_t>(s.begin + b);
        if (options_.projection == Projection::kPinhole) {
          PinholeParams p;
          p.fx = static_cast<float>(intrinsics.fx);
          p.fy = static_cast<float>(intrinsics.fy);
          p.cx = static_cast<float>(intrinsics.cx);
          p.cy = static_cast<float>(intrinsics.cy);
          p.inv_fx = static_cast<float>(1.0 / intrinsics.fx);
          p.depth_band = static_cast<float>(options_.depth_band);
          std::array<float, 256>& lut = size_lut_[t];
          lut[0] = static_cast<float>(options_.splat_scale * s.spacing * intrinsics.fx);
          for (int c = 1; c < 256; ++c) {
            lut[c] = static_cast<float>(options_.splat_scale * DecodeSpacing(static_cast<std::uint8_t>(c)) * intrinsics.fx);
          }
          p.size_k_of_code = lut.data();
          p.near = static_cast<float>(std::max(options_.near, 1e-9));
          p.far = static_cast<float>(options_.far);
          p.width = width;
          p.height = height;
          p.max_side = options_.max_splat_px;
          SplatPinhole(base, e - b, first, tf, p, keys.data());
        } else {
          SplatEquirect(base, e - b, first, tf, s.spacing, static_cast<float>(options_.splat_scale),
                        static_cast<float>(options_.near), static_cast<float>(options_.far), width,
                        height, options_.max_splat_px, keys.data());
        }
      }
    }
  });
  // Merge the per-thread buffers by min (order-independent, hence deterministic).
  std::uint64_t* k0 = keys_[0].data();
  for (int t = 1; t < threads; ++t) {
    const std::uint64_t* kt = keys_[t].data();
    for (std::size_t i = 0; i < npix; ++i) k0[i] = std::min(k0[i], kt[i]);
  }
  Resolve(points, cam_from_world, origin, frame);
  FillHoles(options_.fill_levels, frame);
  ComputeLuminance(frame);
}

void SplatRenderer::Resolve(std::span<const Point> points, const Rigid3& cam_from_world,
                            const Eigen::Vector3d& origin, Frame* frame) {
  const std::uint64_t* keys = keys_[0].data();
  const Transform tf = CamFromCloud(cam_from_world, origin);
  const bool range = options_.projection == Projection::kEquirectangular;
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    const std::uint64_t key = keys[i];
    if (key == kEmptyKey) {
      frame->rgb[3 * i] = frame->rgb[3 * i + 1] = frame->rgb[3 * i + 2] = 255;
      frame->depth[i] = std::numeric_limits<float>::infinity();
      frame->point_id[i] = kNoPoint;
      frame->source[i] = PixelSource::kBackground;
      continue;
    }
    const auto id = static_cast<std::uint32_t>(key & 0xffffffffu);
    const Point& p = points[id];
    frame->rgb[3 * i] = p.r;
    frame->rgb[3 * i + 1] = p.g;
    frame->rgb[3 * i + 2] = p.b;
    // The key's depth includes the splat's paraboloid offset: recompute the point's own depth,
    // with the same float arithmetic as the splatting pass.
    const float* r = tf.r;
    const float xc = r[0] * p.x + r[1] * p.y + r[2] * p.z + tf.t[0];
    const float yc = r[3] * p.x + r[4] * p.y + r[5] * p.z + tf.t[1];
    const float zc = r[6] * p.x + r[7] * p.y + r[8] * p.z + tf.t[2];
    frame->depth[i] = range ? std::sqrt(xc * xc + yc * yc + zc * zc) : zc;
    frame->point_id[i] = id;
    frame->source[i] = PixelSource::kPoint;
  }
}

void ComputeLuminance(Frame* frame) {
  const std::uint8_t* rgb = frame->rgb.data();
  float* y = frame->luminance.data();
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    y[i] = 0.299f * rgb[3 * i] + 0.587f * rgb[3 * i + 1] + 0.114f * rgb[3 * i + 2];
  }
}

namespace {

// One pyramid level: colour (3 floats), depth, valid flag.
struct Level {
  int w = 0, h = 0;
  std::vector<float> rgb, depth;
  std::vector<std::uint8_t> valid;
  void Resize(int width, int height) {
    w = width;
    h = height;
    rgb.assign(3 * static_cast<std::size_t>(w) * h, 0.0f);
    depth.assign(static_cast<std::size_t>(w) * h, 0.0f);
    valid.assign(static_cast<std::size_t>(w) * h, 0);
  }
};

// Relative depth band of the front-most surface within a 2x2 block (10 %).
constexpr float kFrontBand = 1.10f;

}  // namespace

void FillHoles(int levels, Frame* frame) {
  if (levels <= 0) return;
  const int W = frame->width, H = frame->height;
  std::vector<Level> pyr(levels + 1);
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
            if (fx < f.w && fy < f.h && f.valid[fy * f.w + fx]) dmin = std::min(dmin, f.depth[fy * f.w + fx]);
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
  std::vector<std::uint32_t> sat(static_cast<std::size_t>(W + 1) * (H + 1), 0);
  for (int y = 0; y < H; ++y) {
    std::uint32_t row = 0;
    for (int x = 0; x < W; ++x) {
      row += frame->source[static_cast<std::size_t>(y) * W + x] != PixelSource::kBackground;
      sat[static_cast<std::size_t>(y + 1) * (W + 1) + x + 1] = sat[static_cast<std::size_t>(y) * (W + 1) + x + 1] + row;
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
  std::vector<std::uint8_t> accept(frame->pixels(), 0);
  for (int y = 0; y < H; ++y) {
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
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    if (!accept[i]) continue;
    frame->source[i] = PixelSource::kFilled;
    frame->depth[i] = base.depth[i];
    frame->point_id[i] = kNoPoint;
    for (int k = 0; k < 3; ++k) {
      frame->rgb[3 * i + k] = static_cast<std::uint8_t>(std::clamp(base.rgb[3 * i + k] + 0.5f, 0.0f, 255.0f));
    }
  }
}

}  // namespace autotour::render
