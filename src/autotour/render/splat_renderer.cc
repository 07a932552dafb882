// The orchestrator of a render: options, the threads' shares of the spans and their z-buffers,
// the merge, the resolve pass, then the post passes (post_passes.h). The kernels that fill the
// z-buffers are in splat_kernel_*.cc and splat_equirect.cc (splat_kernels.h).

#include "autotour/render/splat_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "autotour/cloud/local_spacing.h"
#include "autotour/core/error.h"
#include "autotour/core/parallel.h"
#include "autotour/render/splat_kernels.h"

namespace autotour::render {

bool RenderOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(splat_scale > 0)) return fail("splat_scale must be > 0");
  if (max_splat_px < 1 || max_splat_px > 256) return fail("max_splat_px must be in [1, 256]");
  if (fill_levels < 0 || fill_levels > 8) return fail("fill_levels must be in [0, 8]");
  if (!(near >= 0) || !(far > near)) return fail("need 0 <= near < far");
  if (!(see_through_band >= 0)) return fail("see_through_band must be >= 0");
  if (!(depth_band >= 0)) return fail("depth_band must be >= 0");
  if (threads < 0) return fail("threads must be >= 0");
  if (!KernelRuns(kernel)) return fail("kernel: not in this build or not supported by this CPU");
  return true;
}

namespace {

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

}  // namespace

SplatRenderer::SplatRenderer(RenderOptions options) : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InputError("invalid render options: " + why);
  kernel_ = ChoosePinholeKernel(options_.kernel);
}

void SplatRenderer::Render(const PointCloud& cloud, float spacing, const Rigid3& cam_from_world,
                           const Intrinsics& intrinsics, Frame* frame) {
  const PointSpan span{0, cloud.size(), spacing};
  Render(std::span<const Point>(cloud.points.data(), cloud.size()),
         std::span<const PointSpan>(&span, 1), cloud.origin, cam_from_world, intrinsics, frame);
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
  const int threads =
      total < 20000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  if (static_cast<int>(keys_.size()) < threads) {
    keys_.resize(threads);
    size_lut_.resize(threads);
  }
  const Transform tf = CamFromCloud(cam_from_world, origin);
  const PinholeKernelFn splat_pinhole = PinholeKernel(kernel_);
  // The pinhole kernels' parameters, the same for every span but size_k_of_code: each thread's
  // table holds the size factor of the spacing codes 1-255 (computed once here) and, in entry 0,
  // that of the span being drawn.
  PinholeParams pinhole{};
  if (options_.projection == Projection::kPinhole) {
    pinhole.fx = static_cast<float>(intrinsics.fx);
    pinhole.fy = static_cast<float>(intrinsics.fy);
    pinhole.cx = static_cast<float>(intrinsics.cx);
    pinhole.cy = static_cast<float>(intrinsics.cy);
    pinhole.inv_fx = static_cast<float>(1.0 / intrinsics.fx);
    pinhole.depth_band = static_cast<float>(options_.depth_band);
    pinhole.near = static_cast<float>(std::max(options_.near, 1e-9));
    pinhole.far = static_cast<float>(options_.far);
    pinhole.width = width;
    pinhole.height = height;
    pinhole.max_side = options_.max_splat_px;
    for (int c = 1; c < 256; ++c) {
      size_lut_[0][c] = static_cast<float>(
          options_.splat_scale * DecodeSpacing(static_cast<std::uint8_t>(c)) * intrinsics.fx);
    }
    for (int t = 1; t < threads; ++t) size_lut_[t] = size_lut_[0];
  }
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  auto t0 = Clock::now();

  ParallelChunks(
      static_cast<std::size_t>(threads), threads,
      [&](std::size_t thread_begin, std::size_t thread_end, int) {
        for (std::size_t t = thread_begin; t < thread_end; ++t) {
          std::vector<std::uint64_t>& keys = keys_[t];
          // + a sink entry for the vector kernel, and slack for DrawSplat3's rows of 4 keys.
          keys.assign(npix + 4, kEmptyKey);
          for (const PointSpan& s : spans) {
            // Chunk boundaries on multiples of 8: the vector kernels (FMA) and their scalar tail
            // round differently (splat_kernels.h), so a point must take the same path whatever the
            // thread count (the trajectory is then byte-identical with 1 or 2 threads). The AVX-512
            // kernel leaves a chunk's last 8 points to the AVX2 kernel, whose keys are the same
            // bits.
            const std::size_t blocks = s.count / 8;
            const std::size_t b = blocks * t / threads * 8;
            const std::size_t e = t + 1 == static_cast<std::size_t>(threads)
                                      ? s.count
                                      : blocks * (t + 1) / threads * 8;
            const Point* base = points.data() + s.begin + b;
            const auto first = static_cast<std::uint32_t>(s.begin + b);
            if (options_.projection == Projection::kPinhole) {
              PinholeParams p = pinhole;
              std::array<float, 256>& lut = size_lut_[t];
              lut[0] = static_cast<float>(options_.splat_scale * s.spacing * intrinsics.fx);
              p.size_k_of_code = lut.data();
              splat_pinhole(base, e - b, first, tf, p, keys.data());
            } else {
              SplatEquirect(base, e - b, first, tf, s.spacing,
                            static_cast<float>(options_.splat_scale),
                            static_cast<float>(options_.near), static_cast<float>(options_.far),
                            width, height, options_.max_splat_px, keys.data());
            }
          }
        }
      });
  timings_.splat_ms = ms_since(t0);
  t0 = Clock::now();
  // Merge the per-thread buffers by min (order-independent, hence deterministic).
  std::uint64_t* k0 = keys_[0].data();
  for (int t = 1; t < threads; ++t) {
    const std::uint64_t* kt = keys_[t].data();
    for (std::size_t i = 0; i < npix; ++i) k0[i] = std::min(k0[i], kt[i]);
  }
  timings_.merge_ms = ms_since(t0);
  t0 = Clock::now();
  Resolve(points, cam_from_world, origin, frame);
  timings_.resolve_ms = ms_since(t0);
  const int post_threads =
      npix < 50000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  t0 = Clock::now();
  if (options_.fill_levels > 0 && options_.see_through_band > 0) {
    RemoveSeeThrough(std::max(1, (1 << options_.fill_levels) / 2), options_.see_through_band, frame,
                     post_threads);
  }
  FillHoles(options_.fill_levels, frame, post_threads);
  ComputeLuminance(frame);
  timings_.fill_ms = ms_since(t0);
}

void SplatRenderer::Resolve(std::span<const Point> points, const Rigid3& cam_from_world,
                            const Eigen::Vector3d& origin, Frame* frame) {
  const std::uint64_t* keys = keys_[0].data();
  const Transform tf = CamFromCloud(cam_from_world, origin);
  const bool range = options_.projection == Projection::kEquirectangular;
  const std::size_t npix = frame->pixels();
  const int threads =
      npix < 50000 ? 1 : (options_.threads > 0 ? options_.threads : DefaultThreadCount());
  // Each pixel fetches its point at random in a large array: prefetch a few pixels ahead, and
  // split the pixels between threads.
  constexpr std::size_t kAhead = 16;
  ParallelChunks(npix, threads, [&](std::size_t begin, std::size_t end, int) {
    for (std::size_t i = begin; i < end; ++i) {
      if (i + kAhead < end && keys[i + kAhead] != kEmptyKey) {
        __builtin_prefetch(&points[static_cast<std::uint32_t>(keys[i + kAhead] & 0xffffffffu)]);
      }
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
  });
}

}  // namespace autotour::render
