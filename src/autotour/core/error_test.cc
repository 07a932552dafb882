#include "autotour/core/error.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace autotour {
namespace {

TEST(InputError, FormatsWhatAndWhere) {
  const InputError e("truncated body", "scan.ply");
  EXPECT_EQ(FormatInputError(e), "truncated body (scan.ply)");
  EXPECT_EQ(e.message(), "truncated body");
  EXPECT_EQ(e.where(), "scan.ply");
}

TEST(InputError, KeepsGarbageOnOnePrintableLine) {
  const InputError e(std::string("unknown keyword '\n\x01\x7f'"), "f.ply");
  EXPECT_EQ(FormatInputError(e), "unknown keyword '\\x0a\\x01\\x7f' (f.ply)");
  EXPECT_LT(FormatInputError(InputError(std::string(5000, 'a'))).size(), 310u);
}

TEST(InputError, OmitsEmptyWhere) { EXPECT_EQ(FormatInputError(InputError("bad")), "bad"); }

TEST(Check, ThrowsInternalErrorWithFileAndLine) {
  try {
    AT_CHECK_MSG(1 + 1 == 3, "arithmetic");
    FAIL() << "AT_CHECK did not throw";
  } catch (const InternalError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("1 + 1 == 3: arithmetic at "));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("error_test.cc:"));
  }
}

}  // namespace
}  // namespace autotour
