// End-to-end tests of the `autotour` binary: exit codes and the one-line error contract
// ("autotour: error: <what> (<file>)", exit 2) for every kind of bad input, and the JSON of info.

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/test_utils.h"

extern char** environ;

namespace autotour {
namespace {

struct Result {
  int exit_code = -1;
  std::string out, err;
};

using testing::CountLines;
using testing::ReadFile;

// Runs the autotour binary (AUTOTOUR_BINARY, set by CMake) with a shell-quoted argument string,
// after the shell command `prefix` when given (e.g. "ulimit -d 131072 && ").
Result RunAutotour(const std::string& args, const std::string& prefix = "") {
  const std::string dir = testing::MakeTempDir();
  const std::string cmd = prefix + std::string(AUTOTOUR_BINARY) + " " + args + " >" + dir +
                          "/out 2>" + dir + "/err </dev/null";
  Result r;
  r.exit_code = testing::RunShell(cmd);
  r.out = ReadFile(dir + "/out");
  r.err = ReadFile(dir + "/err");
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
  ExpectInputError(RunAutotour("info --no-suggest /nonexistent/scan.ply"), "/nonexistent/scan.ply",
                   "no such file");
}

TEST(Cli, Directory) {
  const std::string d = testing::MakeTempDir();
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(d)), d, "directory");
}

TEST(Cli, EmptyFile) {
  const std::string f = testing::WriteTempFile("empty.ply", "");
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f)), f, "empty");
}

TEST(Cli, UnknownFormat) {
  const std::string f = testing::WriteTempFile("scan.xyzw", "1 2 3\n");
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f)), f, "unknown point-cloud format");
}

TEST(Cli, GarbageBytes) {
  std::string bytes(4096, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i)
    bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  for (const char* name : {"g.ply", "g.las", "g.pcd", "g.xyz", "g.pts"}) {
    const std::string f =
        testing::WriteTempFile(name, (std::string(name) == "g.ply" ? "ply\n" : "") + bytes);
    ExpectInputError(RunAutotour("info --no-suggest " + Quote(f)), f);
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
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f)), f, "truncated");
}

TEST(Cli, HeaderLyingAboutCounts) {
  const std::string f = testing::WriteTempFile("l.ply", PlyWithPoints(2000000000, {{1, 2, 3}}));
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f)), f);
}

TEST(Cli, NonFiniteCoordinates) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::string f1 =
      testing::WriteTempFile("nan.ply", PlyWithPoints(2, {{1, 2, 3}, {nan, 0, 0}}));
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f1)), f1, "non-finite");
  const std::string f2 = testing::WriteTempFile("inf.xyz", "1 2 3\n4 inf 6\n");
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(f2)), f2, "non-finite");
  // --drop-invalid keeps the finite points and counts the others.
  const Result r = RunAutotour("info --no-suggest --json --drop-invalid " + Quote(f1));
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
  const Result r =
      RunAutotour("info --no-suggest --json " + Quote(testing::SourcePath("data/sample/room.ply")));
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

// The LOD cache: built on the first run into --cache DIR, loaded on the second, rebuilt when
// corrupt; --no-lod reads every point and writes no cache; render draws from it.
TEST(Cli, LodCacheIsBuiltLoadedAndRebuilt) {
  const std::string dir = testing::MakeTempDir();
  const std::string scene = Quote(testing::SourcePath("data/sample/room.ply"));
  const std::string cache = " --cache " + Quote(dir + "/cache");
  Result r = RunAutotour("info --no-suggest --json " + scene + cache);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["lod"].is_object());
  EXPECT_EQ(j["lod"]["cache_status"].get<std::string>().rfind("built", 0), 0u) << j["lod"];
  EXPECT_GE(j["lod"]["levels"].get<int>(), 2);
  EXPECT_GT(j["lod"]["nodes"].get<int>(), 8);
  const std::string file = j["lod"]["cache"].get<std::string>();
  EXPECT_EQ(file.rfind(dir + "/cache/room.ply-", 0), 0u) << file;
  EXPECT_GT(j["lod"]["cache_bytes"].get<double>(), 284665.0 * 16);
  EXPECT_EQ(j["points"], 284665);
  r = RunAutotour("info --no-suggest --json " + scene + cache);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["lod"]["cache_status"], "loaded");
  EXPECT_EQ(j["points"], 284665);
  EXPECT_NEAR(j["spacing"].get<double>(), 0.0138, 0.002);
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(5000);
    f.put('\x7f');
  }
  r = RunAutotour("info --no-suggest --json " + scene + cache);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_NE(j["lod"]["cache_status"].get<std::string>().find("corrupt"), std::string::npos)
      << j["lod"];
  r = RunAutotour("info --no-suggest --json --no-lod " + scene);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["lod"].is_null());
  // render: the LOD view and the every-point view of the sample room.
  const std::string pose = " --pose 1.0,2.5,1.6,0,0 ";
  r = RunAutotour("render " + scene + pose + "-o " + Quote(dir + "/lod.png") + cache);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunAutotour("render " + scene + pose + "-o " + Quote(dir + "/all.png") + " --no-lod");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(std::filesystem::file_size(dir + "/lod.png"), 1000u);
  EXPECT_GT(std::filesystem::file_size(dir + "/all.png"), 1000u);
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
    const Result r = RunAutotour("info --no-suggest --json " + Quote(f));
    ++files;
    if (r.exit_code == 0) {
      EXPECT_TRUE(nlohmann::json::accept(r.out)) << f;
    } else {
      ExpectInputError(r, f);
    }
  }
  EXPECT_GE(files, 32);
}

// ---- E57 ----------------------------------------------------------------------------------------

// `info` lists the scans of an E57 file with their counts and poses; `--scan N` reads one; the
// two scans of PDAL's A_B file add up to the whole.
TEST(CliE57, InfoListsScansAndScanSelectsOne) {
  AT_SHARED_DATA_OR_SKIP(lion, "peer_e57/lion_takanawa_3scans.e57");
  AT_SHARED_DATA_OR_SKIP(ab, "peer_e57/pdal_A_B.e57");
  const Result text = RunAutotour("info --no-suggest --no-lod " + Quote(lion));
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, ::testing::HasSubstr("format      e57 1.0 (3 scans)"));
  EXPECT_THAT(text.out, ::testing::HasSubstr(
                            "scan 1      'station 2': 78241 records, 78241 points read, pose q "
                            "(w x y z) 0.865893504 0.00872620322 0.0151142273 -0.499923848"));
  const Result one = RunAutotour("info --no-suggest --no-lod --json --scan 1 " + Quote(lion));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const nlohmann::json j = nlohmann::json::parse(one.out);
  EXPECT_EQ(j["points"], 78241);
  ASSERT_EQ(j["scans"].size(), 3u);
  EXPECT_EQ(j["scans"][0]["selected"], false);
  EXPECT_EQ(j["scans"][1]["points"], 78241);
  EXPECT_EQ(j["scans"][2]["records"], 113218);
  ExpectInputError(RunAutotour("info --no-suggest --no-lod --scan 3 " + Quote(lion)), lion,
                   "--scan 3: the E57 file has 3 scans (0 to 2)");
  auto points = [&](const std::string& extra) {
    const Result r = RunAutotour("info --no-suggest --no-lod --json " + extra + Quote(ab));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["points"].get<int>();
  };
  EXPECT_EQ(points("--scan 0 "), 2);
  EXPECT_EQ(points("--scan 1 "), 4);
  EXPECT_EQ(points(""), 6);
  // A scan of its own is also a cache of its own.
  const std::string cache = testing::MakeTempDir();
  const Result lod0 =
      RunAutotour("info --no-suggest --json --scan 0 --cache " + Quote(cache) + " " + Quote(lion));
  const Result lod2 =
      RunAutotour("info --no-suggest --json --scan 2 --cache " + Quote(cache) + " " + Quote(lion));
  ASSERT_EQ(lod0.exit_code, 0) << lod0.err;
  ASSERT_EQ(lod2.exit_code, 0) << lod2.err;
  EXPECT_EQ(nlohmann::json::parse(lod0.out)["points"], 150530);
  EXPECT_EQ(nlohmann::json::parse(lod2.out)["points"], 113218);
  const Result again =
      RunAutotour("info --no-suggest --json --scan 0 --cache " + Quote(cache) + " " + Quote(lion));
  const nlohmann::json a = nlohmann::json::parse(again.out);
  EXPECT_EQ(a["points"], 150530);
  EXPECT_EQ(a["lod"]["cache_status"], "loaded");
  EXPECT_EQ(a["scans"][0]["points"], 150530);  // the listing survives the cache
  // --scan is for E57 files alone, and an index.
  AT_SHARED_DATA_OR_SKIP(ply, "statue_lion_takanawa/lion_takanawa.ply");
  ExpectInputError(RunAutotour("info --no-suggest --no-lod --scan 0 " + Quote(ply)), ply,
                   "--scan 0 selects a scan of an E57 file; this file is not E57");
  for (const char* bad : {"-1", "one"}) {
    ExpectInputError(
        RunAutotour("info --no-suggest --no-lod --scan " + std::string(bad) + " " + Quote(lion)),
        "run 'autotour --help'",
        "--scan: a scan index is 0 or more (as `info` lists the scans), not " + std::string(bad));
  }
  // explore reads the one scan, and its summary (what --resume reads back) keeps the selection.
  const std::string tour = testing::MakeTempDir() + "/tour";
  const Result explore = RunAutotour("explore --no-lod --scan 1 --steps 2 --no-video --no-report " +
                                     Quote(lion) + " --out " + Quote(tour));
  ASSERT_EQ(explore.exit_code, 0) << explore.err;
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(tour + "/summary.json"));
  EXPECT_EQ(summary["options"]["command"]["scan"], 1);
  EXPECT_EQ(summary["scene"]["points"], 78241);
  ExpectInputError(RunAutotour("explore --no-lod --scan 7 --steps 2 " + Quote(lion) + " --out " +
                               Quote(tour + "2")),
                   lion, "--scan 7: the E57 file has 3 scans (0 to 2)");
  // render takes --scan too.
  const std::string png = testing::MakeTempDir() + "/lion.png";
  const Result render = RunAutotour("render --no-lod --scan 0 " + Quote(lion) +
                                    " --pose -2.9,9,0,-90,-10 -o " + Quote(png));
  EXPECT_EQ(render.exit_code, 0) << render.err;
  EXPECT_TRUE(std::filesystem::exists(png));
}

