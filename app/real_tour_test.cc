// End-to-end tours of the real scans in ../shared/data with the `autotour` binary (skipped loudly
// where the data is absent): entropy maximisation gains entropy from several starts per scan, one
// facing a plain surface (issue: the navigation loop), and a long alternate tour of the kitchen
// visits several distinct areas with both phases present several times.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_utils.h"

namespace autotour {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs `autotour explore` and returns its exit code (stderr kept in DIR/log).
int Explore(const std::string& scene, const std::string& args, const std::string& out) {
  const std::string cmd = std::string(AUTOTOUR_BINARY) + " explore '" + scene + "' " + args +
                          " --out '" + out + "' >'" + out + ".log' 2>&1 </dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

struct MetricsRow {
  std::string phase;
  double entropy = 0;
  Eigen::Vector3d eye;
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
    rows.push_back({f[1], std::stod(f[2]), {std::stod(f[7]), std::stod(f[8]), std::stod(f[9])}});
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
};

void PrintTo(const Start& s, std::ostream* os) { *os << s.name << " " << s.pose; }

class MaximisationOnRealScans : public ::testing::TestWithParam<Start> {};

// Measured (docs/control.md): gains of 0.17-2.4 bits; the margin asserted is 0.15 bits.
TEST_P(MaximisationOnRealScans, GainsEntropyAndConverges) {
  const Start& s = GetParam();
  AT_SHARED_DATA_OR_SKIP(scene, s.scene);
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(Explore(scene,
                    std::string("--mode max --steps 300 --up ") + s.up + " --start " + s.pose, out),
            0)
      << ReadAll(out + ".log");
  const nlohmann::json summary = nlohmann::json::parse(ReadAll(out + "/summary.json"));
  const double first = summary["statistics"]["entropy"]["first"],
               last = summary["statistics"]["entropy"]["last"];
  const std::string termination = summary["termination"];
  std::printf("%s (%s): %d steps, E %.3f -> %.3f bits, %s\n", s.name, s.pose,
              summary["steps"].get<int>(), first, last, termination.c_str());
  EXPECT_EQ(termination.rfind("converged", 0), 0u) << termination;
  EXPECT_GT(last, first + 0.15);
  Eigen::Vector3d up;
  ASSERT_EQ(std::sscanf(s.up, "%lf,%lf,%lf", &up.x(), &up.y(), &up.z()), 3);
  ExpectNoRoll(out + "/trajectory.tum", up.normalized());
}

INSTANTIATE_TEST_SUITE_P(
    Starts, MaximisationOnRealScans,
    ::testing::Values(Start{"kitchen_overview", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply",
                            "0,-1,0", "0,0,0.5,89,-28"},
                      Start{"kitchen_empty_view", "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply",
                            "0,-1,0", "1,0.5,1.5,89,-60"},
                      Start{"office_capture_pose", "indoor_office_kinect/office1_finite.ply",
                            "0,-1,0", "0,0,0,90,0"},
                      Start{"office_corner", "indoor_office_kinect/office1_finite.ply", "0,-1,0",
                            "-1,-0.5,0.5,80,-10"},
                      Start{"office_plain_wall", "indoor_office_kinect/office1_finite.ply",
                            "0,-1,0", "0,0,4.6,90,0"},
                      Start{"lion_front", "statue_lion_takanawa/lion_takanawa.ply", "0,0,1",
                            "-2.9,0,0,90,-5"},
                      Start{"lion_plain_gravel", "statue_lion_takanawa/lion_takanawa.ply", "0,0,1",
                            "-2.9,2.6,-1.5,90,-30"},
                      Start{"autzen_footbridge", "urban_autzen_trim/autzen_trim.las", "0,0,1",
                            "636500,849000,600,45,-30"},
                      Start{"autzen_street", "urban_autzen_trim/autzen_trim.las", "0,0,1",
                            "636600,849200,470,0,-20"}),
    [](const ::testing::TestParamInfo<Start>& p) { return std::string(p.param.name); });

// Sec. 3.4: a long alternate tour of the kitchen. Both phases appear several times, and the
// maxima it converges to lie in several distinct areas (more than 1 m apart).
TEST(AlternateOnRealScans, KitchenLongTourVisitsSeveralAreas) {
  AT_SHARED_DATA_OR_SKIP(scene, "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply");
  const std::string out = testing::MakeTempDir() + "/tour";
  ASSERT_EQ(Explore(scene, "--mode alternate --steps 2000 --up 0,-1,0 --start 0,0,0.5,89,-28", out),
            0)
      << ReadAll(out + ".log");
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
  const nlohmann::json summary = nlohmann::json::parse(ReadAll(out + "/summary.json"));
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
