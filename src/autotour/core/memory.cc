#include "autotour/core/memory.h"

#include <sys/mman.h>
#include <sys/resource.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include "autotour/core/error.h"

namespace autotour {

void AdviseHugePages(void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

namespace {

// The value in kB of `key` ("MemAvailable:") in a /proc file, or -1.
long long ProcKilobytes(const char* path, const char* key) {
  std::ifstream in(path);
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(in, line)) {
    if (line.compare(0, n, key) == 0) return std::atoll(line.c_str() + n);
  }
  return -1;
}

}  // namespace

std::uint64_t AllocatableBytes() {
  std::uint64_t bytes = std::numeric_limits<std::uint64_t>::max();
  const long long available = ProcKilobytes("/proc/meminfo", "MemAvailable:");
  const long long swap = ProcKilobytes("/proc/meminfo", "SwapFree:");
  if (available >= 0) bytes = static_cast<std::uint64_t>(available + std::max(swap, 0LL)) * 1024;
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    const long long used = std::max(ProcKilobytes("/proc/self/status", "VmSize:"), 0LL) * 1024;
    const std::uint64_t cap = static_cast<std::uint64_t>(limit.rlim_cur);
    const std::uint64_t left = cap > static_cast<std::uint64_t>(used) ? cap - used : 0;
    bytes = std::min(bytes, left);
  }
  return bytes;
}

void CheckMemory(std::uint64_t bytes, const std::string& what, const std::string& where) {
  const std::uint64_t can = AllocatableBytes();
  if (bytes <= can) return;
  constexpr double kMiB = 1024.0 * 1024.0;
  char message[256];
  std::snprintf(message, sizeof(message),
                "%s needs %.0f MiB of memory, only %.0f MiB are available (free memory and swap, "
                "or the address-space limit of ulimit -v)",
                what.c_str(), static_cast<double>(bytes) / kMiB, static_cast<double>(can) / kMiB);
  throw InputError(message, where);
}

}  // namespace autotour
