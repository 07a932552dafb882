#include "autotour/core/memory.h"

#include <sys/mman.h>
#include <sys/resource.h>

#include <algorithm>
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

// What is left under a resource limit, given the usage in kB of a /proc/self/status key.
std::uint64_t LeftUnder(int resource, const char* usage_key) {
  rlimit limit{};
  if (::getrlimit(resource, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) {
    return std::numeric_limits<std::uint64_t>::max();
  }
  const long long used = std::max(ProcKilobytes("/proc/self/status", usage_key), 0LL) * 1024;
  const std::uint64_t cap = static_cast<std::uint64_t>(limit.rlim_cur);
  return cap > static_cast<std::uint64_t>(used) ? cap - used : 0;
}

std::uint64_t FreeMemoryAndSwap() {
  const long long available = ProcKilobytes("/proc/meminfo", "MemAvailable:");
  const long long swap = ProcKilobytes("/proc/meminfo", "SwapFree:");
  if (available < 0) return std::numeric_limits<std::uint64_t>::max();
  return static_cast<std::uint64_t>(available + std::max(swap, 0LL)) * 1024;
}

}  // namespace

std::uint64_t AddressSpaceLeft() { return LeftUnder(RLIMIT_AS, "VmSize:"); }

std::uint64_t AllocatableBytes() {
  // Linux counts private writable, non-stack mappings against RLIMIT_DATA; VmData is that sum.
  return std::min({FreeMemoryAndSwap(), AddressSpaceLeft(), LeftUnder(RLIMIT_DATA, "VmData:")});
}

void CheckMemory(std::uint64_t bytes, const std::string& what, const std::string& where,
                 std::uint64_t mapped_bytes) {
  const std::uint64_t free = FreeMemoryAndSwap(), as = AddressSpaceLeft(),
                      data = LeftUnder(RLIMIT_DATA, "VmData:");
  const std::uint64_t need_as = bytes + mapped_bytes;
  if (bytes <= std::min({free, as, data}) && need_as <= as) return;
  // Name the limit that refuses.
  std::uint64_t need = bytes, can = free;
  const char* which = "free memory and swap";
  if (need_as > as) {
    need = need_as;
    can = as;
    which = "the address-space limit of ulimit -v";
  } else if (data < free) {
    can = data;
    which = "the data limit of ulimit -d";
  }
  constexpr double kMiB = 1024.0 * 1024.0;
  char message[320];
  std::snprintf(message, sizeof(message),
                "%s needs %.0f MiB of memory, only %.0f MiB are available (%s)", what.c_str(),
                static_cast<double>(need) / kMiB, static_cast<double>(can) / kMiB, which);
  throw InputError(message, where);
}

}  // namespace autotour