// Every file of peer_e57, and truncated, lying and random E57 files, load or give the one-line
// error with exit 2.
TEST(CliE57, DamagedFilesAreOneLineErrors) {
  const auto dir = testing::SharedDataDir();
  if (!dir) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent";
  int loaded = 0, refused = 0;
  for (const auto& e : std::filesystem::directory_iterator(*dir + "/peer_e57")) {
    if (e.path().extension() != ".e57") continue;
    const std::string f = e.path().string();
    const Result r = RunAutotour("info --no-suggest --no-lod --json " + Quote(f));
    if (r.exit_code == 0) {
      EXPECT_TRUE(nlohmann::json::accept(r.out)) << f;
      ++loaded;
    } else {
      ExpectInputError(r, f);
      ++refused;
    }
  }
  EXPECT_EQ(loaded, 13);
  EXPECT_EQ(refused, 6);
  const std::string a4 = ReadFile(*dir + "/peer_e57/pdal_A4.e57");
  ASSERT_EQ(a4.size(), 4096u);
  for (std::size_t n : {8, 47, 48, 1023, 1024, 2048, 3000, 4095}) {
    const std::string f = testing::WriteTempFile("cut.e57", a4.substr(0, n));
    ExpectInputError(RunAutotour("info --no-suggest --no-lod " + Quote(f)), f);
  }
  std::string random(8192, '\0');
  std::mt19937 rng(57);
  for (char& c : random) c = static_cast<char>(rng());
  const std::string r1 = testing::WriteTempFile("random.e57", random);
  ExpectInputError(RunAutotour("info --no-suggest --no-lod " + Quote(r1)), r1);
  const std::string r2 = testing::WriteTempFile("random.bin", "ASTM-E57" + random);
  ExpectInputError(RunAutotour("info --no-suggest --no-lod " + Quote(r2)), r2);
  // A header that lies about the file length.
  std::string lying = a4;
  lying[16] = 0x10;
  const std::string r3 = testing::WriteTempFile("lying.e57", lying);
  ExpectInputError(RunAutotour("info --no-suggest --no-lod " + Quote(r3)), r3, "CRC-32C");
}

// A COPC file opens through its own hierarchy: `info` shows its levels and nodes and says so, and
// writes no cache; a damaged one is the one-line error.
TEST(Cli, CopcInfoShowsTheFilesOwnHierarchy) {
  AT_SHARED_DATA_OR_SKIP(f, "peer_pdal/copc/lone-star.copc.laz");
  const std::string cache = testing::MakeTempDir();
  const Result r = RunAutotour("info --no-suggest " + Quote(f) + " --cache " + Quote(cache));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, ::testing::HasSubstr("format      copc (las 1.4 pdrf 6)"));
  EXPECT_THAT(r.out, ::testing::HasSubstr("points      518862\n"));
  EXPECT_THAT(r.out, ::testing::HasSubstr("lod         3 levels, 15 nodes (12 leaves), points per "
                                          "level 58393 105600 354869, nodes per level 1 4 10\n"));
  EXPECT_THAT(r.out, ::testing::HasSubstr("lod source  the file's own COPC hierarchy: 1 page"));
  EXPECT_TRUE(std::filesystem::is_empty(cache));
  const Result j = RunAutotour("info --no-suggest --json " + Quote(f));
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const nlohmann::json lod = nlohmann::json::parse(j.out)["lod"];
  EXPECT_EQ(lod["source"], "copc");
  EXPECT_EQ(lod["copc"]["pages"], 1);
  EXPECT_NEAR(lod["copc"]["halfsize"].get<double>(), 20.38, 0.01);
  // --no-lod: every point, read as the LAZ 1.4 file it also is.
  const Result flat = RunAutotour("info --no-suggest --no-lod " + Quote(f));
  ASSERT_EQ(flat.exit_code, 0) << flat.err;
  EXPECT_THAT(flat.out, ::testing::HasSubstr("points      518862\n"));
  EXPECT_THAT(flat.out, ::testing::HasSubstr("lod         off (--no-lod)"));
  // Truncated: the hierarchy (at the end) is cut off. Damaged chunks: pipeline's
  // ReadCopcOctree.DamagedRealFilesGiveOneClearLine.
  const std::string bytes = ReadFile(f);
  const std::string t = testing::WriteTempFile("t.copc.laz", bytes.substr(0, bytes.size() / 2));
  ExpectInputError(RunAutotour("info --no-suggest " + Quote(t)), t, "malformed COPC hierarchy");
}

// Truncated, lying and garbled LAZ and COPC files (made from the peer files in a temp dir): one
// line and exit 2 from `info`, which reads every point (through the COPC hierarchy for COPC).
TEST(Cli, DamagedLazAndCopcFilesAreOneLineErrors) {
  const auto dir = testing::SharedDataDir();
  if (!dir) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent";
  int cases = 0;
  for (const char* name : {"laz/autzen_trim.laz", "laz/lone-star.laz", "copc/lone-star.copc.laz",
                           "copc/1.2-with-color.copc.laz"}) {
    const std::string bytes = ReadFile(*dir + "/peer_pdal/" + name);
    ASSERT_GT(bytes.size(), 4096u) << name;
    const std::string base = std::filesystem::path(name).filename().string();
    auto expect_error = [&](const std::string& variant, const std::string& data) {
      const std::string f = testing::WriteTempFile(variant + "-" + base, data);
      SCOPED_TRACE(variant + " " + name);
      const Result r = RunAutotour("info --no-suggest " + Quote(f));
      // A damaged COPC node is named after the file: "(<file>, node L-X-Y-Z)".
      const std::size_t node = r.err.find(", node ");
      if (node != std::string::npos && r.err.ends_with(")\n")) {
        Result named = r;
        named.err = r.err.substr(0, node) + ")\n";
        ExpectInputError(named, f);
      } else {
        ExpectInputError(r, f);
      }
      ++cases;
    };
    // Cut inside the point data, and just before the end (the chunk table or the hierarchy).
    expect_error("cut-half", bytes.substr(0, bytes.size() / 2));
    expect_error("cut-end", bytes.substr(0, bytes.size() - 100));
    // The header's point count (legacy u32 at 107, LAS 1.4's u64 at 247) lying x1000.
    std::string lying = bytes;
    std::uint32_t legacy = 0;
    std::memcpy(&legacy, lying.data() + 107, 4);
    if (legacy != 0) {
      legacy *= 1000;
      std::memcpy(lying.data() + 107, &legacy, 4);
    }
    if (static_cast<unsigned char>(lying[25]) >= 4) {
      std::uint64_t count = 0;
      std::memcpy(&count, lying.data() + 247, 8);
      count *= 1000;
      std::memcpy(lying.data() + 247, &count, 8);
    }
    expect_error("lying", lying);
    // Random bytes over a stretch of the compressed points (after the header and VLRs).
    std::string garbled = bytes;
    std::uint32_t points_at = 0;
    std::memcpy(&points_at, garbled.data() + 96, 4);
    for (std::size_t i = points_at + 200;
         i < std::min<std::size_t>(garbled.size(), points_at + 2200u); ++i)
      garbled[i] = static_cast<char>((i * 2654435761u) >> 13);
    expect_error("garbled", garbled);
  }
  EXPECT_EQ(cases, 16);
}

// ---- explore -------------------------------------------------------------------------------

const std::string kRoomStart = "--start 1.0,2.5,1.6,0,0";

std::string Room() { return Quote(testing::SourcePath("data/sample/room.ply")); }

