// End-to-end tests of the `autotour` binary: exit codes and the one-line error contract
// ("autotour: error: <what> (<file>)", exit 2) for every kind of bad input, and the JSON of info.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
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

// The LOD cache: built on the first run into --cache DIR, loaded on the second, rebuilt when
// corrupt; --no-lod reads every point and writes no cache; render draws from it.
TEST(Cli, LodCacheIsBuiltLoadedAndRebuilt) {
  const std::string dir = testing::MakeTempDir();
  const std::string scene = Quote(testing::SourcePath("data/sample/room.ply"));
  const std::string cache = " --cache " + Quote(dir + "/cache");
  Result r = RunAutotour("info --json " + scene + cache);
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
  r = RunAutotour("info --json " + scene + cache);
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
  r = RunAutotour("info --json " + scene + cache);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_NE(j["lod"]["cache_status"].get<std::string>().find("corrupt"), std::string::npos) << j["lod"];
  r = RunAutotour("info --json --no-lod " + scene);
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

// ---- explore -------------------------------------------------------------------------------

const std::string kRoomStart = "--start 1.0,2.5,1.6,0,0";

std::string Room() { return Quote(testing::SourcePath("data/sample/room.ply")); }

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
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
  return nlohmann::json::parse(ReadAll(path), nullptr, /*allow_exceptions=*/false);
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
      ReadAll(out + "/metrics.csv"),
      ::testing::StartsWith("step,phase,entropy,obstacle_cost,obstacles,flow_mean,step_length,"
                            "x,y,z,pan_deg,tilt_deg\n"));
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["steps"], kSteps);
  EXPECT_EQ(summary["interrupted"], false);
  EXPECT_EQ(summary["finished"], true);
  EXPECT_GT(summary["steps_per_second"].get<double>(), 0.0);
  EXPECT_EQ(summary["scene"]["points"], 284665);
  EXPECT_EQ(summary["options"]["steps"], kSteps);
  EXPECT_EQ(summary["options"]["camera"]["width"], 160);
  EXPECT_THAT(ReadAll(out + "/report.html"), ::testing::HasSubstr("id=\"entropy-plot\""));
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
  EXPECT_EQ(ReadAll(out + "/summary.json"), "{\"mine\": true}\n");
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
  ExpectInputError(RunAutotour(base), "--start", "missing");
  ExpectInputError(RunAutotour(base + " " + kRoomStart + " --flow -1"), "--flow");
  ExpectInputError(RunAutotour("explore " + Room() + " " + kRoomStart + " --out " + Quote(out)),
                   "--steps");
  ExpectInputError(RunAutotour("explore " + Room() + " " + kRoomStart + " --steps 2"), "--out");
  const std::string config = testing::WriteTempFile("c.json", R"({"controller": {"flw": 2}})");
  ExpectInputError(RunAutotour(base + " " + kRoomStart + " --config " + Quote(config)), config,
                   "unknown option 'controller.flw'");
  ExpectInputError(
      RunAutotour("explore /nonexistent.ply " + kRoomStart + " --steps 2 --out " + Quote(out)),
      "/nonexistent.ply");
  EXPECT_FALSE(std::filesystem::exists(out));  // no run started: nothing created
  EXPECT_EQ(RunAutotour(base + " " + kRoomStart + " --mode sideways").exit_code, 2);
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
  ASSERT_TRUE(WaitForLines(out + "/trajectory.tum", 5)) << ReadAll(logs + "/err");
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130) << ReadAll(logs + "/err");  // 128 + SIGINT: documented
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
  ASSERT_TRUE(WaitForLines(out + "/trajectory.tum", 30)) << ReadAll(logs + "/err");
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const nlohmann::json summary = ReadJson(out + "/summary.json");
  ASSERT_TRUE(summary.is_object());
  EXPECT_EQ(summary["termination"], "running");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["finished"], false);
  // Whole lines only; the files may differ by the one step being written at the kill.
  const std::string tum = ReadAll(out + "/trajectory.tum");
  const std::string metrics = ReadAll(out + "/metrics.csv");
  ASSERT_FALSE(tum.empty());
  EXPECT_EQ(tum.back(), '\n');
  EXPECT_EQ(metrics.back(), '\n');
  EXPECT_LE(std::abs(CountLines(out + "/trajectory.tum") - (CountLines(out + "/metrics.csv") - 1)),
            1);
  EXPECT_LE(summary["steps"].get<int>(), CountLines(out + "/trajectory.tum"));
}

}  // namespace
}  // namespace autotour
