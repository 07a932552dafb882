#pragma once

// CPU point splatting into a z-buffer, then hole filling (pull-push), the renderer of every view
// the explorer sees.
//
// Each point is projected with the pinhole model (or equirectangular, 360 degrees around the
// camera) and drawn as a screen-aligned square whose side follows the point spacing and the depth,
//     side_px = clamp(round(splat_scale * spacing * fx / z), 1, max_splat_px),
// so that near surfaces stay closed. The spacing is the point's own (Point::spacing_code, set by
// AssignLocalSpacing or the LOD), or the span's where the code is 0. The z-buffer holds one 64-bit
// key per pixel,
//     key = (float bits of depth) << 32 | point index,
// and the smallest key wins: nearest point, ties broken by index. Splats are paraboloids (the
// depth tested grows with the squared distance from the projected centre), so within a surface
// each pixel shows the point whose centre is nearest. Positive float bit patterns sort
// like the floats, so one integer min does the depth test, and the result does not depend on the
// order in which points arrive: each thread splats its share of the points into its own buffer
// and the buffers are merged by min, so the bytes of a frame are the same for any thread count.
//
// Pixels that see a far surface through a gap of a near one are cleared first. Remaining
// sampling gaps (up to about 2^fill_levels pixels wide) are closed by a depth-aware
// pull-push: the coarser levels average only the front-most samples of each 2x2 block, so a
// foreground surface is not filled with the background behind it; larger empty regions (unscanned
// holes, sky) stay white as in the paper.

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/se3.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/core/enum_names.h"
#include "autotour/render/frame.h"
#include "autotour/render/post_passes.h"

namespace autotour::render {

enum class Projection { kPinhole, kEquirectangular };
// Names of the projections (render --projection, the Python module's projection=).
inline constexpr EnumName<Projection> kProjectionNames[] = {
    {Projection::kPinhole, "pinhole"}, {Projection::kEquirectangular, "equirect"}};

// The pinhole splatting kernel (splat_kernels.h). The vector kernels give the same z-buffer bits;
// the scalar one rounds the projection differently, so a few pixels near splat edges may show
// another point of the same surface. kAuto: the AUTOTOUR_KERNEL environment variable (scalar,
// avx2, avx512) if set, else the widest kernel this CPU runs (AVX-512, AVX2, scalar), chosen once
// per process.
enum class SplatKernel { kAuto, kScalar, kAvx2, kAvx512 };
const char* ToString(SplatKernel kernel);

struct RenderOptions {
  Projection projection = Projection::kPinhole;
  // Multiplier of the spacing-based splat side; 1.0 draws squares as wide as the spacing. Jittered
  // or scanner sampling leaves gaps of up to ~1.5x the median spacing, hence the default.
  double splat_scale = 1.5;
  int max_splat_px = 24;  // cap on the splat side, pixels
  // Depth offset at the splat's rim, relative to its depth: pixels of a splat farther from its
  // centre test deeper, by max(sphere, depth_band * z) * (d / R)^2. Points of one surface whose
  // depths differ by less than the band (sensor noise, slanted surfaces) thus share the pixels by
  // screen distance instead of the nearest one covering its neighbours.
  double depth_band = 0.05;
  // See-through removal: a pixel whose depth exceeds, by more than this fraction, that of scene
  // pixels on all four sides of it (within half the fill radius) shows a farther surface through
  // a sampling gap of a nearer one; it is cleared and filled from the nearer surface. 0 = off.
  double see_through_band = 0.1;
  int fill_levels = 3;  // pull-push levels: closes gaps up to ~2^levels pixels
  double near = 1e-3;   // points closer than this (scene units) are not drawn
  double far = std::numeric_limits<double>::infinity();  // nor farther than this (range)
  int threads = 0;                                       // 0 = all hardware threads
  // Forces a pinhole kernel (tests, benchmarks); one this build or CPU lacks fails Check.
  SplatKernel kernel = SplatKernel::kAuto;
  bool Check(std::string* why) const;
};

// A run of points drawn with one spacing: the whole cloud, or one LOD node. Indexes into the
// point array given to Render; a pixel's point_id is that array index.
struct PointSpan {
  std::size_t begin = 0;
  std::size_t count = 0;
  float spacing = 0.0f;  // point spacing in scene units (0: one-pixel points)
};

// Wall time of the stages of the last Render call, milliseconds (for benchmarks and profiling).
struct RenderTimings {
  double splat_ms = 0, merge_ms = 0, resolve_ms = 0, fill_ms = 0;
  double total_ms() const { return splat_ms + merge_ms + resolve_ms + fill_ms; }
};

class SplatRenderer {
 public:
  explicit SplatRenderer(RenderOptions options = {});

  // Renders the spans (point coordinates relative to `origin`) seen from cam_from_world.
  // For the equirectangular projection only width/height of `intrinsics` are used.
  void Render(std::span<const Point> points, std::span<const PointSpan> spans,
              const Eigen::Vector3d& origin, const Rigid3& cam_from_world,
              const Intrinsics& intrinsics, Frame* frame);

  // Convenience: the whole cloud with one spacing.
  void Render(const PointCloud& cloud, float spacing, const Rigid3& cam_from_world,
              const Intrinsics& intrinsics, Frame* frame);

  const RenderOptions& options() const { return options_; }
  const RenderTimings& timings() const { return timings_; }
  // The pinhole kernel this renderer uses (options().kernel, or what kAuto chose).
  SplatKernel kernel() const { return kernel_; }

 private:
  void Resolve(std::span<const Point> points, const Rigid3& cam_from_world,
               const Eigen::Vector3d& origin, Frame* frame);
  RenderOptions options_;
  SplatKernel kernel_;
  RenderTimings timings_;
  std::vector<std::vector<std::uint64_t>> keys_;  // one z-buffer per thread, reused
  std::vector<std::array<float, 256>> size_lut_;  // per thread: splat size factor per spacing code
};

}  // namespace autotour::render