// `info` suggests the up axis and the start explore would choose by itself (issue 19); render
// and probe refuse --up auto with a line that says where to find it.
TEST(Cli, InfoSuggestsTheUpAxisAndTheStart) {
  const Result r = RunAutotour("info " + Room());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, ::testing::HasSubstr("up          auto: up (0.000, "));
  EXPECT_THAT(r.out, ::testing::HasSubstr("1.000) from planes ("));
  EXPECT_THAT(r.out, ::testing::HasSubstr("start       auto: "));
  const Result j = RunAutotour("info --json " + Room());
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const nlohmann::json s = nlohmann::json::parse(j.out)["suggested"];
  EXPECT_EQ(s["up"]["method"], "planes");
  EXPECT_LT(s["up"]["degrees_from_z"].get<double>(), 1.0);
  ASSERT_TRUE(s["start"].is_object()) << s.dump();
  EXPECT_GT(s["start"]["entropy"].get<double>(), s["start"]["entropy_median"].get<double>());
  // The same start as a tour's automatic one.
  const std::string out = testing::MakeTempDir() + "/t";
  const Result t = RunAutotour("explore " + Room() + " --steps 1 --out " + Quote(out));
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  EXPECT_EQ(summary["options"]["camera"]["start"]["eye"], s["start"]["eye"]);
  EXPECT_EQ(summary["options"]["camera"]["up"], s["up"]["up"]);
  const Result quiet = RunAutotour("info --no-suggest --json " + Room());
  EXPECT_FALSE(nlohmann::json::parse(quiet.out).contains("suggested"));
  // A scan of three points: described, without a start (the suggestion never fails `info`).
  const std::string tiny = testing::WriteTempFile(
      "tiny.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  const Result t3 = RunAutotour("info " + Quote(tiny));
  EXPECT_EQ(t3.exit_code, 0) << t3.err;
  EXPECT_THAT(t3.out, ::testing::HasSubstr("start       auto: none"));
  const Result render = RunAutotour("render " + Room() + " --pose 1,2.5,1.6,0,0 --up auto -o " +
                                    Quote(testing::MakeTempDir() + "/v.png"));
  EXPECT_EQ(render.exit_code, 2);
  EXPECT_THAT(render.err, ::testing::HasSubstr("auto is for explore"));
}

int CountFiles(const std::string& dir, const std::string& extension) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    n += e.path().extension() == extension;
  return n;
}

bool HaveProgram(const char* name) {
  return std::system((std::string("command -v ") + name + " >/dev/null 2>&1").c_str()) == 0;
}

nlohmann::json ReadJson(const std::string& path) {
  return nlohmann::json::parse(ReadFile(path), nullptr, /*allow_exceptions=*/false);
}

TEST(CliExplore, WritesEveryFileWithConsistentLineCounts) {
  const std::string out = testing::MakeTempDir() + "/tour";
  const bool video = HaveProgram("ffmpeg");
  if (!video) std::fprintf(stderr, "SKIPPED LOUDLY: ffmpeg absent, tour.mp4 not checked\n");
  constexpr int kSteps = 6;
  const Result r = RunAutotour("explore " + Room() + " " + kRoomStart + " --steps " +
                               std::to_string(kSteps) + " --out " + Quote(out) +
                               " --frames --report --size 160x120" + (video ? " --video" : ""));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_EQ(CountLines(out + "/trajectory.tum"), kSteps);
  EXPECT_EQ(CountLines(out + "/metrics.csv"), kSteps + 1);
  EXPECT_EQ(CountLines(out + "/diagnostics.csv"), kSteps + 1);
  EXPECT_EQ(CountFiles(out + "/frames", ".png"), kSteps);
  EXPECT_THAT(
      ReadFile(out + "/metrics.csv"),
      // The contract's columns first, in order (DESIGN.md), then the appended ones
      // (docs/outputs.md).
      ::testing::StartsWith("step,phase,entropy,obstacle_cost,obstacles,flow_mean,step_length,"
                            "x,y,z,pan_deg,tilt_deg,flow_cosine,move_angle_deg,surface_seen\n"));
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["steps"], kSteps);
  EXPECT_EQ(summary["interrupted"], false);
  EXPECT_EQ(summary["finished"], true);
  EXPECT_GT(summary["steps_per_second"].get<double>(), 0.0);
  EXPECT_EQ(summary["scene"]["points"], 284665);
  EXPECT_EQ(summary["options"]["steps"], kSteps);
  EXPECT_EQ(summary["options"]["camera"]["width"], 160);
  EXPECT_THAT(ReadFile(out + "/report.html"), ::testing::HasSubstr("id=\"entropy-plot\""));
  if (video) {
    EXPECT_TRUE(std::filesystem::exists(out + "/tour.mp4"));
  }
  // The first pose is the start pose: eye (1, 2.5, 1.6), looking along +X with up +Z.
  std::ifstream tum(out + "/trajectory.tum");
  double t, x, y, z, qx, qy, qz, qw;
  tum >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
  EXPECT_DOUBLE_EQ(t, 0.0);
  EXPECT_NEAR(x, 1.0, 1e-6);
  EXPECT_NEAR(y, 2.5, 1e-6);
  EXPECT_NEAR(z, 1.6, 1e-6);
  EXPECT_NEAR(std::abs(qw), 0.5, 1e-6);  // world_from_cam maps z (forward) to +X
}

TEST(CliExplore, PrintConfigIsAValidConfigFile) {
  const Result r = RunAutotour("explore --print-config --flow 2.5 --mode max");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false, /*ignore_comments=*/true);
  ASSERT_TRUE(j.is_object()) << r.out;
  EXPECT_EQ(j["controller"]["flow"], 2.5);
  EXPECT_EQ(j["mode"], "max");
  EXPECT_THAT(r.out, ::testing::HasSubstr("// default"));
  // Fed back as --config, it is accepted.
  const std::string config = testing::WriteTempFile("config.json", r.out);
  const Result again = RunAutotour("explore --print-config --config " + Quote(config));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, r.out);
}

TEST(CliExplore, ConfigFileIsOverriddenByFlags) {
  const std::string config = testing::WriteTempFile(
      "c.json", R"({"steps": 3, "controller": {"flow": 1.5}, "tour": {"fps": 10}})");
  const Result r = RunAutotour("explore --print-config --config " + Quote(config) + " --flow 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false, true);
  EXPECT_EQ(j["steps"], 3);
  EXPECT_EQ(j["controller"]["flow"], 4.0);
  EXPECT_EQ(j["tour"]["fps"], 10.0);
}

TEST(CliExplore, ExistingOutputDirectoryIsRefused) {
  const std::string out = testing::MakeTempDir();
  std::ofstream(out + "/summary.json") << "{\"mine\": true}\n";
  ExpectInputError(
      RunAutotour("explore " + Room() + " " + kRoomStart + " --steps 2 --out " + Quote(out)), out,
      "--force");
  EXPECT_EQ(ReadFile(out + "/summary.json"), "{\"mine\": true}\n");
  // --force replaces it.
  const Result r = RunAutotour("explore " + Room() + " " + kRoomStart +
                               " --steps 2 --size 80x60 --out " + Quote(out) + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ReadJson(out + "/summary.json")["steps"], 2);
}

TEST(CliExplore, BadArgumentsAreOneLineErrors) {
  const std::string out = testing::MakeTempDir() + "/tour";
  const std::string base = "explore " + Room() + " --steps 2 --out " + Quote(out);
  ExpectInputError(RunAutotour(base + " --start 1,2,3"), "--start");
  ExpectInputError(RunAutotour(base + " --start 1,2,3,0,95"), "--start");
  ExpectInputError(RunAutotour(base + " --start a,b,c,d,e"), "--start");
  ExpectInputError(RunAutotour(base + " " + kRoomStart + " --flow -1"), "--flow");
  const std::string config = testing::WriteTempFile("c.json", R"({"controller": {"flw": 2}})");
  ExpectInputError(RunAutotour(base + " " + kRoomStart + " --config " + Quote(config)), config,
                   "unknown option 'controller.flw'");
  ExpectInputError(
      RunAutotour("explore /nonexistent.ply " + kRoomStart + " --steps 2 --out " + Quote(out)),
      "/nonexistent.ply");
  EXPECT_FALSE(std::filesystem::exists(out));  // no run started: nothing created
  EXPECT_EQ(RunAutotour(base + " " + kRoomStart + " --mode sideways").exit_code, 2);
}

// Issue 19: `autotour explore SCENE` needs nothing else: the start is chosen (--start auto), the
// output goes to <scene name>.tour in the current directory (then .tour-2: never an existing
// directory), the steps default to a cap (3000, --print-config says so).
TEST(CliExplore, NoStartNoOutNoStepsNeeded) {
  const std::string cwd = testing::MakeTempDir();
  const std::string cd = "cd " + Quote(cwd) + " && ";
  const Result first = RunAutotour("explore " + Room() + " --steps 2", cd);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_THAT(first.err, ::testing::HasSubstr("start (auto)"));
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(cwd + "/room.tour/summary.json"));
  EXPECT_TRUE(summary["options"]["camera"]["start"]["auto"].is_object());
  EXPECT_EQ(summary["steps"].get<int>(), 2);
  const Result second = RunAutotour("explore " + Room() + " --steps 2 --start auto", cd);
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_TRUE(std::filesystem::exists(cwd + "/room.tour-2/summary.json"));
  // The same seed, the same start.
  const nlohmann::json again = nlohmann::json::parse(ReadFile(cwd + "/room.tour-2/summary.json"));
  EXPECT_EQ(again["options"]["camera"]["start"]["eye"],
            summary["options"]["camera"]["start"]["eye"]);
  const Result config = RunAutotour("explore --print-config");
  ASSERT_EQ(config.exit_code, 0);
  EXPECT_THAT(config.out, ::testing::HasSubstr("\"steps\": 3000"));
}

