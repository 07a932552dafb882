#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "autotour/core/error.h"
#include "autotour/io/ply_writer.h"
#include "autotour/io/read_scan.h"
#include "autotour/pipeline/export_tour.h"
#include "autotour/pipeline/run_tour.h"
#include "autotour/synth/synthetic_scenes.h"
#include "autotour/tour/metrics.h"
#include "autotour/tour/trajectory.h"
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

namespace autotour::pipeline {
namespace {

using testing::ExpectInputError;
using testing::ReadFile;

// A 12-step tour of the small room, exported once per test.
const std::string& ExportedTour() {
  static const std::string dir = [] {
    const std::string out = testing::MakeTempDir() + "/tour";
    RunTour(SmallTour(out, 12));
    return out;
  }();
  return dir;
}

ExportResult Export(ExportFormat format, const std::string& out, int width = 0, int height = 0) {
  ExportRequest r;
  r.format = format;
  r.out = out;
  r.width = width;
  r.height = height;
  r.points = 5000;
  return ExportTour(ExportedTour(), r);
}

std::vector<Rigid3> TourPoses() {
  std::vector<Rigid3> poses;
  for (const tour::TumPose& p : tour::ReadTum(ExportedTour() + "/trajectory.tum")) {
    poses.push_back(tour::CamFromWorldFromTumPose(p));
  }
  return poses;
}

TEST(ExportTour, TumAndCsvAreThePath) {
  const std::string dir = testing::MakeTempDir();
  EXPECT_EQ(Export(ExportFormat::kTum, dir + "/t.tum").poses, 12);
  EXPECT_EQ(ReadFile(dir + "/t.tum"), ReadFile(ExportedTour() + "/trajectory.tum"));
  Export(ExportFormat::kCsv, dir + "/t.csv");
  const tour::CsvTable csv = tour::ReadCsv(dir + "/t.csv");
  const tour::CsvTable metrics = tour::ReadCsv(ExportedTour() + "/metrics.csv");
  ASSERT_EQ(csv.rows.size(), 12u);
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    for (const char* c : {"x", "y", "z", "pan_deg", "tilt_deg"}) {
      EXPECT_NEAR(std::stod(csv.rows[i][csv.Column(c)]),
                  std::stod(metrics.rows[i][metrics.Column(c)]), 1e-4)
          << c << " row " << i;
    }
    EXPECT_DOUBLE_EQ(std::stod(csv.rows[i][csv.Column("time")]), i / 25.0);
  }
  // An existing file is not replaced without force.
  EXPECT_NE(ExpectInputError([&] { Export(ExportFormat::kTum, dir + "/t.tum"); })
                .message()
                .find("exists"),
            std::string::npos);
  EXPECT_NE(ExpectInputError([&] { Export(ExportFormat::kOpen3d, dir + "/t.txt"); })
                .message()
                .find(".json"),
            std::string::npos);
}

// The Open3D JSON read back by its layout (column-major 4x4 world-to-camera, 3x3 intrinsics);
// Open3D itself reads it in Cli.ExportsReadByColmapAndOpen3d.
TEST(ExportTour, Open3dTrajectoryHoldsTheExtrinsics) {
  const std::string path = testing::MakeTempDir() + "/traj.json";
  Export(ExportFormat::kOpen3d, path);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(path));
  EXPECT_EQ(j["class_name"], "PinholeCameraTrajectory");
  const std::vector<Rigid3> poses = TourPoses();
  ASSERT_EQ(j["parameters"].size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const nlohmann::json& e = j["parameters"][i]["extrinsic"];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(e[c * 4 + r].get<double>(), poses[i].rotation(r, c), 1e-12);
      }
      EXPECT_NEAR(e[12 + r].get<double>(), poses[i].translation[r], 1e-12);
    }
    EXPECT_EQ(e[15].get<double>(), 1.0);
  }
  const nlohmann::json& k = j["parameters"][0]["intrinsic"];
  EXPECT_EQ(k["width"], 320);
  EXPECT_NEAR(k["intrinsic_matrix"][6].get<double>(), 159.5, 1e-12);  // cx, column-major
}

