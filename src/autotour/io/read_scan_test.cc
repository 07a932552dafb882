#include "autotour/io/read_scan.h"

#include <gtest/gtest.h>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour::io {
namespace {

TEST(ReadScan, MissingFile) { EXPECT_THROW(ReadScan("/nonexistent/scan.ply"), InputError); }

}  // namespace
}  // namespace autotour::io