// In an interactive terminal (a pseudo-terminal from util-linux `script`) a tour writes its video
// and its report without being asked; --no-video / --no-report skip them; from a script (the
// other tests) only what is asked is written.
TEST(CliExplore, AnInteractiveTerminalGetsTheVideoAndTheReport) {
  if (std::system("command -v script >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "SKIPPED LOUDLY: no util-linux script";
  const std::string dir = testing::MakeTempDir();
  auto run = [&](const std::string& name, const std::string& flags) {
    const std::string inner = std::string(AUTOTOUR_BINARY) + " explore " + Room() + " " +
                              kRoomStart + " --steps 5 --out " + dir + "/" + name + " " + flags;
    const std::string cmd = "script -qec \"" + inner + "\" /dev/null >/dev/null 2>&1 </dev/null";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(run("tty", ""), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/tty/report.html"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/tty/tour.mp4"));
  ASSERT_EQ(run("quiet", "--no-video --no-report"), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/quiet/summary.json"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/quiet/report.html"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/quiet/tour.mp4"));
}

// An unknown command is named with the real ones; -q / -v work after the command too.
TEST(Cli, UnknownCommandAndFlagsAfterTheCommand) {
  const Result unknown = RunAutotour("frobnicate x");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_THAT(unknown.err, ::testing::HasSubstr("unknown command 'frobnicate'"));
  EXPECT_THAT(unknown.err, ::testing::HasSubstr("info, render, probe, explore"));
  EXPECT_EQ(std::count(unknown.err.begin(), unknown.err.end(), '\n'), 1);
  const Result quiet =
      RunAutotour("render " + Room() + " " + std::string("--pose 1,2.5,1.6,0,0 -o ") +
                  Quote(testing::MakeTempDir() + "/v.png") + " -q");
  EXPECT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_TRUE(quiet.err.empty()) << quiet.err;
}

// Starts autotour with `args` (no shell), stdout/stderr to files in `log_dir`; returns its pid.
pid_t SpawnAutotour(const std::vector<std::string>& args, const std::string& log_dir) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, (log_dir + "/out").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, (log_dir + "/err").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> all = {AUTOTOUR_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int error = posix_spawn(&pid, AUTOTOUR_BINARY, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return error == 0 ? pid : -1;
}

// Waits until `path` has at least `lines` lines (or 60 s pass).
bool WaitForLines(const std::string& path, int lines) {
  for (int i = 0; i < 600; ++i) {
    if (CountLines(path) >= lines) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

TEST(CliExplore, CtrlCStopsCleanlyWithValidFiles) {
  const std::string logs = testing::MakeTempDir();
  const std::string out = logs + "/tour";
  const pid_t pid = SpawnAutotour(
      {"explore", testing::SourcePath("data/sample/room.ply"), "--start", "1.0,2.5,1.6,0,0",
       "--steps", "100000", "--size", "80x60", "--out", out, "--frames", "--report"},
      logs);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitForLines(out + "/trajectory.tum", 5)) << ReadFile(logs + "/err");
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130) << ReadFile(logs + "/err");  // 128 + SIGINT: documented
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["termination"], "interrupted");
  EXPECT_EQ(summary["finished"], true);
  const int steps = summary["steps"].get<int>();
  EXPECT_GE(steps, 5);
  EXPECT_EQ(CountLines(out + "/trajectory.tum"), steps);
  EXPECT_EQ(CountLines(out + "/metrics.csv"), steps + 1);
  EXPECT_EQ(CountFiles(out + "/frames", ".png"), steps);
  EXPECT_TRUE(std::filesystem::exists(out + "/report.html"));
}

TEST(CliExplore, KilledRunLeavesValidFilesThatSayItDidNotFinish) {
  const std::string logs = testing::MakeTempDir();
  const std::string out = logs + "/tour";
  const pid_t pid = SpawnAutotour(
      {"explore", testing::SourcePath("data/sample/room.ply"), "--start", "1.0,2.5,1.6,0,0",
       "--steps", "100000", "--size", "80x60", "--out", out, "--frames"},
      logs);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitForLines(out + "/trajectory.tum", 30)) << ReadFile(logs + "/err");
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["termination"], "running");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["finished"], false);
  // Whole lines only; the files may differ by the one step being written at the kill.
  const std::string tum = ReadFile(out + "/trajectory.tum");
  const std::string metrics = ReadFile(out + "/metrics.csv");
  ASSERT_FALSE(tum.empty());
  EXPECT_EQ(tum.back(), '\n');
  EXPECT_EQ(metrics.back(), '\n');
  EXPECT_LE(std::abs(CountLines(out + "/trajectory.tum") - (CountLines(out + "/metrics.csv") - 1)),
            1);
  EXPECT_LE(summary["steps"].get<int>(), CountLines(out + "/trajectory.tum"));
}

// A comma-separated file with a header line (the project's own files need no quoting).
namespace tour_csv {
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};
inline std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream in(line);
  std::string x;
  while (std::getline(in, x, ',')) f.push_back(x);
  return f;
}
inline Table Read(const std::string& path) {
  Table t;
  std::ifstream in(path);
  std::string line;
  if (std::getline(in, line)) t.columns = Split(line);
  while (std::getline(in, line)) t.rows.push_back(Split(line));
  return t;
}
}  // namespace tour_csv

// ---- kill, resume, degenerate inputs -------------------------------------------------------

namespace fs = std::filesystem;