// nerfstudio's convention checked by an independent reader: transforms.json's camera-to-world
// (OpenGL: x right, y up, z backward) and its intrinsics (pixel centres at +0.5) project the
// scan's points where the exported images show them: for every pixel, the nearest point
// projected there is at the depth the renderer drew (two frames, 640 x 480).
TEST(ExportTour, NerfstudioFramesReprojectTheScanOntoTheirImages) {
  const std::string out = testing::MakeTempDir() + "/ns";
  const ExportResult r = Export(ExportFormat::kNerfstudio, out, 640, 480);
  EXPECT_EQ(r.images, 12);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(out + "/transforms.json"));
  const int w = j["w"], h = j["h"];
  ASSERT_EQ(w, 640);
  ASSERT_EQ(h, 480);
  const double fx = j["fl_x"], fy = j["fl_y"], cx = j["cx"], cy = j["cy"];
  const io::Scan room = io::ReadScan(RoomFile());
  const LoadedScene scene = LoadedScene::Open(RoomSource());
  const tour::TourConfig config;
  for (int f : {0, 11}) {
    const nlohmann::json& frame = j["frames"][f];
    EXPECT_EQ(frame["file_path"], fmt::format("images/{:06d}.png", f));
    EXPECT_TRUE(std::filesystem::exists(out + "/" + frame["file_path"].get<std::string>()));
    Eigen::Matrix4d c2w;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) c2w(a, b) = frame["transform_matrix"][a][b];
    }
    const Eigen::Matrix4d w2c = c2w.inverse();
    // The nearest point of each pixel, projected the OpenGL way.
    std::vector<float> zbuf(static_cast<std::size_t>(w) * h,
                            std::numeric_limits<float>::infinity());
    for (std::size_t i = 0; i < room.cloud.size(); ++i) {
      const Eigen::Vector4d p = w2c * room.cloud.WorldPosition(i).homogeneous();
      if (p.z() > -0.05) continue;  // behind the camera (it looks along -z)
      const double u = fx * p.x() / -p.z() + cx - 0.5, v = fy * -p.y() / -p.z() + cy - 0.5;
      const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
      if (iu < 0 || iv < 0 || iu >= w || iv >= h) continue;
      float& z = zbuf[static_cast<std::size_t>(iv) * w + iu];
      z = std::min(z, static_cast<float>(-p.z()));
    }
    // Our render at the exported intrinsics (cx, cy back to centres at integers).
    Intrinsics k;
    k.width = w;
    k.height = h;
    k.fx = fx;
    k.fy = fy;
    k.cx = cx - 0.5;
    k.cy = cy - 0.5;
    render::Frame view;
    RenderView(scene.scan(), TourPoses()[static_cast<std::size_t>(f)], k, config.explorer.render,
               config.explorer.lod, &view);
    // Where a point projects, the render shows its surface or a nearer one, never a farther
    // one (a wrong axis or a mirrored image breaks that at most pixels); most pixels agree.
    int compared = 0, agree = 0, farther = 0;
    for (std::size_t px = 0; px < zbuf.size(); ++px) {
      if (!std::isfinite(zbuf[px])) continue;
      ++compared;
      const float tol = 0.05f + 0.02f * zbuf[px];
      agree += std::abs(zbuf[px] - view.depth[px]) < tol;
      farther += !(view.depth[px] <= zbuf[px] + tol);  // background (+inf) included
    }
    EXPECT_GT(compared, 10000) << "frame " << f;
    EXPECT_LT(farther, 0.03 * compared) << "frame " << f << ": " << farther << " of " << compared;
    EXPECT_GT(agree, 0.5 * compared) << "frame " << f << ": " << agree << " of " << compared;
  }
}

// COLMAP's text model by its layout (Cli.ExportsReadByColmapAndOpen3d runs COLMAP itself).
TEST(ExportTour, ColmapModelLayout) {
  const std::string out = testing::MakeTempDir() + "/colmap";
  const ExportResult r = Export(ExportFormat::kColmap, out, 400, 300);
  EXPECT_EQ(r.images, 12);
  EXPECT_GT(r.points, 1000u);
  EXPECT_LE(r.points, 5000u);
  const std::string cameras = ReadFile(out + "/sparse/0/cameras.txt");
  EXPECT_NE(cameras.find("\n1 PINHOLE 400 300 "), std::string::npos) << cameras;
  EXPECT_NE(cameras.find(" 200 150\n"), std::string::npos) << cameras;  // (W - 1) / 2 + 0.5
  std::istringstream images(ReadFile(out + "/sparse/0/images.txt"));
  const std::vector<Rigid3> poses = TourPoses();
  int n = 0;
  for (std::string line; std::getline(images, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    int id = 0, camera = 0;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name;
    ss >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera >> name;
    ASSERT_EQ(id, n + 1);
    const Eigen::Matrix3d rot = Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix();
    EXPECT_TRUE(rot.isApprox(poses[static_cast<std::size_t>(n)].rotation, 1e-12));
    EXPECT_TRUE(Eigen::Vector3d(tx, ty, tz)
                    .isApprox(poses[static_cast<std::size_t>(n)].translation, 1e-12));
    EXPECT_EQ(name, fmt::format("{:06d}.png", n));
    EXPECT_TRUE(std::filesystem::exists(out + "/images/" + name));
    ++n;
  }
  EXPECT_EQ(n, 12);
  // Into a non-empty directory only with force.
  EXPECT_NE(
      ExpectInputError([&] { Export(ExportFormat::kColmap, out); }).message().find("not empty"),
      std::string::npos);
  EXPECT_NE(ExpectInputError([&] { Export(ExportFormat::kColmap, ExportedTour()); })
                .message()
                .find("own directory"),
            std::string::npos);
}

}  // namespace
}  // namespace autotour::pipeline
