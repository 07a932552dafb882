#include "autotour/tour/checkpoint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>

#include "autotour/core/error.h"
#include "autotour/tour/output_dir.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

TEST(Checkpoint, HexDoublesRoundTripBitForBit) {
  std::mt19937_64 rng(autotour::testing::kTestSeed);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0 / 3.0,
                                M_PI,
                                1e-300,
                                -1e300,
                                5e-324,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity()};
  for (int i = 0; i < 1000; ++i) values.push_back(u(rng) * std::pow(10.0, i % 40 - 20));
  for (double v : values) {
    const double back = ParseHexDouble(HexDouble(v), "test");
    EXPECT_TRUE(SameBits(v, back)) << HexDouble(v);
  }
  EXPECT_THROW(ParseHexDouble(nlohmann::json("0x1.8p+1garbage"), "test"), InputError);
  EXPECT_THROW(ParseHexDouble(nlohmann::json(1.5), "test"), InputError);
}

TEST(Checkpoint, JsonRoundTripKeepsEveryField) {
  Checkpoint c;
  c.explorer.next_step = 3;
  c.explorer.pose.eye = {1.0 / 3.0, -2.5, 1e-7};
  c.explorer.pose.pan = 7.123456789012345;
  c.explorer.pose.tilt = -0.3;
  c.explorer.stalls_in_a_row = 2;
  c.explorer.recovering_steps = 1;
  c.explorer.phase = control::Phase::kMin;
  c.explorer.phase_switches = 4;
  c.explorer.in_phase = 9;
  c.explorer.max_seen = 3.0000000000000004;
  c.explorer.left_at = 2.9;
  c.explorer.entropies = {1.1, 2.2, 3.3};
  c.explorer.flows = {0.1, 0.2};
  c.explorer.eyes = {{1, 2, 3}, {4, 5, 6.000000000000001}};
  c.explorer.angles = {{0.1, 0.2}};
  Pose5 sp;
  sp.eye = {0.5, 0.25, 1.0 / 7.0};
  sp.pan = 0.3;
  sp.tilt = -0.2;
  c.explorer.switch_poses = {sp};
  c.explorer.landmarks = {{7, 8, 1.0 / 9.0}};
  c.explorer.landmarks_total = 5;
  c.statistics.steps = 3;
  c.statistics.entropy_sum = 6.6;
  c.statistics.nearest_obstacle_min = std::numeric_limits<double>::infinity();
  c.statistics.last_phase = control::Phase::kMin;
  c.statistics.obstacles_max = 123456789012;
  RecentPose p;
  p.step = 2;
  p.cam_from_world.translation = {0.1, 0.2, 0.3};
  p.cam_from_world.rotation << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  c.recent = {p};
  c.control_seconds = 1.25;
  c.sessions = 2;
  c.options_hash = OptionsHash({{"a", 1}});
  c.scene = {{"points", 10}};
  // Through text, as on disk.
  const Checkpoint b =
      CheckpointFromJson(nlohmann::json::parse(CheckpointToJson(c).dump()), "test");
  EXPECT_EQ(b.explorer.next_step, 3);
  EXPECT_TRUE(SameBits(b.explorer.pose.eye.x(), 1.0 / 3.0));
  EXPECT_TRUE(SameBits(b.explorer.pose.pan, c.explorer.pose.pan));
  EXPECT_EQ(b.explorer.phase, control::Phase::kMin);
  EXPECT_EQ(b.explorer.in_phase, 9);
  EXPECT_TRUE(SameBits(b.explorer.max_seen, c.explorer.max_seen));
  EXPECT_EQ(b.explorer.entropies, c.explorer.entropies);
  EXPECT_EQ(b.explorer.flows, c.explorer.flows);
  ASSERT_EQ(b.explorer.eyes.size(), 2u);
  EXPECT_TRUE(SameBits(b.explorer.eyes[1].z(), 6.000000000000001));
  ASSERT_EQ(b.explorer.angles.size(), 1u);
  ASSERT_EQ(b.explorer.switch_poses.size(), 1u);
  EXPECT_TRUE(SameBits(b.explorer.switch_poses[0].eye.z(), 1.0 / 7.0));
  EXPECT_TRUE(SameBits(b.explorer.switch_poses[0].tilt, -0.2));
  ASSERT_EQ(b.explorer.landmarks.size(), 1u);
  EXPECT_TRUE(SameBits(b.explorer.landmarks[0].z(), 1.0 / 9.0));
  EXPECT_EQ(b.explorer.landmarks_total, 5);
  EXPECT_EQ(b.statistics.obstacles_max, 123456789012);
  EXPECT_TRUE(std::isinf(b.statistics.nearest_obstacle_min));
  ASSERT_EQ(b.recent.size(), 1u);
  EXPECT_EQ(b.recent[0].cam_from_world.rotation, p.cam_from_world.rotation);
  EXPECT_EQ(b.sessions, 2);
  EXPECT_EQ(b.options_hash, c.options_hash);
  // A step count that disagrees with the statistics is refused.
  nlohmann::json bad = CheckpointToJson(c);
  bad["next_step"] = 4;
  EXPECT_THROW(CheckpointFromJson(bad, "test"), InputError);
  EXPECT_THROW(CheckpointFromJson(nlohmann::json::object(), "test"), InputError);
}

TEST(Checkpoint, OptionsHashDependsOnEveryValue) {
  EXPECT_EQ(OptionsHash({{"flow", 3.0}}), OptionsHash({{"flow", 3.0}}));
  EXPECT_NE(OptionsHash({{"flow", 3.0}}), OptionsHash({{"flow", 3.0000001}}));
  EXPECT_EQ(OptionsHash({{"flow", 3.0}}).size(), 16u);
}

using autotour::testing::ReadFile;

TEST(TruncateToLines, KeepsWholeLinesAndCountsTheRest) {
  const std::string f = autotour::testing::WriteTempFile("lines.txt", "a\nbb\nccc\ndd");
  EXPECT_EQ(TruncateToLines(f, 2), 2);  // "ccc\n" and the partial "dd"
  EXPECT_EQ(ReadFile(f), "a\nbb\n");
  EXPECT_EQ(TruncateToLines(f, 2), 0);
  EXPECT_THROW(TruncateToLines(f, 3), InputError);
  EXPECT_EQ(TruncateToLines(f, 0), 2);
  EXPECT_EQ(ReadFile(f), "");
}

}  // namespace
}  // namespace autotour::tour
