#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "autotour/core/error.h"
#include "autotour/io/ply_writer.h"
#include "autotour/pipeline/run_tour.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::pipeline {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A small room written as PLY once for the whole suite, its LOD cache beside it in a temp dir.
const std::string& RoomFile() {
  static const std::string path = [] {
    synth::RoomOptions o;
    o.length = 5.0;
    o.width = 4.0;
    o.spacing = 0.04;
    const std::string dir = testing::MakeTempDir();
    const std::string p = dir + "/room.ply";
    io::WritePly(synth::MakeRoom(o), p);
    return p;
  }();
  return path;
}

ScanSource RoomSource() {
  ScanSource s;
  s.path = RoomFile();
  return s;
}

TourRequest SmallTour(const std::string& out, int steps) {
  TourRequest r;
  r.scan.path = RoomFile();
  r.start = Pose5{Eigen::Vector3d(2.5, 2.0, 1.4), 0.3, -0.1};
  r.config.explorer.steps = steps;
  r.config.recording.report = false;
  r.config.recording.video = false;
  r.out = out;
  return r;
}

TEST(OpenScan, LodAndEveryPointDescribeTheSameScan) {
  ScanSource lod;
  lod.path = RoomFile();
  ScanSource all = lod;
  all.no_lod = true;
  const OpenedScan a = OpenScan(lod), b = OpenScan(all);
  ASSERT_TRUE(a.octree.has_value());
  ASSERT_TRUE(b.cloud.has_value());
  EXPECT_EQ(a.size(), b.size());
  const nlohmann::json ja = ScanJson(a), jb = ScanJson(b);
  for (const char* key : {"points", "format", "bbox_min", "bbox_max", "spacing", "color_source"}) {
    EXPECT_EQ(ja[key], jb[key]) << key;
  }
  EXPECT_TRUE(ja["lod"].is_object());
  EXPECT_TRUE(jb["lod"].is_null());
  // The cache written by the first open is loaded by the next, with the same description.
  const OpenedScan c = OpenScan(lod);
  EXPECT_EQ(c.cache_status, "loaded");
  EXPECT_EQ(ScanJson(c)["color_source"], ja["color_source"]);
  EXPECT_EQ(ScanJson(c)["spacing"], ja["spacing"]);
}

TEST(OpenCloud, PointsInMemoryAreIndexedLikeAFile) {
  ScanSource source;
  source.path = RoomFile();
  source.no_lod = true;
  OpenedScan file = OpenScan(source);
  io::ScanInfo info;
  info.path = "<memory>";
  info.points = file.cloud->size();
  const OpenedScan memory = OpenCloud(*file.cloud, info, /*no_lod=*/false);
  ASSERT_TRUE(memory.octree.has_value());
  EXPECT_EQ(memory.size(), file.size());
  EXPECT_DOUBLE_EQ(memory.spacing.median, file.spacing.median);
  EXPECT_THROW(OpenCloud(PointCloud{}, info, false), InputError);
}

