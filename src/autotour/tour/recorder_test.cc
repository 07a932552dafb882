#include "autotour/tour/recorder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "autotour/core/error.h"
#include "autotour/io/image_io.h"
#include "autotour/tour/metrics.h"
#include "autotour/tour/tour_test_utils.h"
#include "autotour/tour/trajectory.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

namespace fs = std::filesystem;
using autotour::testing::EigenNear;
using testing::SyntheticFrame;
using testing::SyntheticRecord;

// Precision of the printed files (trajectory.h, metrics.h).
constexpr double kPrinted = 1e-5;

using autotour::testing::CountLines;

RunInfo Info(int planned, const CameraFrame& frame = {}) {
  RunInfo info;
  info.planned_steps = planned;
  info.options = {{"steps", planned}};
  info.scene = {{"path", "synthetic"}, {"points", 0}};
  info.load_seconds = 0.25;
  info.frame = frame;
  return info;
}

// Records steps [0, n) into `recorder`.
void RecordSteps(TourRecorder* recorder, int n, const CameraFrame& frame = {}) {
  for (int k = 0; k < n; ++k) recorder->Record(SyntheticRecord(k, frame), SyntheticFrame(k));
}

control::ExplorerSummary Done(int steps, bool interrupted = false) {
  control::ExplorerSummary s;
  s.steps = steps;
  s.termination = interrupted ? control::Termination::kInterrupted : control::Termination::kSteps;
  s.interrupted = interrupted;
  s.phase_switches = 3;
  s.control_seconds = 2.0;
  return s;
}

