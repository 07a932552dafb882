#include "autotour/core/memory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "autotour/core/error.h"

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

}  // namespace
}  // namespace autotour