TEST(Probe, SeesWhatTheExplorerRenders) {
  LoadedScene scene = LoadedScene::Open(RoomSource());
  Camera camera;
  const Pose5 pose{Eigen::Vector3d(2.5, 2.0, 1.4), 0.3, -0.1};
  control::ExplorerOptions options;
  const ProbeResult p = Probe(scene, camera, pose, options, features::ObstacleOptions{});
  EXPECT_GT(p.entropy.entropy, 3.0);
  EXPECT_GT(p.frame.Coverage(), 0.95);
  EXPECT_GT(p.drawn, 1000u);
  // The frame is the explorer's view at that pose, byte for byte.
  control::Explorer explorer(scene.View(camera, features::ObstacleOptions{}), options);
  render::Frame frame;
  explorer.RenderView(CamFromWorld(pose, camera.frame), &frame);
  EXPECT_EQ(frame.rgb, p.frame.rgb);
  const nlohmann::json j = ProbeJson(p);
  for (const char* key : {"entropy", "grad6", "hess6", "grad5", "hess5", "obstacle_cost",
                          "obstacle_grad6", "obstacles", "coverage"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["grad5"].size(), 5u);
  EXPECT_EQ(j["hess6"].size(), 6u);
}

TEST(RequestJson, RoundTrips) {
  TourRequest r = SmallTour("/tmp/x", 42);
  r.config.explorer.controller.flow = 2.5;
  r.camera.intrinsics = Intrinsics::FromFov(200, 100, 70.0);
  r.scan.read.drop_invalid = true;
  r.scan.read.e57_scan = 2;
  const nlohmann::json j = RequestToJson(r, *r.start, std::nullopt);
  const TourRequest back = RequestFromJson(j, "test");
  EXPECT_EQ(RequestToJson(back, *back.start, std::nullopt), j);
  EXPECT_EQ(back.config.explorer.steps, 42);
  EXPECT_EQ(back.camera.intrinsics.width, 200);
  EXPECT_TRUE(back.scan.read.drop_invalid);
  EXPECT_EQ(back.scan.read.e57_scan, 2);
  EXPECT_NEAR(back.start->pan, 0.3, 1e-12);
  nlohmann::json broken = j;
  broken["camera"].erase("fx");
  EXPECT_THROW(RequestFromJson(broken, "test"), InputError);
}

TEST(RunTour, StoppedByItsCallerAndResumedIsTheTourInOneGo) {
  const std::string root = testing::MakeTempDir();
  // In one go.
  const TourResult whole = RunTour(SmallTour(root + "/whole", 40));
  EXPECT_EQ(whole.summary.steps, 40);
  EXPECT_FALSE(whole.summary.interrupted);
  // Stopped by the step callback after 15 steps, then resumed.
  std::atomic<bool> stop{false};
  TourCallbacks callbacks;
  int seen = 0, first = -1, planned = -1;
  callbacks.on_loop_start = [&](int f, int p) { first = f, planned = p; };
  callbacks.on_step = [&](const control::StepRecord& r, const render::Frame& frame) {
    EXPECT_EQ(r.step, seen);
    EXPECT_EQ(frame.width, 320);
    if (++seen == 15) stop = true;
  };
  callbacks.stop = &stop;
  const TourResult part = RunTour(SmallTour(root + "/part", 40), callbacks);
  EXPECT_EQ(first, 0);
  EXPECT_EQ(planned, 40);
  EXPECT_TRUE(part.summary.interrupted);
  EXPECT_EQ(part.summary.steps, 15);
  int resumed_first = -1;
  TourCallbacks resume_callbacks;
  resume_callbacks.on_loop_start = [&](int f, int) { resumed_first = f; };
  const TourResult rest = ResumeTour(root + "/part", {}, resume_callbacks);
  EXPECT_TRUE(rest.resumed);
  EXPECT_EQ(resumed_first, 15);
  EXPECT_EQ(rest.summary.steps, 40);
  EXPECT_EQ(ReadAll(root + "/whole/trajectory.tum"), ReadAll(root + "/part/trajectory.tum"));
  EXPECT_EQ(ReadAll(root + "/whole/metrics.csv").size(),
            ReadAll(root + "/part/metrics.csv").size());
  // A finished tour has nothing to resume; an output directory in use is refused before loading.
  EXPECT_THROW(ResumeTour(root + "/whole"), InputError);
  EXPECT_THROW(RunTour(SmallTour(root + "/whole", 5)), InputError);
}

TEST(ResumeTour, FindsAScanGivenByARelativePathFromAnotherDirectory) {
  const std::string root = testing::MakeTempDir();
  std::filesystem::create_directories(root + "/scans");
  std::filesystem::copy_file(RoomFile(), root + "/scans/room.ply");
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(root + "/scans");
  TourRequest r = SmallTour(root + "/part", 12);
  r.scan.path = "room.ply";
  std::atomic<bool> stop{false};
  TourCallbacks callbacks;
  callbacks.stop = &stop;
  callbacks.on_step = [&](const control::StepRecord& record, const render::Frame&) {
    if (record.step == 4) stop = true;
  };
  EXPECT_TRUE(RunTour(r, callbacks).summary.interrupted);
  std::filesystem::current_path(root);  // elsewhere
  const nlohmann::json summary = nlohmann::json::parse(ReadAll(root + "/part/summary.json"));
  EXPECT_EQ(summary["options"]["command"]["scene"], root + "/scans/room.ply");
  int steps = 0;
  try {
    steps = ResumeTour(root + "/part").summary.steps;
  } catch (...) {
    std::filesystem::current_path(cwd);
    throw;
  }
  std::filesystem::current_path(cwd);
  EXPECT_EQ(steps, 12);
}

TEST(RunTour, RefusesSpacingOptionsTheSceneWasNotOpenedWith) {
  const std::string root = testing::MakeTempDir();
  LoadedScene scene = LoadedScene::Open(RoomSource());
  TourRequest r = SmallTour(root + "/a", 2);
  r.config.spacing.seed = 7;
  EXPECT_THROW(RunTour(scene, r), InputError);
  r.config.spacing.seed = 1;
  EXPECT_EQ(RunTour(scene, r).summary.steps, 2);
}

TEST(RunTour, AutomaticStartIsRecorded) {
  const std::string root = testing::MakeTempDir();
  TourRequest r = SmallTour(root + "/auto", 3);
  r.start.reset();
  const TourResult t = RunTour(r);
  ASSERT_TRUE(t.start_choice.has_value());
  EXPECT_TRUE(t.start_choice->found);
  const nlohmann::json summary = nlohmann::json::parse(ReadAll(root + "/auto/summary.json"));
  EXPECT_EQ(summary["options"]["camera"]["start"]["auto"]["views"], t.start_choice->views);
  EXPECT_NEAR(summary["options"]["camera"]["start"]["eye"][0].get<double>(), t.start.eye.x(),
              1e-12);
}

}  // namespace
}  // namespace autotour::pipeline