// Waits (polling every 5 ms, up to 60 s) until `path` has at least `lines` lines.
bool WaitForLinesFast(const std::string& path, int lines) {
  for (int i = 0; i < 12000; ++i) {
    if (CountLines(path) >= lines) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// Every output file of a stopped (killed) tour is parseable and consistent with the others.
// Returns the checkpoint's step count.
int ExpectConsistentOutputs(const std::string& out) {
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  EXPECT_TRUE(summary.is_object()) << "summary.json does not parse";
  const nlohmann::json state = ReadJson(out + "/state.json");
  EXPECT_TRUE(state.is_object()) << "state.json does not parse";
  if (!summary.is_object() || !state.is_object()) return -1;
  EXPECT_EQ(summary["finished"], false);
  EXPECT_EQ(summary["interrupted"], true);
  const std::string tum = ReadFile(out + "/trajectory.tum");
  const std::string metrics = ReadFile(out + "/metrics.csv");
  const std::string diagnostics = ReadFile(out + "/diagnostics.csv");
  for (const std::string* s : {&tum, &metrics, &diagnostics}) {
    if (!s->empty()) {
      EXPECT_EQ(s->back(), '\n') << "a line file ends with a partial line";
    }
  }
  const std::vector<std::string> tum_lines = Lines(out + "/trajectory.tum");
  for (const std::string& line : tum_lines) {
    std::istringstream fields(line);
    double v[8];
    int n = 0;
    while (n < 8 && fields >> v[n]) ++n;
    EXPECT_EQ(n, 8) << line;
    for (int i = 0; i < n; ++i) EXPECT_TRUE(std::isfinite(v[i])) << line;
  }
  const int steps = static_cast<int>(tum_lines.size());
  for (const std::string& name : {std::string("metrics.csv"), std::string("diagnostics.csv")}) {
    const std::vector<std::string> lines = Lines(out + "/" + name);
    EXPECT_FALSE(lines.empty()) << name << " has no header";
    if (lines.empty()) continue;
    const auto commas = std::count(lines[0].begin(), lines[0].end(), ',');
    for (const std::string& l : lines)
      EXPECT_EQ(std::count(l.begin(), l.end(), ','), commas) << name;
    // The trajectory line of a step is written first: at most one line ahead.
    const int rows = static_cast<int>(lines.size()) - 1;
    EXPECT_TRUE(rows == steps || rows == steps - 1) << name << ": " << rows << " vs " << steps;
  }
  const int checkpoint = state["next_step"].get<int>();
  EXPECT_LE(checkpoint, steps);
  EXPECT_GE(checkpoint, steps - 1);
  EXPECT_LE(summary["steps"].get<int>(), steps);
  // Frames: complete PNGs only (each appears by rename), one per step at most.
  for (const auto& e : fs::directory_iterator(out + "/frames")) {
    if (e.path().extension() != ".png") continue;
    const std::string png = ReadFile(e.path().string());
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << e.path();
    EXPECT_LT(std::stoi(e.path().stem().string()), steps) << e.path();
  }
  return checkpoint;
}

std::vector<std::string> TourArgs(const std::string& out, int steps) {
  return {"explore", testing::SourcePath("data/sample/room.ply"),
          "--start", "1.0,2.5,1.6,0,0",
          "--steps", std::to_string(steps),
          "--size",  "80x60",
          "--out",   out,
          "--frames"};
}

std::string JoinQuoted(const std::vector<std::string>& args) {
  std::string s;
  for (const std::string& a : args) s += Quote(a) + " ";
  return s;
}

void ExpectSameTour(const std::string& a, const std::string& b) {
  for (const char* f : {"trajectory.tum", "metrics.csv", "diagnostics.csv"}) {
    EXPECT_EQ(ReadFile(a + "/" + f), ReadFile(b + "/" + f)) << f << " differs";
  }
  int frames = 0;
  for (const auto& e : fs::directory_iterator(a + "/frames")) {
    const std::string other = b + "/frames/" + e.path().filename().string();
    EXPECT_EQ(ReadFile(e.path().string()), ReadFile(other)) << other;
    ++frames;
  }
  EXPECT_EQ(frames, CountFiles(b + "/frames", ".png"));
  const nlohmann::json sa = ReadJson(a + "/summary.json"), sb = ReadJson(b + "/summary.json");
  EXPECT_EQ(sa["steps"], sb["steps"]);
  EXPECT_EQ(sa["termination"], sb["termination"]);
  EXPECT_EQ(sa["statistics"], sb["statistics"]);
  EXPECT_EQ(sb["finished"], true);
  EXPECT_EQ(sb["interrupted"], false);
}

// The issue's test: SIGKILL a running tour at a random step (twice: the resumed run is killed
// too), check every output file after each kill, resume, and compare with an uninterrupted run,
// byte for byte (trajectory, metrics, diagnostics, frames) and in the summary's statistics.
TEST(CliResume, KilledTwiceAtRandomStepsResumesToTheUninterruptedTour) {
  constexpr int kSteps = 400;  // kills at <= 200: margin for a loaded machine
  const std::string root = testing::MakeTempDir();
  const std::string full = root + "/full", part = root + "/part";
  const Result r = RunAutotour(JoinQuoted(TourArgs(full, kSteps)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(CountLines(full + "/trajectory.tum"), kSteps);
  std::mt19937 rng(testing::kTestSeed);
  const int kill1 = std::uniform_int_distribution<int>(2, 100)(rng);
  const int kill2 = std::uniform_int_distribution<int>(kill1 + 20, 200)(rng);
  int resumed_at = 0;
  for (int round = 0; round < 2; ++round) {
    const std::vector<std::string> args =
        round == 0 ? TourArgs(part, kSteps) : std::vector<std::string>{"explore", "--resume", part};
    const pid_t pid = SpawnAutotour(args, root);
    ASSERT_GT(pid, 0);
    ASSERT_TRUE(WaitForLinesFast(part + "/trajectory.tum", round == 0 ? kill1 : kill2))
        << ReadFile(root + "/err");
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status))
        << "the tour ended before the kill: " << ReadFile(root + "/err");
    const int checkpoint = ExpectConsistentOutputs(part);
    std::printf("kill %d at >= %d steps: checkpoint at step %d, %d trajectory lines\n", round + 1,
                round == 0 ? kill1 : kill2, checkpoint, CountLines(part + "/trajectory.tum"));
    EXPECT_GE(checkpoint, resumed_at);
    resumed_at = checkpoint;
  }
  // A kill inside a step leaves lines beyond the checkpoint (here made certain: a whole line and
  // a partial one); the resume drops them.
  std::ofstream(part + "/metrics.csv", std::ios::app) << "999,max,1,2,3,4,5,6,7,8,9,10\n";
  std::ofstream(part + "/trajectory.tum", std::ios::app) << "9.99 1 2";
  const Result resumed = RunAutotour("explore --resume " + Quote(part));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_THAT(resumed.err, ::testing::HasSubstr("resuming the tour"));
  // The appended line, plus the step after the checkpoint when the kill fell between a step's
  // lines and its checkpoint (both happen).
  EXPECT_THAT(resumed.err, ::testing::ContainsRegex("dropped [12] line"));
  ExpectSameTour(full, part);
  const nlohmann::json summary = ReadJson(part + "/summary.json");
  EXPECT_EQ(summary["resume"]["sessions"], 3);
  EXPECT_EQ(summary["files"]["frames_written"], kSteps);
  // A finished tour has nothing to resume.
  ExpectInputError(RunAutotour("explore --resume " + Quote(part)), part, "nothing to resume");
}

// SIGTERM stops like Ctrl-C (exit 143, summary "interrupted"), and the tour resumes to the same
// trajectory as the uninterrupted one, with --video and --report.
TEST(CliResume, SigtermThenResumeGivesTheSameTour) {
  constexpr int kSteps = 150;
  const std::string root = testing::MakeTempDir();
  const std::string full = root + "/full", part = root + "/part";
  const bool video = HaveProgram("ffmpeg");
  if (!video)
    std::fprintf(stderr, "SKIPPED LOUDLY: ffmpeg absent, the resumed video not checked\n");
  std::vector<std::string> args = TourArgs(full, kSteps);
  args.push_back("--report");
  if (video) args.push_back("--video");
  ASSERT_EQ(RunAutotour(JoinQuoted(args)).exit_code, 0);
  args = TourArgs(part, kSteps);
  args.push_back("--report");
  if (video) args.push_back("--video");
  const pid_t pid = SpawnAutotour(args, root);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitForLinesFast(part + "/trajectory.tum", 40)) << ReadFile(root + "/err");
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 143);
  EXPECT_THAT(ReadFile(root + "/err"), ::testing::HasSubstr("--resume"));
  const nlohmann::json stopped = ReadJson(part + "/summary.json");
  EXPECT_EQ(stopped["termination"], "interrupted");
  EXPECT_LT(stopped["steps"].get<int>(), kSteps);
  EXPECT_EQ(ReadJson(part + "/state.json")["next_step"], stopped["steps"]);
  const Result resumed = RunAutotour("explore --resume " + Quote(part));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  ExpectSameTour(full, part);
  EXPECT_THAT(ReadFile(part + "/report.html"), ::testing::HasSubstr("id=\"entropy-plot\""));
  if (video) {
    const nlohmann::json summary = ReadJson(part + "/summary.json");
    EXPECT_EQ(summary["files"]["video"], "tour.mp4");
    EXPECT_EQ(summary["files"]["video_frames"], kSteps);
    EXPECT_EQ(summary["resume"]["frames_rendered"], 0);  // all kept by the stopped run
  }
}

// A kill while the video is encoded (the loop has ended) leaves a summary that says so
// (finished: false, termination: steps, interrupted: false), never one that looks complete without
// its video; --resume then writes the video and the report again without stepping. The encoder is
// a stand-in `ffmpeg` on PATH that records its pid and sleeps, so the kill falls inside it.
TEST(CliResume, KillDuringVideoEncodingIsFinishedByResume) {
  if (!HaveProgram("ffmpeg")) {
    GTEST_SKIP() << "SKIPPED LOUDLY: ffmpeg absent, the resumed video cannot be checked";
  }
  constexpr int kSteps = 30;
  const std::string root = testing::MakeTempDir();
  const std::string full = root + "/full", part = root + "/part", bin = root + "/bin";
  std::vector<std::string> args = TourArgs(full, kSteps);
  args.insert(args.end(), {"--video", "--report"});
  ASSERT_EQ(RunAutotour(JoinQuoted(args)).exit_code, 0);
  fs::create_directories(bin);
  const std::string started = root + "/encoder.pid";
  std::ofstream(bin + "/ffmpeg") << "#!/bin/sh\necho $$ > " << Quote(started)
                                 << "\nexec sleep 60\n";
  fs::permissions(bin + "/ffmpeg", fs::perms::owner_all);
  const std::string path = std::getenv("PATH") != nullptr ? std::getenv("PATH") : "/usr/bin:/bin";
  ::setenv("PATH", (bin + ":" + path).c_str(), 1);
  args = TourArgs(part, kSteps);
  args.insert(args.end(), {"--video", "--report"});
  const pid_t pid = SpawnAutotour(args, root);
  ::setenv("PATH", path.c_str(), 1);
  ASSERT_GT(pid, 0);
  bool encoding = false;
  for (int i = 0; i < 600 && !encoding; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    encoding = !ReadFile(started).empty();
  }
  ASSERT_TRUE(encoding) << "the stand-in encoder never started: " << ReadFile(root + "/err");
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ::kill(std::stoi(ReadFile(started)), SIGKILL);  // the orphaned stand-in
  const nlohmann::json stopped = ReadJson(part + "/summary.json");
  EXPECT_EQ(stopped["finished"], false);
  EXPECT_EQ(stopped["interrupted"], false);
  EXPECT_EQ(stopped["termination"], "steps");
  EXPECT_EQ(stopped["steps"], kSteps);
  EXPECT_FALSE(fs::exists(part + "/report.html"));
  const Result resumed = RunAutotour("explore --resume " + Quote(part));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_THAT(resumed.err, ::testing::HasSubstr("finishing its outputs"));
  ExpectSameTour(full, part);
  const nlohmann::json summary = ReadJson(part + "/summary.json");
  EXPECT_EQ(summary["files"]["video"], "tour.mp4");
  EXPECT_EQ(summary["files"]["video_frames"], kSteps);
  EXPECT_GT(fs::file_size(part + "/tour.mp4"), 1000u);
  EXPECT_THAT(ReadFile(part + "/report.html"), ::testing::HasSubstr("id=\"entropy-plot\""));
  ExpectInputError(RunAutotour("explore --resume " + Quote(part)), part, "nothing to resume");
}

