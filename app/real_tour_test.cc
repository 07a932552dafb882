// End-to-end tours of the real scans in ../shared/data with the `autotour` binary (skipped loudly
// where the data is absent): entropy maximisation gains entropy from several starts per scan, one
// facing a plain surface (issue: the navigation loop), and a long alternate tour of the kitchen
// visits several distinct areas with both phases present several times.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/tour/config.h"
#include "autotour/tour/metrics.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

using testing::ReadFile;

// Runs `autotour explore` and returns its exit code (stderr kept in DIR/log).
int Explore(const std::string& scene, const std::string& args, const std::string& out) {
  const std::string cmd = std::string(AUTOTOUR_BINARY) + " explore '" + scene + "' " + args +
                          " --out '" + out + "' >'" + out + ".log' 2>&1 </dev/null";
  return testing::RunShell(cmd);
}

struct MetricsRow {
  std::string phase;
  double entropy = 0;
  Eigen::Vector3d eye;
  double flow = 0;
};

std::vector<MetricsRow> ReadMetrics(const std::string& path) {
  std::vector<MetricsRow> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    if (f.size() < 12) continue;
    rows.push_back({f[1],
                    std::stod(f[2]),
                    {std::stod(f[7]), std::stod(f[8]), std::stod(f[9])},
                    std::stod(f[5])});
  }
  return rows;
}

// The camera's x axis (first column of world_from_cam) is horizontal in every pose.
void ExpectNoRoll(const std::string& tum, const Eigen::Vector3d& up) {
  std::ifstream in(tum);
  double t, x, y, z, qx, qy, qz, qw;
  int n = 0;
  while (in >> t >> x >> y >> z >> qx >> qy >> qz >> qw) {
    const Eigen::Vector3d right = Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix().col(0);
    ASSERT_NEAR(right.dot(up), 0.0, 1e-5) << "pose " << n;
    ++n;
  }
  EXPECT_GT(n, 0);
}

struct Start {
  const char* name;
  const char* scene;  // under ../shared/data
  const char* up;
  const char* pose;  // X,Y,Z,PAN,TILT
  // The entropy gain asserted in --mode max (bits); NaN: not asserted (a start where the
  // maximisation is known to lose its way, docs/control.md "Weak starts").
  double min_gain = 0.15;
};

void PrintTo(const Start& s, std::ostream* os) { *os << s.name << " " << s.pose; }

std::string StartName(const ::testing::TestParamInfo<Start>& p) { return p.param.name; }

// The starts on the shared real scans (docs/control.md's table), for both suites below.
std::vector<Start> RealScanStarts() {
  return {Start{"kitchen_overview", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply", "0,-1,0",
                "0,0,0.5,89,-28", std::numeric_limits<double>::quiet_NaN()},
          Start{"kitchen_empty_view", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply", "0,-1,0",
                "1,0.5,1.5,89,-60"},
          Start{"office_capture_pose", "indoor_office_kinect/office1_finite.ply", "0,-1,0",
                "0,0,0,90,0"},
          Start{"office_corner", "indoor_office_kinect/office1_finite.ply", "0,-1,0",
                "-1,-0.5,0.5,80,-10"},
          Start{"office_plain_wall", "indoor_office_kinect/office1_finite.ply", "0,-1,0",
                "0,0,4.6,90,0"},
          Start{"lion_front", "statue_lion_takanawa/lion_takanawa.ply", "0,0,1", "-2.9,0,0,90,-5"},
          Start{"lion_plain_gravel", "statue_lion_takanawa/lion_takanawa.ply", "0,0,1",
                "-2.9,2.6,-1.5,90,-30"},
          Start{"autzen_footbridge", "urban_autzen_trim/autzen_trim.las", "0,0,1",
                "636500,849000,600,45,-30", 0.08},
          Start{"autzen_street", "urban_autzen_trim/autzen_trim.las", "0,0,1",
                "636600,849200,470,0,-20"}};
}