TEST(Recorder, FilesAgreeWithEachOtherAndWithTheRecords) {
  const CameraFrame frame = CameraFrame::FromUp({0, -1, 0});  // a Y-down scan
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  constexpr int kSteps = 30;
  RecordingOptions options;
  options.frames = true;
  options.fps = 10.0;
  {
    TourRecorder recorder(dir, false, options, Info(kSteps, frame));
    RecordSteps(&recorder, kSteps, frame);
    recorder.Finish(Done(kSteps));
  }
  // Same number of steps everywhere.
  const std::vector<TumPose> poses = ReadTum(dir + "/trajectory.tum");
  const CsvTable metrics = ReadCsv(dir + "/metrics.csv");
  const CsvTable diagnostics = ReadCsv(dir + "/diagnostics.csv");
  ASSERT_EQ(poses.size(), kSteps);
  EXPECT_EQ(CountLines(dir + "/trajectory.tum"), kSteps);
  ASSERT_EQ(metrics.rows.size(), kSteps);
  EXPECT_EQ(diagnostics.rows.size(), kSteps);
  int frames = 0;
  for (const auto& e : fs::directory_iterator(dir + "/frames"))
    frames += e.path().extension() == ".png";
  EXPECT_EQ(frames, kSteps);
  const nlohmann::json summary = ReadSummary(dir + "/summary.json");
  EXPECT_EQ(summary["steps"], kSteps);
  EXPECT_EQ(summary["termination"], "steps");
  EXPECT_EQ(summary["interrupted"], false);
  EXPECT_EQ(summary["finished"], true);
  EXPECT_EQ(summary["phase_switches"], 3);
  EXPECT_DOUBLE_EQ(summary["steps_per_second"].get<double>(), kSteps / 2.0);
  EXPECT_DOUBLE_EQ(summary["load_seconds"].get<double>(), 0.25);
  EXPECT_EQ(summary["files"]["frames_written"], kSteps);

  // The exact header of the contract.
  std::ifstream in(dir + "/metrics.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header + "\n", std::string(kMetricsHeader));

  for (int k = 0; k < kSteps; ++k) {
    const control::StepRecord r = SyntheticRecord(k, frame);
    const TumPose& p = poses[k];
    EXPECT_NEAR(p.t, k / 10.0, 1e-9);
    // The TUM pose is the record's pose: camera centre = eye, rotation = world_from_cam.
    EXPECT_THAT(p.position, EigenNear(r.pose.eye, kPrinted));
    const Rigid3 cam_from_world = CamFromWorldFromTumPose(p);
    EXPECT_THAT(cam_from_world.rotation, EigenNear(r.cam_from_world.rotation, kPrinted));
    // No roll: the camera's x axis is horizontal (orthogonal to up).
    EXPECT_NEAR(p.world_from_cam.toRotationMatrix().col(0).dot(frame.up), 0.0, kPrinted);
    // metrics.csv says the same.
    const auto& row = metrics.rows[k];
    EXPECT_EQ(row[metrics.Column("step")], std::to_string(k));
    EXPECT_EQ(row[metrics.Column("phase")], control::ToString(r.phase));
    EXPECT_NEAR(std::stod(row[metrics.Column("entropy")]), r.entropy, kPrinted);
    EXPECT_EQ(std::stoll(row[metrics.Column("obstacles")]), r.obstacles);
    EXPECT_NEAR(std::stod(row[metrics.Column("x")]), p.position.x(), kPrinted);
    EXPECT_NEAR(std::stod(row[metrics.Column("y")]), p.position.y(), kPrinted);
    EXPECT_NEAR(std::stod(row[metrics.Column("z")]), p.position.z(), kPrinted);
    EXPECT_NEAR(std::stod(row[metrics.Column("pan_deg")]), RadToDeg(r.pose.pan), 1e-4);
    EXPECT_NEAR(std::stod(row[metrics.Column("tilt_deg")]), RadToDeg(r.pose.tilt), 1e-4);
    EXPECT_EQ(diagnostics.rows[k][diagnostics.Column("damped")], r.diagnostics.damped ? "1" : "0");
  }
  // Frames are the frames given.
  const io::PngImage png = io::ReadPng(dir + "/frames/000007.png");
  const render::Frame expected = SyntheticFrame(7);
  ASSERT_EQ(png.width, expected.width);
  EXPECT_EQ(png.pixels, expected.rgb);
}

TEST(Recorder, SummaryIsValidWhileRunning) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.summary_every = 5;
  TourRecorder recorder(dir, false, options, Info(100));
  nlohmann::json summary = ReadSummary(dir + "/summary.json");
  EXPECT_EQ(summary["steps"], 0);
  EXPECT_EQ(summary["termination"], "running");
  EXPECT_EQ(summary["interrupted"], true);
  RecordSteps(&recorder, 12);
  summary = ReadSummary(dir + "/summary.json");
  EXPECT_EQ(summary["steps"], 10);  // rewritten every 5 steps
  EXPECT_EQ(summary["termination"], "running");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["finished"], false);
  EXPECT_EQ(CountLines(dir + "/trajectory.tum"), 12);  // line files are always up to date
  EXPECT_EQ(CountLines(dir + "/metrics.csv"), 13);
}

TEST(Recorder, DestroyedMidRunLeavesAValidSummaryThatSaysSo) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.summary_every = 1000;
  {
    TourRecorder recorder(dir, false, options, Info(100));
    RecordSteps(&recorder, 7);
  }  // no Finish: an exception unwound the run
  const nlohmann::json summary = ReadSummary(dir + "/summary.json");
  EXPECT_EQ(summary["steps"], 7);
  EXPECT_EQ(summary["termination"], "aborted");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["finished"], false);
  EXPECT_EQ(ReadTum(dir + "/trajectory.tum").size(), 7u);
  EXPECT_EQ(ReadCsv(dir + "/metrics.csv").rows.size(), 7u);
  EXPECT_FALSE(fs::exists(dir + "/summary.json.tmp"));
}

TEST(Recorder, InterruptedTourIsRecordedAsSuch) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  TourRecorder recorder(dir, false, {}, Info(100));
  RecordSteps(&recorder, 9);
  recorder.Finish(Done(9, /*interrupted=*/true));
  const nlohmann::json summary = ReadSummary(dir + "/summary.json");
  EXPECT_EQ(summary["steps"], 9);
  EXPECT_EQ(summary["termination"], "interrupted");
  EXPECT_EQ(summary["interrupted"], true);
  EXPECT_EQ(summary["finished"], true);
}

