#include "autotour/tour/output_dir.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

namespace fs = std::filesystem;

using autotour::testing::ReadFile;

void Touch(const fs::path& p, const std::string& text = "x") { std::ofstream(p) << text; }

TEST(OutputDir, CreatesMissingDirectoriesAndAcceptsEmptyOnes) {
  const std::string root = autotour::testing::MakeTempDir();
  const std::string dir = root + "/a/b/tour";
  PrepareOutputDir(dir, false);
  EXPECT_TRUE(fs::is_directory(dir));
  PrepareOutputDir(dir, false);  // empty: fine
}

TEST(OutputDir, RefusesANonEmptyDirectoryWithOneLine) {
  const std::string dir = autotour::testing::MakeTempDir();
  Touch(fs::path(dir) / "metrics.csv", "precious");
  try {
    PrepareOutputDir(dir, false);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), dir);
    EXPECT_THAT(e.message(), ::testing::HasSubstr("--force"));
    EXPECT_EQ(FormatInputError(e).find('\n'), std::string::npos);
  }
  EXPECT_EQ(ReadFile(dir + "/metrics.csv"), "precious");
}

TEST(OutputDir, ForceRemovesOnlyOurOwnEntries) {
  const std::string dir = autotour::testing::MakeTempDir();
  Touch(fs::path(dir) / "notes.txt");
  Touch(fs::path(dir) / "summary.json");
  Touch(fs::path(dir) / "summary.json.tmp");
  fs::create_directories(fs::path(dir) / "frames");
  Touch(fs::path(dir) / "frames" / "000000.png");
  fs::create_directories(fs::path(dir) / ".frames.tmp");
  PrepareOutputDir(dir, true);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "notes.txt"));
  EXPECT_FALSE(fs::exists(fs::path(dir) / "summary.json"));
  EXPECT_FALSE(fs::exists(fs::path(dir) / "summary.json.tmp"));
  EXPECT_FALSE(fs::exists(fs::path(dir) / "frames"));
  EXPECT_FALSE(fs::exists(fs::path(dir) / ".frames.tmp"));
}

TEST(OutputDir, RefusesAFile) {
  const std::string f = autotour::testing::WriteTempFile("file", "x");
  EXPECT_THROW(PrepareOutputDir(f, true), InputError);
}

TEST(OutputDir, AtomicWriteReplacesAndLeavesNoTemporary) {
  const std::string dir = autotour::testing::MakeTempDir();
  const std::string path = dir + "/summary.json";
  WriteFileAtomic(path, "{\"a\": 1}\n");
  WriteFileAtomic(path, "{\"a\": 2}\n");
  EXPECT_EQ(ReadFile(path), "{\"a\": 2}\n");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_THROW(WriteFileAtomic(dir + "/missing/x.json", "{}"), InputError);
}

TEST(OutputDir, LineFileAppendsWholeLines) {
  const std::string dir = autotour::testing::MakeTempDir();
  {
    LineFile f(dir + "/lines.txt");
    f.Append("a,b\n");
    f.Append("1,2\n3,4\n");
    // Readable at once, before the file is closed (no user-space buffer).
    EXPECT_EQ(ReadFile(dir + "/lines.txt"), "a,b\n1,2\n3,4\n");
    LineFile moved = std::move(f);
    moved.Append("5,6\n");
  }
  EXPECT_EQ(ReadFile(dir + "/lines.txt"), "a,b\n1,2\n3,4\n5,6\n");
}

}  // namespace
}  // namespace autotour::tour