class MaximisationOnRealScans : public ::testing::TestWithParam<Start> {};

// Measured (docs/control.md): gains of 0.17-2.4 bits; the margin asserted is 0.15 bits.
TEST_P(MaximisationOnRealScans, GainsEntropyAndConverges) {
  const Start& s = GetParam();
  AT_SHARED_DATA_OR_SKIP(scene, s.scene);
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(Explore(scene,
                    std::string("--mode max --steps 300 --up ") + s.up + " --start " + s.pose, out),
            0)
      << ReadFile(out + ".log");
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  const double first = summary["statistics"]["entropy"]["first"],
               last = summary["statistics"]["entropy"]["last"];
  const std::string termination = summary["termination"];
  std::printf("%s (%s): %d steps, E %.3f -> %.3f bits, %s\n", s.name, s.pose,
              summary["steps"].get<int>(), first, last, termination.c_str());
  EXPECT_EQ(termination.rfind("converged", 0), 0u) << termination;
  if (std::isfinite(s.min_gain)) {
    EXPECT_GT(last, first + s.min_gain);
  } else {
    std::printf("%s: the gain is not asserted (a weak start, docs/control.md)\n", s.name);
  }
  // Confined (Sec. 3.4): the camera came to rest before convergence.
  const std::vector<MetricsRow> rows = ReadMetrics(out + "/metrics.csv");
  ASSERT_GE(rows.size(), 15u);
  double last_flow = 0;
  for (std::size_t i = rows.size() - 15; i < rows.size(); ++i) last_flow += rows[i].flow / 15.0;
  EXPECT_LE(last_flow, 3.0 / 3.0 + 1e-9) << "mean flow of the last window";
  Eigen::Vector3d up;
  ASSERT_EQ(std::sscanf(s.up, "%lf,%lf,%lf", &up.x(), &up.y(), &up.z()), 3);
  ExpectNoRoll(out + "/trajectory.tum", up.normalized());
}

INSTANTIATE_TEST_SUITE_P(Starts, MaximisationOnRealScans, ::testing::ValuesIn(RealScanStarts()),
                         StartName);

class SmoothToursOnRealScans : public ::testing::TestWithParam<Start> {};