TEST(CliResume, RefusesWhatItCannotContinue) {
  const std::string root = testing::MakeTempDir();
  // Not a tour directory.
  ExpectInputError(RunAutotour("explore --resume " + Quote(root + "/none")), root + "/none",
                   "no such tour directory");
  ExpectInputError(RunAutotour("explore --resume " + Quote(root)), root + "/summary.json");
  // Other options are refused, not ignored.
  ExpectInputError(RunAutotour("explore --resume " + Quote(root) + " --steps 5"), "--steps",
                   "cannot be combined with --resume");
  // A scan that changed since the tour started.
  const std::string scene = root + "/room.ply";
  fs::copy_file(testing::SourcePath("data/sample/room.ply"), scene);
  const std::string out = root + "/tour";
  std::vector<std::string> args = TourArgs(out, 100000);
  args[1] = scene;
  const pid_t pid = SpawnAutotour(args, root);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitForLinesFast(out + "/trajectory.tum", 5));
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  std::ofstream(scene, std::ios::app) << "x";
  ExpectInputError(RunAutotour("explore --resume " + Quote(out)), scene, "not the one");
  // summary.json and state.json of different tours.
  nlohmann::json summary = ReadJson(out + "/summary.json");
  summary["options"]["controller"]["flow"] = 2.0;
  std::ofstream(out + "/summary.json") << summary.dump();
  ExpectInputError(RunAutotour("explore --resume " + Quote(out)), out, "same tour");
}

// A binary PLY of `points` with per-point colours.
std::string WritePly(const std::string& name, const std::vector<std::array<float, 3>>& points,
                     const std::function<std::array<std::uint8_t, 3>(std::size_t)>& colour) {
  char header[512];
  std::snprintf(header, sizeof(header), kPlyHeader, static_cast<int>(points.size()));
  std::string s = header;
  for (std::size_t i = 0; i < points.size(); ++i) {
    s.append(reinterpret_cast<const char*>(points[i].data()), 12);
    const auto c = colour(i);
    s.append(reinterpret_cast<const char*>(c.data()), 3);
  }
  return testing::WriteTempFile(name, s);
}

std::array<std::uint8_t, 3> Grey(std::size_t) { return {90, 90, 90}; }

// Runs a tour of `steps` steps on `scene` from `start` into a fresh directory; expects exit 0, a
// finished summary with a termination reason, and finite numbers in every line file.
struct Tour {
  Result result;
  std::string out;
  nlohmann::json summary;
  std::vector<std::vector<double>> eyes;  // x, y, z of each step (metrics.csv)
};

Tour RunTour(const std::string& scene, const std::string& start, int steps,
             const std::string& extra = "") {
  Tour t;
  t.out = testing::MakeTempDir() + "/tour";
  t.result =
      RunAutotour("explore " + Quote(scene) + " --start " + start + " --steps " +
                  std::to_string(steps) + " --out " + Quote(t.out) + " " +
                  (extra.find("--size") == std::string::npos ? "--size 80x60 " : "") + extra);
  EXPECT_EQ(t.result.exit_code, 0) << t.result.err;
  t.summary = ReadJson(t.out + "/summary.json");
  EXPECT_TRUE(t.summary.is_object());
  if (!t.summary.is_object()) return t;
  EXPECT_EQ(t.summary["finished"], true);
  EXPECT_NE(t.summary["termination"], "running");
  const int done = t.summary["steps"].get<int>();
  EXPECT_EQ(CountLines(t.out + "/trajectory.tum"), done);
  for (const std::string& line : Lines(t.out + "/trajectory.tum")) {
    std::istringstream in(line);
    double v = 0;
    int n = 0;
    while (in >> v) {
      EXPECT_TRUE(std::isfinite(v)) << line;
      ++n;
    }
    EXPECT_EQ(n, 8) << line;
  }
  const tour_csv::Table metrics = tour_csv::Read(t.out + "/metrics.csv");
  for (const auto& row : metrics.rows) {
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i == 1) continue;  // phase
      EXPECT_TRUE(std::isfinite(std::strtod(row[i].c_str(), nullptr))) << row[i];
    }
    t.eyes.push_back({std::strtod(row[7].c_str(), nullptr), std::strtod(row[8].c_str(), nullptr),
                      std::strtod(row[9].c_str(), nullptr)});
  }
  EXPECT_EQ(static_cast<int>(metrics.rows.size()), done);
  return t;
}

TEST(CliDegenerate, StepsZeroWritesEmptyButCompleteOutputs) {
  const Tour t = RunTour(testing::SourcePath("data/sample/room.ply"), "1.0,2.5,1.6,0,0", 0);
  EXPECT_EQ(t.summary["steps"], 0);
  EXPECT_EQ(t.summary["termination"], "steps");
  EXPECT_EQ(CountLines(t.out + "/metrics.csv"), 1);  // the header
  EXPECT_EQ(CountLines(t.out + "/diagnostics.csv"), 1);
  EXPECT_THAT(t.result.err, ::testing::HasSubstr("--steps 0"));
  ExpectInputError(RunAutotour("explore --resume " + Quote(t.out)), t.out, "nothing to resume");
}

TEST(CliDegenerate, ScanOfOnePointEndsAsAnEmptyView) {
  const std::string scene = WritePly("one.ply", {{1, 2, 3}}, Grey);
  const Tour t = RunTour(scene, "1,2,1,0,0", 200);
  EXPECT_THAT(t.summary["termination"].get<std::string>(), ::testing::StartsWith("empty view"));
  EXPECT_LT(t.summary["steps"].get<int>(), 200);
  EXPECT_THAT(t.result.err, ::testing::HasSubstr("the view is (almost) empty"));
}

TEST(CliDegenerate, ScanOfCollinearPoints) {
  std::vector<std::array<float, 3>> line;
  for (int i = 0; i < 2000; ++i) line.push_back({0.005f * i, 0.0f, 0.0f});
  const std::string scene = WritePly("line.ply", line, [](std::size_t i) {
    return std::array<std::uint8_t, 3>{static_cast<std::uint8_t>(i * 7), 40,
                                       static_cast<std::uint8_t>(255 - i)};
  });
  const Tour t = RunTour(scene, "5,0,0,180,0", 100);
  EXPECT_GT(t.summary["steps"].get<int>(), 0);
  // The eye stays within the (flat) box grown by box_margin of its diagonal (10 m).
  for (const auto& e : t.eyes) {
    EXPECT_LE(std::abs(e[1]), 0.05 * 10 + 1e-6);
    EXPECT_LE(std::abs(e[2]), 0.05 * 10 + 1e-6);
  }
}

// A plane x = 3 of one colour: zero image gradient, so no entropy direction; the camera stalls in
// both phases and the tour stops with that reason instead of running on.
std::string UniformWall() {
  std::vector<std::array<float, 3>> wall;
  for (int j = 0; j <= 300; ++j)
    for (int k = 0; k <= 150; ++k) wall.push_back({3.0f, -3.0f + 0.02f * j, 0.02f * k});
  return WritePly("wall.ply", wall, Grey);
}

TEST(CliDegenerate, UniformWallStallsAndStops) {
  const Tour t = RunTour(UniformWall(), "2,0,1.5,0,0", 400);
  // Either stall: the camera stops, or it moves without the (uniform) view ever changing.
  EXPECT_EQ(t.summary["termination"].get<std::string>().rfind("stalled: the ", 0), 0u)
      << t.summary["termination"];
  EXPECT_THAT(t.summary["termination"].get<std::string>(), ::testing::EndsWith("in both phases"));
  EXPECT_LT(t.summary["steps"].get<int>(), 400);
}

TEST(CliDegenerate, ViewOfEmptySpaceTurnsBackToTheScan) {
  // Looking away from the wall: an all-background view.
  const Tour t = RunTour(UniformWall(), "2,0,1.5,180,0", 60);
  EXPECT_THAT(t.result.err, ::testing::HasSubstr("the view is (almost) empty"));
  const tour_csv::Table d = tour_csv::Read(t.out + "/diagnostics.csv");
  ASSERT_FALSE(d.rows.empty());
  const std::size_t coverage = 8;  // diagnostics.csv's coverage column
  ASSERT_EQ(d.columns[coverage], "coverage");
  EXPECT_LT(std::strtod(d.rows.front()[coverage].c_str(), nullptr), 0.01);
  // Back in view. (Not all of the view: on a uniform wall the entropy is highest with the wall's
  // edge in view, about half wall, half background.)
  EXPECT_GT(std::strtod(d.rows.back()[coverage].c_str(), nullptr), 0.25);
}

TEST(CliDegenerate, StartOutsideTheScanIsKeptWithAWarning) {
  const Tour t = RunTour(UniformWall(), "100,100,100,0,0", 30);
  EXPECT_THAT(t.result.err, ::testing::HasSubstr("outside the scan's bounding box"));
  ASSERT_GE(t.eyes.size(), 2u);
  // The eye is not pulled into the box by a jump, and never goes farther out than it started
  // (each coordinate stays at or below the start's 100, above the box's 3 m + 5 % margin).
  for (std::size_t i = 1; i < t.eyes.size(); ++i) {
    for (int a = 0; a < 3; ++a) EXPECT_LE(t.eyes[i][a], 100.0 + 1e-9) << "step " << i;
    const double jump = std::hypot(t.eyes[i][0] - t.eyes[i - 1][0], t.eyes[i][1] - t.eyes[i - 1][1],
                                   t.eyes[i][2] - t.eyes[i - 1][2]);
    EXPECT_LT(jump, 5.0) << "step " << i;
  }
}

