// End-to-end tests of the `autotour` binary: exit codes and the one-line error contract
// ("autotour: error: <what> (<file>)", exit 2) for every kind of bad input, and the JSON of info.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_utils.h"

namespace autotour {
namespace {

struct Result {
  int exit_code = -1;
  std::string out, err;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs the autotour binary (AUTOTOUR_BINARY, set by CMake) with a shell-quoted argument string.
Result RunAutotour(const std::string& args) {
  const std::string dir = testing::MakeTempDir();
  const std::string cmd = std::string(AUTOTOUR_BINARY) + " " + args + " >" + dir + "/out 2>" + dir + "/err </dev/null";
  const int status = std::system(cmd.c_str());
  Result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadAll(dir + "/out");
  r.err = ReadAll(dir + "/err");
  return r;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// The contract: exit code 2 and exactly one line "autotour: error: ... (<file>)".
void ExpectInputError(const Result& r, const std::string& file, const std::string& what = "") {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_THAT(r.err, ::testing::StartsWith("autotour: error: "));
  EXPECT_THAT(r.err, ::testing::EndsWith("(" + file + ")\n"));
  if (!what.empty()) {
    EXPECT_THAT(r.err, ::testing::HasSubstr(what));
  }
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(Cli, MissingFile) {
  ExpectInputError(RunAutotour("info /nonexistent/scan.ply"), "/nonexistent/scan.ply", "no such file");
}

TEST(Cli, Directory) {
  const std::string d = testing::MakeTempDir();
  ExpectInputError(RunAutotour("info " + Quote(d)), d, "directory");
}

TEST(Cli, EmptyFile) {
  const std::string f = testing::WriteTempFile("empty.ply", "");
  ExpectInputError(RunAutotour("info " + Quote(f)), f, "empty");
}

TEST(Cli, UnknownFormat) {
  const std::string f = testing::WriteTempFile("scan.xyzw", "1 2 3\n");
  ExpectInputError(RunAutotour("info " + Quote(f)), f, "unknown point-cloud format");
}

TEST(Cli, GarbageBytes) {
  std::string bytes(4096, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  for (const char* name : {"g.ply", "g.las", "g.pcd", "g.xyz", "g.pts"}) {
    const std::string f = testing::WriteTempFile(name, (std::string(name) == "g.ply" ? "ply\n" : "") + bytes);
    ExpectInputError(RunAutotour("info " + Quote(f)), f);
  }
}

const char* kPlyHeader =
    "ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
    "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
    "property uchar blue\nend_header\n";

std::string PlyWithPoints(int declared, const std::vector<std::array<float, 3>>& pts) {
  char header[512];
  std::snprintf(header, sizeof(header), kPlyHeader, declared);
  std::string s = header;
  for (const auto& p : pts) {
    s.append(reinterpret_cast<const char*>(p.data()), 12);
    s.append("\x10\x20\x30", 3);
  }
  return s;
}

TEST(Cli, TruncatedBody) {
  const std::string f = testing::WriteTempFile("t.ply", PlyWithPoints(3, {{1, 2, 3}, {4, 5, 6}}));
  ExpectInputError(RunAutotour("info " + Quote(f)), f, "truncated");
}

TEST(Cli, HeaderLyingAboutCounts) {
  const std::string f = testing::WriteTempFile("l.ply", PlyWithPoints(2000000000, {{1, 2, 3}}));
  ExpectInputError(RunAutotour("info " + Quote(f)), f);
}

TEST(Cli, NonFiniteCoordinates) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::string f1 = testing::WriteTempFile("nan.ply", PlyWithPoints(2, {{1, 2, 3}, {nan, 0, 0}}));
  ExpectInputError(RunAutotour("info " + Quote(f1)), f1, "non-finite");
  const std::string f2 = testing::WriteTempFile("inf.xyz", "1 2 3\n4 inf 6\n");
  ExpectInputError(RunAutotour("info " + Quote(f2)), f2, "non-finite");
  // --drop-invalid keeps the finite points and counts the others.
  const Result r = RunAutotour("info --json --drop-invalid " + Quote(f1));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"], 1);
  EXPECT_EQ(j["dropped"], 1);
}

TEST(Cli, BadArguments) {
  const Result r = RunAutotour("info");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, ::testing::StartsWith("autotour: error: "));
  EXPECT_EQ(RunAutotour("frobnicate x").exit_code, 2);
  EXPECT_EQ(RunAutotour("--help").exit_code, 0);
}

TEST(Cli, InfoJsonOnTheSampleScene) {
  const Result r = RunAutotour("info --json " + Quote(testing::SourcePath("data/sample/room.ply")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"format", "points", "dropped", "bbox_min", "bbox_max", "has_color",
                          "color_bits", "origin", "spacing"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["points"], 284665);
  EXPECT_EQ(j["has_color"], true);
  EXPECT_EQ(j["color_bits"], 8);
  EXPECT_NEAR(j["bbox_max"][0].get<double>(), 7.0, 1e-5);
  EXPECT_NEAR(j["spacing"].get<double>(), 0.0138, 0.002);
}

// Every file of the peer corpus (PDAL's test data) either loads or fails with the one-line
// contract; never a crash. Which ones must load is asserted per reader in io's tests.
TEST(Cli, PeerCorpusNeverCrashes) {
  const auto dir = testing::SharedDataDir();
  if (!dir) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent";
  int files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(*dir + "/peer_pdal")) {
    if (!e.is_regular_file() || e.path().extension() == ".md") continue;
    const std::string f = e.path().string();
    const Result r = RunAutotour("info --json " + Quote(f));
    ++files;
    if (r.exit_code == 0) {
      EXPECT_TRUE(nlohmann::json::accept(r.out)) << f;
    } else {
      ExpectInputError(r, f);
    }
  }
  EXPECT_GE(files, 32);
}

}  // namespace
}  // namespace autotour