// Issue 14 (docs/control.md, "Smooth motion"): a long alternate tour from every start never turns
// back from one step to the next, for the eye's path and for the view direction (<= 2 % of the
// pairs of consecutive moves longer than 20 % of the median move), and its image keeps moving the
// same way (successive flow fields: median cosine >= 0.8, <= 3 % below 0). Before the camera
// dynamics, 41-72 % of the moves turned back.
TEST_P(SmoothToursOnRealScans, AlternateTourDoesNotShake) {
  const Start& s = GetParam();
  std::string scene;
  if (std::string(s.scene) == "sample") {
    scene = std::string(AUTOTOUR_SOURCE_DIR) + "/data/sample/room.ply";
  } else {
    AT_SHARED_DATA_OR_SKIP(shared, s.scene);
    scene = shared;
  }
  const std::string dir = testing::MakeTempDir(), out = dir + "/tour";
  // The reach of the coverage figures: 4 m in the sample room, 8 m in the cathedral (issue 14),
  // else the default (45 % of the scan's diagonal).
  const bool room = std::string(s.name) == "sample_room",
             cathedral = std::string(s.name) == "cathedral_nave";
  std::string config;
  if (room || cathedral) {
    config = " --config '" + dir + "/reach.json'";
    std::ofstream(dir + "/reach.json") << "{\"coverage\": {\"reach\": " << (room ? 4 : 8) << "}}\n";
  }
  ASSERT_EQ(Explore(scene,
                    std::string("--mode alternate --steps 1500 --up ") + s.up + " --start " +
                        s.pose + config,
                    out),
            0)
      << ReadFile(out + ".log");
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  const nlohmann::json& f = summary["smoothness"];
  // Exploration (docs/control.md, "Coverage"): the tour sees at least twice the surface a
  // 360-degree pan at its start sees; where the pan alone sees more than 45 % (the aerial autzen
  // views, 58-63 %: twice is more than all), it sees at least half of what the pan left unseen.
  // The sample room: at least half of its surface seen within 4 m, of the whole room and of the
  // part within 4 m of the start (a tour's course is chaotic: the last bits of a floating-point
  // result change it, so one tour is one sample. Five starts near this one, in the portable
  // x86-64-v3 build, saw 0.54-0.67 of the room and 0.53-0.79 near the start; this start 0.65 and
  // 0.79, and 0.79 / 0.78 in the old -march=native build); the cathedral: at least 35 % of its
  // surface within 8 m of the start (the nave around it; of the whole cathedral, 10 %:
  // docs/control.md "Coverage").
  const double seen = summary["statistics"]["surface_seen"],
               pan = summary["scene"]["surface_voxels"]["pan_at_start"];
  std::printf(
      "%s: surface seen %.3f, a 360-degree pan at the start %.3f (x %.2f); %d frontier goals, %s\n",
      s.name, seen, pan, seen / std::max(pan, 1e-9), summary["frontier"]["goals"].get<int>(),
      summary["termination"].get<std::string>().c_str());
  if (pan <= 0.45) {
    EXPECT_GE(seen, 2.0 * pan);
  } else {
    EXPECT_GE(seen, pan + 0.5 * (1.0 - pan));
  }
  const double near = summary["near_start"]["fraction"];
  std::printf("%s: %.3f of the %lld surface voxels within the reach of the start seen\n", s.name,
              near, static_cast<long long>(summary["near_start"]["voxels"].get<std::int64_t>()));
  if (room) {
    EXPECT_GE(seen, 0.50);
    EXPECT_GE(near, 0.50);
  }
  if (cathedral) {
    EXPECT_GE(near, 0.35);
  }
  std::printf(
      "%s: %d steps (%s), eye turn-backs %.4f of %d, view %.4f of %d, flow cosine median %.3f, "
      "%.4f below 0\n",
      s.name, summary["steps"].get<int>(), summary["termination"].get<std::string>().c_str(),
      f["eye_turn_back"].get<double>(), f["eye_pairs"].get<int>(),
      f["view_turn_back"].get<double>(), f["view_pairs"].get<int>(),
      f["flow_cosine_median"].get<double>(), f["flow_cosine_negative"].get<double>());
  EXPECT_GT(f["eye_pairs"].get<int>(), 100);
  EXPECT_LE(f["eye_turn_back"].get<double>(), 0.02);
  EXPECT_LE(f["view_turn_back"].get<double>(), 0.02);
  EXPECT_GE(f["flow_cosine_median"].get<double>(), 0.8);
  EXPECT_LE(f["flow_cosine_negative"].get<double>(), 0.03);
}

// The real-scan starts and the sample room's quick-start start.
std::vector<Start> SmoothStarts() {
  std::vector<Start> starts = {Start{"sample_room", "sample", "0,0,1", "1,2.5,1.6,0,0"}};
  for (const Start& s : RealScanStarts()) starts.push_back(s);
  starts.push_back(
      Start{"cathedral_nave", "cathedral_sibenik/sibenik.ply", "0,0,1", "-17,0,1.6,0,5"});
  return starts;
}

INSTANTIATE_TEST_SUITE_P(Starts, SmoothToursOnRealScans, ::testing::ValuesIn(SmoothStarts()),
                         StartName);

