// Choosing the pinhole kernel at run time: the build compiles every kernel its architecture has
// (the vector ones with their own ISA flags, whatever AUTOTOUR_ARCH), and the CPU decides which
// of them may run.

#include "autotour/render/splat_kernels.h"

#include <cstdlib>
#include <string>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::render {

const char* ToString(SplatKernel kernel) {
  switch (kernel) {
    case SplatKernel::kAuto: return "auto";
    case SplatKernel::kScalar: return "scalar";
    case SplatKernel::kAvx2: return "avx2";
    case SplatKernel::kAvx512: return "avx512";
  }
  return "?";
}

bool KernelRuns(SplatKernel kernel) {
  switch (kernel) {
    case SplatKernel::kAuto:
    case SplatKernel::kScalar: return true;
#if defined(AUTOTOUR_X86_KERNELS)
    // __builtin_cpu_supports also checks that the OS saves the registers (XCR0) for AVX and
    // AVX-512. The AVX-512 kernel uses F and VL (masked 256-bit operations) and hands its tail
    // to the AVX2 kernel.
    case SplatKernel::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case SplatKernel::kAvx512:
      return KernelRuns(SplatKernel::kAvx2) && __builtin_cpu_supports("avx512f") &&
             __builtin_cpu_supports("avx512vl");
#else
    case SplatKernel::kAvx2:
    case SplatKernel::kAvx512: return false;
#endif
  }
  return false;
}

namespace {

// What kAuto stands for in this process: AUTOTOUR_KERNEL if set, else the widest kernel that runs.
SplatKernel AutoKernel() {
  const char* forced = std::getenv("AUTOTOUR_KERNEL");
  SplatKernel kernel = SplatKernel::kScalar;
  if (forced != nullptr && *forced != '\0') {
    const std::string name = forced;
    if (name == "scalar") {
      kernel = SplatKernel::kScalar;
    } else if (name == "avx2") {
      kernel = SplatKernel::kAvx2;
    } else if (name == "avx512") {
      kernel = SplatKernel::kAvx512;
    } else {
      throw InputError("unknown splatting kernel '" + name + "' (expected scalar, avx2 or avx512)",
                       "environment variable AUTOTOUR_KERNEL");
    }
    if (!KernelRuns(kernel)) {
      throw InputError(
          "splatting kernel " + name + " is not in this build or not supported by this CPU",
          "environment variable AUTOTOUR_KERNEL");
    }
  } else if (KernelRuns(SplatKernel::kAvx512)) {
    kernel = SplatKernel::kAvx512;
  } else if (KernelRuns(SplatKernel::kAvx2)) {
    kernel = SplatKernel::kAvx2;
  }
  spdlog::debug(
      "render: pinhole splatting kernel {} ({})", ToString(kernel),
      forced != nullptr && *forced != '\0' ? "AUTOTOUR_KERNEL" : "the widest this CPU runs");
  return kernel;
}

}  // namespace

SplatKernel ChoosePinholeKernel(SplatKernel requested) {
  if (requested != SplatKernel::kAuto) {
    AT_CHECK(KernelRuns(requested));  // RenderOptions::Check
    spdlog::debug("render: pinhole splatting kernel {} (RenderOptions::kernel)",
                  ToString(requested));
    return requested;
  }
  static const SplatKernel chosen = AutoKernel();  // once per process (thread-safe static)
  return chosen;
}

PinholeKernelFn PinholeKernel(SplatKernel kernel) {
  AT_CHECK(kernel != SplatKernel::kAuto && KernelRuns(kernel));
  switch (kernel) {
#if defined(AUTOTOUR_X86_KERNELS)
    case SplatKernel::kAvx512: return SplatPinholeAvx512;
    case SplatKernel::kAvx2: return SplatPinholeAvx2;
#endif
    default: return SplatPinholeScalar;
  }
}

}  // namespace autotour::render
