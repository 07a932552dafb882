#pragma once

// The splatting kernels behind SplatRenderer (internal to the render module): what a kernel is
// given, the key layout of the z-buffer, and the choice of the pinhole kernel at run time.
//
// The pinhole projection has three kernels that draw the same splats:
//   scalar  (splat_kernel_scalar.cc)  one point at a time, compiled for the build's baseline ISA
//                                     (AUTOTOUR_ARCH); every CPU the build runs on has it;
//   avx2    (splat_kernel_avx2.cc)    8 points per iteration, AVX2 + FMA;
//   avx512  (splat_kernel_avx512.cc)  16 points per iteration, AVX-512F/VL.
// The two vector kernels are one template (splat_kernel_lanes.h): per lane the same operations in
// the same order, so their keys are the same bits. The scalar kernel rounds its projection as the
// compiler contracts it and its pixel centre as floor(u + 1/2) (the vector kernels: explicit FMAs
// and trunc(u + 1/2 + 4096) - 4096), so a point near a pixel's edge may land one pixel over: its
// images differ from theirs in a few pixels, between points of the same surface.
//
// The vector kernels live in translation units compiled with their own ISA flags (CMakeLists.txt)
// and are only called after ChoosePinholeKernel found the CPU able to run them. Rule for those
// files and the headers they include code from (splat_draw.h, splat_kernel_lanes.h): intrinsics,
// and functions with internal linkage (anonymous namespace) only; no std:: or Eigen function or
// template that gets instantiated (std::min, std::floor, std::bit_cast, ...; use the builtins).
// An inline function or template instantiated there is emitted as a weak symbol compiled with
// AVX-512 (or AVX2), and the linker keeps one copy of each: it may keep that one for the baseline
// code too, which then runs AVX-512 instructions on CPUs without them. Nor any namespace-scope
// object with dynamic initialisation: its initialiser would run them at every program's start.
// Declarations (Point, the headers' inline functions left unused) emit nothing. The ctest
// SplatKernels.IsaFilesDefineNoWeakFunctions checks the two objects (check_isa_objects.cmake).

#include <cstddef>
#include <cstdint>

#include "autotour/cloud/point_cloud.h"

namespace autotour::render {

enum class SplatKernel;  // splat_renderer.h

// Larger than every key (depth bits of a finite positive float < 0x7f800000 in the high half),
// and below 2^63 so that keys also compare correctly as signed 64-bit integers (AVX2 has only a
// signed 64-bit compare).
inline constexpr std::uint64_t kEmptyKey = 0x7fffffffffffffffULL;

// cam_from_cloud in float: x_in_cam = r * x_in_cloud + t (r row-major).
struct Transform {
  float r[9];
  float t[3];
};

struct PinholeParams {
  float fx, fy, cx, cy, inv_fx;
  float depth_band;  // relative depth offset at the splat's rim (RenderOptions::depth_band)
  // side_px = size_k / z with size_k = splat_scale * spacing * fx; per point from its spacing
  // code (size_k_of_code[code]), or the span's spacing for code 0.
  const float* size_k_of_code;
  float near, far;
  int width, height, max_side;
};

// Splats the `count` points at `pts` (point indices first_id, first_id + 1, ...) seen through the
// pinhole `p` into `keys` (width * height keys, then a sink entry and 3 of slack, all
// initialised: SplatRenderer::Render allocates width * height + 4).
using PinholeKernelFn = void (*)(const Point* pts, std::size_t count, std::uint32_t first_id,
                                 const Transform& tf, const PinholeParams& p, std::uint64_t* keys);
void SplatPinholeScalar(const Point* pts, std::size_t count, std::uint32_t first_id,
                        const Transform& tf, const PinholeParams& p, std::uint64_t* keys);
#if defined(AUTOTOUR_X86_KERNELS)
void SplatPinholeAvx2(const Point* pts, std::size_t count, std::uint32_t first_id,
                      const Transform& tf, const PinholeParams& p, std::uint64_t* keys);
void SplatPinholeAvx512(const Point* pts, std::size_t count, std::uint32_t first_id,
                        const Transform& tf, const PinholeParams& p, std::uint64_t* keys);
#endif

// Whether this build has `kernel` and this CPU can run it (kAuto: always).
bool KernelRuns(SplatKernel kernel);

// The kernel a renderer asking for `requested` uses: itself if not kAuto; for kAuto, the
// AUTOTOUR_KERNEL environment variable (scalar, avx2 or avx512) if set, else the widest this CPU
// runs. Decided (and logged at debug level) once per process; throws InputError if
// AUTOTOUR_KERNEL names an unknown kernel or one this CPU cannot run.
SplatKernel ChoosePinholeKernel(SplatKernel requested);
PinholeKernelFn PinholeKernel(SplatKernel kernel);  // kernel != kAuto and KernelRuns(kernel)

// 360-degree view around the camera (splat_equirect.cc): the spans' points with one spacing for
// spacing code 0.
void SplatEquirect(const Point* pts, std::size_t count, std::uint32_t first_id, const Transform& tf,
                   float spacing, float splat_scale, float near, float far, int width, int height,
                   int max_side, std::uint64_t* keys);

}  // namespace autotour::render