// Sec. 3.4: a long alternate tour of the kitchen. Both phases appear several times, and the
// maxima it converges to lie in several distinct areas (more than 1 m apart).
TEST(AlternateOnRealScans, KitchenLongTourVisitsSeveralAreas) {
  AT_SHARED_DATA_OR_SKIP(scene, "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply");
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(Explore(scene, "--mode alternate --steps 2000 --up 0,-1,0 --start 0,0,0.5,89,-28", out),
            0)
      << ReadFile(out + ".log");
  const std::vector<MetricsRow> rows = ReadMetrics(out + "/metrics.csv");
  ASSERT_EQ(rows.size(), 2000u);
  int max_phases = 0, min_phases = 0;
  std::vector<Eigen::Vector3d> maxima;  // the eye where each maximisation phase ended
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i == 0 || rows[i].phase != rows[i - 1].phase)
      (rows[i].phase == "max" ? max_phases : min_phases)++;
    if (i > 0 && rows[i - 1].phase == "max" && rows[i].phase == "min")
      maxima.push_back(rows[i - 1].eye);
  }
  std::vector<Eigen::Vector3d> areas;
  for (const Eigen::Vector3d& m : maxima) {
    bool fresh = true;
    for (const Eigen::Vector3d& a : areas) fresh = fresh && (m - a).norm() > 1.0;
    if (fresh) areas.push_back(m);
  }
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  std::printf(
      "kitchen alternate: %d max and %d min phases, %zu maxima in %zu distinct areas, %.1f m "
      "travelled, %s\n",
      max_phases, min_phases, maxima.size(), areas.size(),
      summary["statistics"]["distance"].get<double>(),
      summary["termination"].get<std::string>().c_str());
  EXPECT_EQ(summary["termination"], "steps");
  EXPECT_GE(max_phases, 4);
  EXPECT_GE(min_phases, 4);
  EXPECT_GE(areas.size(), 3u);
  ExpectNoRoll(out + "/trajectory.tum", Eigen::Vector3d(0, -1, 0));
}

}  // namespace
}  // namespace autotour

