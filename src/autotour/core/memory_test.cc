#include "autotour/core/memory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

TEST(Memory, AllocatableBytesIsPlausible) {
  // This process runs, so at least a few MiB are left; and no machine has 2^62 bytes.
  EXPECT_GT(AllocatableBytes(), std::uint64_t{4} << 20);
  EXPECT_LT(AllocatableBytes(), std::uint64_t{1} << 62);
}

TEST(Memory, CheckMemoryRefusesWhatCannotFitWithTheSizes) {
  EXPECT_NO_THROW(CheckMemory(1024, "a small array", "here"));
  try {
    CheckMemory(std::uint64_t{1} << 62, "reading the scan's 2^58 points", "scan.ply");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "scan.ply");
    EXPECT_THAT(e.message(), ::testing::HasSubstr("needs 4398046511104 MiB of memory, only"));
  }
}

// ulimit -d limits private writable memory, not file-backed shared mappings: CheckMemory counts
// `bytes` against it and `mapped_bytes` only against the address-space limit.
TEST(Memory, TheDataLimitCountsPrivateMemoryOnly) {
  if (testing::kUnderAddressSanitizer) {
    GTEST_SKIP() << "SKIPPED LOUDLY: AddressSanitizer's private reservations make a data limit "
                    "fail its own allocations";
  }
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_DATA, &old), 0);
  const std::uint64_t free_before = AllocatableBytes();
  rlimit tight = old;
  // 64 MiB more than in use now (VmData is at most the address space in use).
  std::uint64_t used_kb = 0;
  {
    FILE* f = std::fopen("/proc/self/status", "r");
    ASSERT_NE(f, nullptr);
    char line[256];
    while (std::fgets(line, sizeof(line), f) != nullptr) {
      if (std::sscanf(line, "VmData: %lu kB", &used_kb) == 1) break;
    }
    std::fclose(f);
  }
  ASSERT_GT(used_kb, 0u);
  tight.rlim_cur = used_kb * 1024 + (std::uint64_t{64} << 20);
  if (old.rlim_cur != RLIM_INFINITY && tight.rlim_cur > old.rlim_cur)
    GTEST_SKIP() << "a tighter data limit is set";
  ASSERT_EQ(::setrlimit(RLIMIT_DATA, &tight), 0);
  const std::uint64_t left = AllocatableBytes();
  std::string message;
  try {
    CheckMemory(std::uint64_t{256} << 20, "an array of 256 MiB", "here");
  } catch (const InputError& e) {
    message = e.message();
  }
  bool mapped_ok = true;
  try {
    CheckMemory(std::uint64_t{1} << 20, "a file-backed array", "here", std::uint64_t{1} << 30);
  } catch (const InputError&) {
    mapped_ok =
        AddressSpaceLeft() < (std::uint64_t{1} << 31);  // only an address-space limit may refuse it
  }
  ::setrlimit(RLIMIT_DATA, &old);
  EXPECT_LE(left, std::uint64_t{66} << 20);
  EXPECT_GT(left, std::uint64_t{32} << 20);
  EXPECT_GE(free_before, left);
  EXPECT_THAT(message, ::testing::HasSubstr("an array of 256 MiB needs 256 MiB of memory, only"));
  EXPECT_THAT(message, ::testing::HasSubstr("ulimit -d"));
  EXPECT_TRUE(mapped_ok);
}

}  // namespace
}  // namespace autotour