TEST(CliDegenerate, StartInsideDenseGeometry) {
  // 10^5 points in a ball of radius 0.5 around the eye (all within the 1 m obstacle radius).
  std::mt19937 rng(testing::kTestSeed);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::vector<std::array<float, 3>> ball;
  while (ball.size() < 100000) {
    const std::array<float, 3> p = {u(rng), u(rng), u(rng)};
    if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 0.25f) ball.push_back({p[0], p[1], 1.0f + p[2]});
  }
  const std::string scene = WritePly("ball.ply", ball, [](std::size_t i) {
    return std::array<std::uint8_t, 3>{static_cast<std::uint8_t>(i * 13),
                                       static_cast<std::uint8_t>(i * 29),
                                       static_cast<std::uint8_t>(i * 71)};
  });
  const Tour t = RunTour(scene, "0,0,1,0,0", 40);
  EXPECT_EQ(t.summary["steps"], 40);
  EXPECT_THAT(t.result.err, ::testing::HasSubstr("inside the safety distance"));
  const tour_csv::Table m = tour_csv::Read(t.out + "/metrics.csv");
  EXPECT_EQ(m.rows.front()[4], "100000");  // obstacles
}

// Determinism: the same scan, options and seed give byte-identical trajectories with 1 and 2
// threads (the renderer's threads write disjoint rows; nothing else depends on them).
TEST(CliDeterminism, OneAndTwoThreadsGiveTheSameTrajectory) {
  const std::string room = testing::SourcePath("data/sample/room.ply");
  const Tour one = RunTour(room, "1.0,2.5,1.6,0,0", 120, "--threads 1 --size 160x120");
  const Tour two = RunTour(room, "1.0,2.5,1.6,0,0", 120, "--threads 2 --size 160x120");
  ASSERT_EQ(one.summary["steps"], 120);
  for (const char* f : {"trajectory.tum", "metrics.csv", "diagnostics.csv"}) {
    const std::vector<std::string> a = Lines(one.out + "/" + f), b = Lines(two.out + "/" + f);
    ASSERT_EQ(a.size(), b.size()) << f;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i], b[i]) << f << " line " << i + 1 << " differs between 1 and 2 threads";
    }
  }
}

// A COPC file decoded on demand within a bound its frames fill (from this start 6 MiB already
// refuses 3 nodes of the first view, CopcNodeCache.RendersObstaclesAndToursOnDemand; their parents
// are drawn): the decode is synchronous, so 1 and 2 threads still give the same tour.
TEST(CliDeterminism, CopcOnDemandOneAndTwoThreadsGiveTheSameTrajectory) {
  AT_SHARED_DATA_OR_SKIP(scene, "peer_pdal/copc/lone-star.copc.laz");
  const std::string start = "515376.705244,4918357.428823,2326.371292,15.0713,-10";
  const std::string flags = "--size 160x120 --no-video --no-report --copc-cache-mb 4";
  const Tour one = RunTour(scene, start, 30, "--threads 1 " + flags);
  const Tour two = RunTour(scene, start, 30, "--threads 2 " + flags);
  ASSERT_EQ(one.summary["steps"], 30);
  EXPECT_NE(one.summary["scene"]["lod"]["cache_status"].get<std::string>().find("on demand"),
            std::string::npos);
  const std::vector<std::string> a = Lines(one.out + "/trajectory.tum"),
                                 b = Lines(two.out + "/trajectory.tum");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i], b[i]) << "line " << i + 1 << " differs between 1 and 2 threads";
  }
}

// A scan that does not fit in memory is refused with its size before the point array is
// allocated (never the out-of-memory killer): a sparse 10 M-point PLY (143 MiB, no disk used)
// under an address-space limit of 300 MiB, where the points need 191 MiB after the mapping.
TEST(CliMemory, ScanLargerThanTheMemoryLeftIsAClearError) {
  if (testing::kUnderAddressSanitizer) {
    GTEST_SKIP() << "SKIPPED LOUDLY: AddressSanitizer reserves terabytes of virtual memory, so "
                    "ulimit -v cannot model a small machine under it";
  }
  constexpr int kPoints = 10000000;
  char header[512];
  std::snprintf(header, sizeof(header), kPlyHeader, kPoints);
  const std::string scan = testing::WriteTempFile("big.ply", header);
  fs::resize_file(scan, std::strlen(header) + std::uintmax_t{15} * kPoints);
  const std::string dir = testing::MakeTempDir();
  const std::string out = dir + "/tour";
  for (const std::string& command :
       {"info --no-suggest " + Quote(scan),
        "explore " + Quote(scan) + " --start 0,0,1,0,0 --steps 3 --out " + Quote(out)}) {
    ExpectInputError(RunAutotour(command, "ulimit -v 307200 && "), scan,
                     "points needs 191 MiB of memory, only");
  }
  EXPECT_FALSE(fs::exists(out));  // refused before the output directory was made
  fs::remove(scan);
}