namespace autotour {
namespace {

struct ScanUpCase {
  const char* name;
  const char* scene;  // under ../shared/data, or "sample"
  const char* up;
};

std::string ScanUpName(const ::testing::TestParamInfo<ScanUpCase>& p) { return p.param.name; }

class AutoStartOnRealScans : public ::testing::TestWithParam<ScanUpCase> {};

std::string SceneOf(const ScanUpCase& c) {
  if (std::string(c.scene) == "sample") {
    return std::string(AUTOTOUR_SOURCE_DIR) + "/data/sample/room.ply";
  }
  const auto dir = testing::SharedDataDir();
  return dir ? *dir + "/" + c.scene : std::string();
}

Eigen::Vector3d KnownUp(const ScanUpCase& c) {
  Eigen::Vector3d up;
  std::sscanf(c.up, "%lf,%lf,%lf", &up.x(), &up.y(), &up.z());
  return up.normalized();
}

double DegreesBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// Issue 19: `explore SCAN` with no other flag runs a tour, from the up axis and the start it chose
// itself: up within 10 degrees of the scan's known one; the start inside the scan's box, at least
// the safety distance (0.3) from every point, and its first view's entropy at least the 75th
// percentile of the views from 50 random poses in free space (eyes drawn in the box, as far from
// every point, random pan, tilt within +-30 degrees; the same camera).
TEST_P(AutoStartOnRealScans, ChoosesAFreeStartWithARichView) {
  const ScanUpCase& c = GetParam();
  const std::string scene = SceneOf(c);
  if (scene.empty()) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent";
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(Explore(scene, "--steps 3", out), 0) << ReadFile(out + ".log");
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  const nlohmann::json& camera = summary["options"]["camera"];
  const nlohmann::json& start = camera["start"];
  ASSERT_TRUE(start["auto"].is_object()) << start.dump();
  ASSERT_TRUE(camera["up_auto"].is_object()) << camera.dump();
  const Eigen::Vector3d up(camera["up"][0].get<double>(), camera["up"][1].get<double>(),
                           camera["up"][2].get<double>());
  EXPECT_LE(DegreesBetween(up, KnownUp(c)), 10.0)
      << camera["up_auto"].dump() << " known " << KnownUp(c).transpose();
  const nlohmann::json& a = start["auto"];
  const Eigen::Vector3d eye(start["eye"][0].get<double>(), start["eye"][1].get<double>(),
                            start["eye"][2].get<double>());
  const nlohmann::json& s = summary["scene"];
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(eye[i], s["bbox_min"][i].get<double>());
    EXPECT_LT(eye[i], s["bbox_max"][i].get<double>());
  }
  const std::vector<MetricsRow> rows = ReadMetrics(out + "/metrics.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_NEAR(rows[0].entropy, a["entropy"].get<double>(), 1e-5);
  const double safety = summary["options"]["controller"]["safety_distance"].get<double>();
  EXPECT_GE(summary["statistics"]["nearest_obstacle_min"].get<double>(), safety - 1e-9);

  // The baseline: 50 random free-space views, rendered and scored as the explorer does.
  pipeline::ScanSource source;
  source.path = scene;
  pipeline::LoadedScene loaded = pipeline::LoadedScene::Open(source);
  pipeline::Camera cam;
  cam.frame = CameraFrame::FromUp(up);
  const tour::TourConfig config;
  const features::ObstacleField& field = loaded.Obstacles(config.obstacles);
  const BoundingBox& box = loaded.scan().box;
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> random_entropy;
  int drawn = 0;
  while (random_entropy.size() < 50 && drawn < 100000) {
    ++drawn;
    Pose5 pose;
    for (int i = 0; i < 3; ++i) pose.eye[i] = box.min[i] + unit(rng) * (box.max[i] - box.min[i]);
    pose.pan = 2 * M_PI * unit(rng);
    pose.tilt = (unit(rng) - 0.5) * M_PI / 3;
    if (field.Nearest(CamFromWorld(pose, cam.frame)) < safety) continue;
    const pipeline::ProbeResult p =
        pipeline::Probe(loaded, cam, pose, config.explorer, config.obstacles);
    random_entropy.push_back(p.entropy.entropy);
  }
  ASSERT_EQ(random_entropy.size(), 50u) << drawn << " eyes drawn";
  std::sort(random_entropy.begin(), random_entropy.end());
  const double p75 = random_entropy[37];  // the 38th of 50 (0-based 36.75, rounded up)
  std::printf(
      "%s: up (%.3f, %.3f, %.3f) by %s, %.2f deg from the known; start (%.3f, %.3f, %.3f), "
      "entropy %.3f bits (median of %d candidate views %.3f; 50 random free views: median %.3f, "
      "75th percentile %.3f, max %.3f; %d eyes drawn)\n",
      c.name, up.x(), up.y(), up.z(), camera["up_auto"]["method"].get<std::string>().c_str(),
      DegreesBetween(up, KnownUp(c)), eye.x(), eye.y(), eye.z(), a["entropy"].get<double>(),
      a["views"].get<int>(), a["entropy_median"].get<double>(), random_entropy[25], p75,
      random_entropy.back(), drawn);
  EXPECT_GE(a["entropy"].get<double>(), p75);
}

INSTANTIATE_TEST_SUITE_P(
    Scans, AutoStartOnRealScans,
    ::testing::Values(
        ScanUpCase{"sample_room", "sample", "0,0,1"},
        ScanUpCase{"kitchen", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply",
                   "0.025,-0.881,-0.473"},
        ScanUpCase{"office1", "indoor_office_kinect/office1_finite.ply", "0,-1,0"},
        ScanUpCase{"office1_pcd", "indoor_office_kinect/office1.pcd", "0,-1,0"},
        ScanUpCase{"lion", "statue_lion_takanawa/lion_takanawa.ply", "0,0,1"},
        ScanUpCase{"autzen", "urban_autzen_trim/autzen_trim.las", "0,0,1"},
        ScanUpCase{"autzen_stadium", "urban_autzen_stadium/autzen_stadium_crop.las", "0,0,1"},
        ScanUpCase{"sorvilier", "village_sorvilier_aerial/sorvilier_vol_total.las", "0,0,1"},
        ScanUpCase{"cathedral", "cathedral_sibenik/sibenik.ply", "0,0,1"}),
    ScanUpName);

}  // namespace
}  // namespace autotour

