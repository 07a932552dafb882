// One main for every test binary: seeds the C and C++ random generators identically before each
// test so that a failure reproduces (STYLE.md, item 2; after COLMAP's gtest_main.cc).
#include <gtest/gtest.h>

#include <cstdlib>

#include "tests/test_utils.h"

namespace {
class SeedEveryTest : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo&) override {
    std::srand(autotour::testing::kTestSeed);
    autotour::testing::TestRng().seed(autotour::testing::kTestSeed);
  }
};
}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleMock(&argc, argv);
  ::testing::UnitTest::GetInstance()->listeners().Append(new SeedEveryTest);
  return RUN_ALL_TESTS();
}