TEST(Recorder, StatisticsSummariseTheSteps) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  TourRecorder recorder(dir, false, {}, Info(20));
  RecordSteps(&recorder, 20);
  recorder.Finish(Done(20));
  const nlohmann::json s = ReadSummary(dir + "/summary.json")["statistics"];
  EXPECT_NEAR(s["distance"].get<double>(), 20 * 0.3, 1e-9);
  EXPECT_EQ(s["max_phase_steps"].get<int>() + s["min_phase_steps"].get<int>(), 20);
  EXPECT_EQ(s["min_phase_steps"], 8);  // steps 8..15
  EXPECT_EQ(s["damped_steps"], 5);     // k % 4 == 0
  EXPECT_NEAR(s["entropy"]["first"].get<double>(), SyntheticRecord(0).entropy, 1e-12);
}

TEST(Recorder, RefusesAnExistingNonEmptyDirectory) {
  const std::string dir = autotour::testing::MakeTempDir();
  std::ofstream(dir + "/trajectory.tum") << "someone else's tour\n";
  EXPECT_THROW(TourRecorder(dir, false, {}, Info(10)), InputError);
  std::ifstream in(dir + "/trajectory.tum");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "someone else's tour");
  EXPECT_FALSE(fs::exists(dir + "/summary.json"));
}

TEST(Recorder, ForceReplacesOnlyTheTourFiles) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.frames = true;
  {
    TourRecorder first(dir, false, options, Info(10));
    RecordSteps(&first, 10);
    first.Finish(Done(10));
  }
  std::ofstream(dir + "/notes.txt") << "keep me\n";
  {
    TourRecorder second(dir, true, options, Info(3));
    RecordSteps(&second, 3);
    second.Finish(Done(3));
  }
  EXPECT_TRUE(fs::exists(dir + "/notes.txt"));
  EXPECT_EQ(ReadTum(dir + "/trajectory.tum").size(), 3u);
  EXPECT_FALSE(fs::exists(dir + "/frames/000009.png"));  // the old tour's frames are gone
  EXPECT_TRUE(fs::exists(dir + "/frames/000002.png"));
  EXPECT_EQ(ReadSummary(dir + "/summary.json")["steps"], 3);
}

TEST(Recorder, RejectsBadOptions) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.fps = 0.0;
  EXPECT_THROW(TourRecorder(dir, false, options, Info(10)), InputError);
  EXPECT_FALSE(fs::exists(dir));  // nothing was created
}

TEST(Recorder, WritesAReportWithThePlotsAndFrames) {
  const std::string dir = autotour::testing::MakeTempDir() + "/tour";
  RecordingOptions options;
  options.report = true;
  options.thumbnails = 4;
  TourRecorder recorder(dir, false, options, Info(40));
  RecordSteps(&recorder, 25);  // interrupted before the planned 40: the last frame is shown too
  recorder.Finish(Done(25, /*interrupted=*/true));
  std::ifstream in(dir + "/report.html");
  const std::string html{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  for (const char* id : {"entropy-plot", "flow-plot", "obstacles-plot", "obstacle-cost-plot",
                         "topdown", "frames", "summary"}) {
    EXPECT_THAT(html, ::testing::HasSubstr(std::string("id=\"") + id + "\"")) << id;
  }
  // Thumbnails at planned steps 0, 13 (26 and 39 never came) and the last step, 24.
  EXPECT_THAT(html, ::testing::HasSubstr("alt=\"step 0\""));
  EXPECT_THAT(html, ::testing::HasSubstr("alt=\"step 13\""));
  EXPECT_THAT(html, ::testing::HasSubstr("alt=\"step 24\""));
  EXPECT_THAT(html, ::testing::Not(::testing::HasSubstr("alt=\"step 26\"")));
  EXPECT_THAT(html, ::testing::HasSubstr("interrupted"));
  EXPECT_EQ(ReadSummary(dir + "/summary.json")["files"]["report"], "report.html");
}

}  // namespace
}  // namespace autotour::tour