namespace autotour {
namespace {

class WalkOnRealScans : public ::testing::TestWithParam<ScanUpCase> {};

// Issue 19, `--style walk` (docs/control.md "Walking"): a 1,500-step alternate tour from the
// automatic start keeps the eye between 1.2 and 1.9 above the floor beneath it — at 99 % of the
// steps exactly; where the floor beneath the moving eye changes height at once the eye follows at
// 0.07 a step, so a few steps are out of the band, by less than walk.step (0.5): the largest jump
// of the floor map's floor (a column's lowest surface is its floor only within walk.step of the
// main floor; features/floor_map.h). Measured on the kitchen: out by 0.35 at most (a step onto a
// raised part of its floor), 6 steps of 1,500 — and it stays smooth.
TEST_P(WalkOnRealScans, TheEyeStaysInTheBandAboveTheFloor) {
  const ScanUpCase& c = GetParam();
  AT_SHARED_DATA_OR_SKIP(scene, c.scene);
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(
      Explore(scene, std::string("--style walk --mode alternate --steps 1500 --up ") + c.up, out),
      0)
      << ReadFile(out + ".log");
  const tour::CsvTable diagnostics = tour::ReadCsv(out + "/diagnostics.csv");
  const int column = diagnostics.Column("above_floor");
  ASSERT_GE(column, 0);
  int rows = 0, inside = 0;
  double lo = 1e300, hi = -1e300;
  for (const std::vector<std::string>& fields : diagnostics.rows) {
    ASSERT_FALSE(fields[static_cast<std::size_t>(column)].empty())
        << "no floor beneath at row " << rows;
    const double a = std::stod(fields[static_cast<std::size_t>(column)]);
    ++rows;
    inside += a >= 1.2 - 1e-6 && a <= 1.9 + 1e-6;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  }
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out + "/summary.json"));
  const nlohmann::json& f = summary["smoothness"];
  std::printf(
      "%s walking: %d steps (%s), above the floor %.3f..%.3f, %.4f of the steps in 1.2..1.9; "
      "turn-backs %.4f / "
      "%.4f, flow cosine median %.3f; surface seen %.3f\n",
      c.name, rows, summary["termination"].get<std::string>().c_str(), lo, hi,
      static_cast<double>(inside) / rows, f["eye_turn_back"].get<double>(),
      f["view_turn_back"].get<double>(), f["flow_cosine_median"].get<double>(),
      summary["statistics"]["surface_seen"].get<double>());
  EXPECT_GT(rows, 100);
  EXPECT_GE(static_cast<double>(inside) / rows, 0.99);
  EXPECT_GE(lo, 1.2 - 0.5);
  EXPECT_LE(hi, 1.9 + 0.5);
  EXPECT_LE(f["eye_turn_back"].get<double>(), 0.02);
  EXPECT_LE(f["view_turn_back"].get<double>(), 0.02);
  EXPECT_GE(f["flow_cosine_median"].get<double>(), 0.8);
  EXPECT_LE(f["flow_cosine_negative"].get<double>(), 0.03);
}

INSTANTIATE_TEST_SUITE_P(
    Scans, WalkOnRealScans,
    ::testing::Values(ScanUpCase{"kitchen", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply",
                                 "0.025,-0.881,-0.473"},
                      ScanUpCase{"cathedral", "cathedral_sibenik/sibenik.ply", "0,0,1"}),
    ScanUpName);

}  // namespace
}  // namespace autotour