// Out of core: the LOD build keeps the point array in file-backed memory beside the cache
// (core/file_arena.h), which `ulimit -d` (private writable memory) does not count. A PLY of 10 M
// distinct points (143 MiB; its point array 153 MiB, with the intensities' reserve 191 MiB) opens
// through the LOD under a 128 MiB data limit, while --no-lod, which needs the array on the heap,
// is refused under the same limit with the one-line memory error.
TEST(CliMemory, LodBuildsAScanLargerThanTheDataLimit) {
  if (testing::kUnderAddressSanitizer) {
    GTEST_SKIP() << "SKIPPED LOUDLY: AddressSanitizer reserves terabytes of private memory, so "
                    "ulimit -d cannot model a small machine under it";
  }
  constexpr int kPoints = 10000000, kWidth = 4000;  // a 4000 x 2500 jittered grid on a wavy surface
  const std::string dir = testing::MakeTempDir();
  const std::string scan = dir + "/big.ply";
  {
    char header[512];
    std::snprintf(header, sizeof(header), kPlyHeader, kPoints);
    std::ofstream out(scan, std::ios::binary);
    out << header;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
    std::vector<char> chunk;
    chunk.reserve(15 * kWidth);
    for (int j = 0; j < kPoints / kWidth; ++j) {
      chunk.clear();
      for (int i = 0; i < kWidth; ++i) {
        const float p[3] = {(i + jitter(rng)) * 0.01f, (j + jitter(rng)) * 0.01f,
                            0.1f * std::sin(0.01f * i) * std::cos(0.013f * j)};
        const char* b = reinterpret_cast<const char*>(p);
        chunk.insert(chunk.end(), b, b + 12);
        const char rgb[3] = {static_cast<char>(i), static_cast<char>(j), 64};
        chunk.insert(chunk.end(), rgb, rgb + 3);
      }
      out.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    }
    ASSERT_TRUE(out.good());
  }
  auto run = [](const std::string& args) { return RunAutotour(args, "ulimit -d 131072 && "); };
  const Result lod =
      run("info --no-suggest --json " + Quote(scan) + " --cache " + Quote(dir + "/cache"));
  ASSERT_EQ(lod.exit_code, 0) << lod.err;
  const auto j = nlohmann::json::parse(lod.out);
  EXPECT_EQ(j["points"], kPoints);
  ASSERT_TRUE(j["lod"].is_object());
  EXPECT_EQ(j["lod"]["cache_status"].get<std::string>().rfind("built", 0), 0u) << j["lod"];
  EXPECT_GT(j["lod"]["cache_bytes"].get<double>(), 16.0 * kPoints);
  EXPECT_NEAR(j["spacing"].get<double>(), 0.01, 0.004);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir + "/cache"), fs::directory_iterator()), 1)
      << "the cache only (the points' temporary files have no name)";
  const Result heap = run("info --no-suggest --no-lod " + Quote(scan));
  ExpectInputError(heap, scan, "points needs 191 MiB of memory, only");
  EXPECT_THAT(heap.err, ::testing::HasSubstr("ulimit -d"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace autotour

namespace autotour {
namespace {

// The poses of a COLMAP images.txt by image name: (qw qx qy qz, tx ty tz).
std::map<std::string, std::array<double, 7>> ColmapImages(const std::string& path) {
  std::map<std::string, std::array<double, 7>> images;
  std::istringstream in(ReadFile(path));
  bool points_line = false;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] == '#') continue;
    if (points_line) {
      points_line = false;
      continue;
    }
    std::istringstream ss(line);
    int id = 0, camera = 0;
    std::array<double, 7> p{};
    std::string name;
    if (!(ss >> id)) continue;
    for (double& v : p) ss >> v;
    ss >> camera >> name;
    images[name] = p;
    points_line = true;
  }
  return images;
}

// Issue 17: the exports read back by the real tools (COLMAP 3.8 and Open3D from Debian, installed
// by scripts/install_deps.sh; skipped loudly where absent): COLMAP's model_analyzer reads the model
// with as many registered images as steps, model_converter to binary and back keeps every pose
// within 1e-6; Open3D reads the trajectory with our extrinsics and intrinsics.
TEST(Cli, ExportsReadByColmapAndOpen3d) {
  const std::string dir = testing::MakeTempDir();
  const std::string tour = dir + "/tour";
  ASSERT_EQ(
      RunAutotour("explore " + Room() + " --start 1.0,2.5,1.6,0,0 --steps 10 --out " + Quote(tour))
          .exit_code,
      0);
  const std::string model = dir + "/colmap";
  const Result e =
      RunAutotour("export " + Quote(tour) + " --format colmap --size 640x480 -o " + Quote(model));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(CountFiles(model + "/images", ".png"), 10);
  const Result o =
      RunAutotour("export " + Quote(tour) + " --format open3d -o " + Quote(dir + "/traj.json"));
  ASSERT_EQ(o.exit_code, 0) << o.err;
  // Bad input: one line, exit 2.
  ExpectInputError(RunAutotour("export " + Quote(dir) + " --format tum -o " + Quote(dir + "/x")),
                   dir, "not a tour directory");

  if (!HaveProgram("colmap")) {
    std::printf("SKIPPED LOUDLY: colmap is not installed (scripts/install_deps.sh installs it)\n");
  } else {
    const std::string log = dir + "/colmap.log";
    ASSERT_EQ(testing::RunShell("colmap model_analyzer --path " + Quote(model + "/sparse/0") +
                                " >" + Quote(log) + " 2>&1"),
              0)
        << ReadFile(log);
    EXPECT_THAT(ReadFile(log), ::testing::HasSubstr("Registered images: 10"));
    ASSERT_EQ(
        testing::RunShell("mkdir -p " + Quote(dir + "/bin") + " " + Quote(dir + "/txt") +
                          " && colmap model_converter --input_path " + Quote(model + "/sparse/0") +
                          " --output_path " + Quote(dir + "/bin") + " --output_type BIN >>" +
                          Quote(log) + " 2>&1 && colmap model_converter --input_path " +
                          Quote(dir + "/bin") + " --output_path " + Quote(dir + "/txt") +
                          " --output_type TXT >>" + Quote(log) + " 2>&1"),
        0)
        << ReadFile(log);
    const auto ours = ColmapImages(model + "/sparse/0/images.txt");
    const auto back = ColmapImages(dir + "/txt/images.txt");
    ASSERT_EQ(ours.size(), 10u);
    ASSERT_EQ(back.size(), 10u);
    for (const auto& [name, p] : ours) {
      ASSERT_TRUE(back.count(name)) << name;
      for (int i = 0; i < 7; ++i) EXPECT_NEAR(back.at(name)[i], p[i], 1e-6) << name << " " << i;
    }
  }

  const std::string py = "/usr/bin/python3 -c 'import open3d' >/dev/null 2>&1";
  if (testing::RunShell(py) != 0) {
    std::printf("SKIPPED LOUDLY: Open3D's Python bindings are not installed (python3-open3d)\n");
  } else {
    const std::string script = testing::WriteTempFile(
        "read.py",
        "import json, sys\n"
        "import numpy as np\n"
        "import open3d as o3d\n"
        "t = o3d.io.read_pinhole_camera_trajectory(sys.argv[1])\n"
        "ours = json.load(open(sys.argv[1]))['parameters']\n"
        "assert len(t.parameters) == len(ours) == 10, len(t.parameters)\n"
        "for p, q in zip(t.parameters, ours):\n"
        "    e = np.array(q['extrinsic']).reshape(4, 4).T\n"
        "    assert np.abs(p.extrinsic - e).max() < 1e-12, (p.extrinsic, e)\n"
        "    k = np.array(q['intrinsic']['intrinsic_matrix']).reshape(3, 3).T\n"
        "    assert np.abs(p.intrinsic.intrinsic_matrix - k).max() < 1e-12\n"
        "    assert p.intrinsic.width == 320 and p.intrinsic.height == 240\n"
        "    assert abs(p.extrinsic[0, 2]) < 1e-9  # the camera's x axis horizontal (+Z up)\n"
        "print('open3d ok', len(t.parameters))\n");
    const std::string log = dir + "/open3d.log";
    EXPECT_EQ(testing::RunShell("/usr/bin/python3 " + Quote(script) + " " +
                                Quote(dir + "/traj.json") + " >" + Quote(log) + " 2>&1"),
              0)
        << ReadFile(log);
    EXPECT_THAT(ReadFile(log), ::testing::HasSubstr("open3d ok 10"));
  }
}

}  // namespace
}  // namespace autotour

namespace autotour {
namespace {

// `explore --export F` exports the tour once it has ended, into its directory, as `export` does.
TEST(Cli, ExploreExportsTheTourWhenItEnds) {
  const std::string tour = testing::MakeTempDir() + "/tour";
  const Result r =
      RunAutotour("explore " + Room() + " --start 1.0,2.5,1.6,0,0 --steps 6 --out " + Quote(tour) +
                  " --export colmap --export open3d --export csv " + "--export-size 160x120");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountFiles(tour + "/colmap/images", ".png"), 6);
  EXPECT_THAT(ReadFile(tour + "/colmap/sparse/0/cameras.txt"),
              ::testing::HasSubstr("\n1 PINHOLE 160 120 "));
  EXPECT_EQ(nlohmann::json::parse(ReadFile(tour + "/open3d.json"))["parameters"].size(), 6u);
  const std::string csv = ReadFile(tour + "/trajectory.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7);
  ExpectInputError(RunAutotour("explore " + Room() + " --start 1.0,2.5,1.6,0,0 --steps 2 --out " +
                               Quote(tour + "2") + " --export colmap --export-size 0x5"),
                   "--export-size");
}

// Issue 17: the Blender script run by Blender 3.4 (Debian's, installed by install_deps; skipped
// loudly where absent) builds a camera whose world matrix at frames 1, N/2 and N is our pose
// (trajectory.tum, read in Blender's own Python with mathutils, camera axes turned to OpenGL's,
// minus the recorded origin) within 1e-5, with the focal length fx * 36 mm / W and the tour's fps.
TEST(Cli, ExportBlenderScriptBuildsTheCamera) {
  const std::string dir = testing::MakeTempDir();
  const std::string tour = dir + "/tour";
  ASSERT_EQ(RunAutotour("explore " + Room() + " --start 1.0,2.5,1.6,30,-10 --steps 10 --out " +
                        Quote(tour))
                .exit_code,
            0);
  const std::string script = dir + "/tour.py";
  const Result e =
      RunAutotour("export " + Quote(tour) + " --format blender --points 500 -o " + Quote(script));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  ExpectInputError(
      RunAutotour("export " + Quote(tour) + " --format blender -o " + Quote(dir + "/tour.txt")),
      dir + "/tour.txt", ".py");
  if (!HaveProgram("blender")) {
    std::printf("SKIPPED LOUDLY: blender is not installed (scripts/install_deps.sh installs it)\n");
    return;
  }
  const std::string check = testing::WriteTempFile(
      "check.py",
      "import sys\n"
      "import bpy\n"
      "from mathutils import Matrix, Quaternion, Vector\n"
      "tum = [list(map(float, l.split())) for l in open(sys.argv[sys.argv.index('--') + 1])]\n"
      "scene = bpy.context.scene\n"
      "cam = bpy.data.objects['autotour']\n"
      "origin = Vector(scene['autotour_origin'])\n"
      "n = len(tum)\n"
      "assert scene.frame_end == n, scene.frame_end\n"
      "worst = 0.0\n"
      "for f in (1, n // 2, n):\n"
      "    t, x, y, z, qx, qy, qz, qw = tum[f - 1]\n"
      "    m = Quaternion((qw, qx, qy, qz)).to_matrix().to_4x4()\n"
      "    m.translation = Vector((x, y, z)) - origin\n"
      "    m = m @ Matrix.Diagonal((1.0, -1.0, -1.0, 1.0))\n"
      "    scene.frame_set(f)\n"
      "    worst = max(worst, max(abs(a - b) for ra, rb in zip(m, cam.matrix_world)\n"
      "                           for a, b in zip(ra, rb)))\n"
      "print('blender worst', worst)\n"
      "print('blender lens', cam.data.lens, cam.data.sensor_width, scene.render.fps,\n"
      "      scene.render.resolution_x, len(bpy.data.objects['autotour scan'].data.vertices))\n"
      "assert worst < 1e-5, worst\n"
      "print('blender ok')\n");
  const std::string log = dir + "/blender.log";
  EXPECT_EQ(testing::RunShell("blender -b --factory-startup --python " + Quote(script) +
                              " --python " + Quote(check) + " -- " +
                              Quote(tour + "/trajectory.tum") + " >" + Quote(log) + " 2>&1"),
            0)
      << ReadFile(log);
  const std::string out = ReadFile(log);
  EXPECT_THAT(out, ::testing::HasSubstr("blender ok")) << out;
  // fx = 160 / tan(30 deg) = 277.128 px at 320 px wide: 31.177 mm on a 36 mm sensor.
  EXPECT_THAT(out, ::testing::HasSubstr("blender lens 31.17691")) << out;
  EXPECT_THAT(out, ::testing::HasSubstr(" 36.0 25 320 ")) << out;
}

}  // namespace
}  // namespace autotour
