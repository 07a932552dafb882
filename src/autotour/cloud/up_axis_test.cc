#include "autotour/cloud/up_axis.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <sstream>
#include <string>

#include "autotour/synth/synthetic_scenes.h"

namespace autotour {
namespace {

double Degrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// The cloud moved by `r` (about the origin), in the local frame with the origin kept.
PointCloud Rotated(const PointCloud& in, const Eigen::Matrix3d& r) {
  PointCloud out;
  out.origin = Eigen::Vector3d::Zero();
  for (const Point& p : in.points) {
    const Eigen::Vector3d w = r * (in.origin + Eigen::Vector3d(p.x, p.y, p.z));
    Point q = p;
    q.x = static_cast<float>(w.x());
    q.y = static_cast<float>(w.y());
    q.z = static_cast<float>(w.z());
    out.points.push_back(q);
  }
  return out;
}

std::string ModesText(const UpEstimate& e) {
  std::ostringstream s;
  for (const UpMode& m : e.modes) {
    s << "\n  mode " << m.axis.transpose() << " support " << m.support << " floor " << m.low_plane
      << " opposite " << m.high_plane << " interior " << m.interior << " score " << m.score;
  }
  return s.str();
}

PointCloud Room(bool furniture = true) {
  synth::RoomOptions o;
  o.furniture = furniture;
  o.spacing = 0.04;
  return synth::MakeRoom(o);
}

// The furnished room (floor and ceiling, a table, a bookshelf) turned every way: up is the
// turned +Z, sign included (the table is nearer the floor than the ceiling).
TEST(EstimateUp, FindsTheFloorsNormalOfATurnedRoom) {
  const PointCloud room = Room();
  const Eigen::Matrix3d turns[] = {
      Eigen::Matrix3d::Identity(),
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),  // +Z -> -Y
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix(),      // upside down
      // The kitchen's frame: a camera's, tilted 28 degrees (up near -Y).
      Eigen::AngleAxisd(M_PI / 2 + 0.49, Eigen::Vector3d::UnitX()).toRotationMatrix()};
  for (const Eigen::Matrix3d& r : turns) {
    const UpEstimate e = EstimateUp(Rotated(room, r));
    ASSERT_TRUE(e.found);
    EXPECT_EQ(e.method, "planes");
    EXPECT_LT(Degrees(e.up, r * Eigen::Vector3d::UnitZ()), 3.0)
        << "turned +Z " << (r * Eigen::Vector3d::UnitZ()).transpose() << ", found "
        << e.up.transpose() << ModesText(e);
  }
}

// Without its ceiling the floor is the only plane at an end of the axis; a bare closed box (no
// furniture) gives the axis, its sign from the +Z convention. Turned arbitrarily, the furnished
// closed room is a close call between its floor and its longer walls (margin near 1, said), while
// without its ceiling the floor is clear.
TEST(EstimateUp, RoomWithoutCeilingAndBareBox) {
  PointCloud open = Room();
  PointCloud kept;
  for (const Point& p : open.points) {
    if (open.origin.z() + p.z < 2.7) kept.points.push_back(p);
  }
  kept.origin = open.origin;
  for (const Eigen::Matrix3d& r :
       {Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitX()).toRotationMatrix(),
        Eigen::AngleAxisd(-2.1, Eigen::Vector3d(-0.3, 1, 0.8).normalized()).toRotationMatrix()}) {
    const UpEstimate e = EstimateUp(Rotated(kept, r));
    ASSERT_TRUE(e.found);
    EXPECT_LT(Degrees(e.up, r * Eigen::Vector3d::UnitZ()), 3.0) << e.up.transpose() << ModesText(e);
    ASSERT_FALSE(e.modes.empty());
    EXPECT_GT(e.modes[0].low_plane, 2 * e.modes[0].high_plane);
    EXPECT_GT(e.margin, 1.5);
  }
  // The close call of the closed room turned the second way is reported as one (the log then
  // asks for --up).
  const UpEstimate closed = EstimateUp(Rotated(
      Room(),
      Eigen::AngleAxisd(-2.1, Eigen::Vector3d(-0.3, 1, 0.8).normalized()).toRotationMatrix()));
  EXPECT_LT(closed.margin, 1.25) << ModesText(closed);

  const UpEstimate bare = EstimateUp(Room(/*furniture=*/false));
  ASSERT_TRUE(bare.found);
  EXPECT_LT(Degrees(bare.up, Eigen::Vector3d::UnitZ()), 3.0) << bare.up.transpose();
}

// A single depth image in its camera's frame (z forward, y down, every point in a cone ahead of
// the origin): up is -Y, refined by the floor's normal.
TEST(EstimateUp, DepthViewIsYDown) {
  const PointCloud room = Room();
  // The camera at (1.0, 2.5, 1.4) looking along +X, tilted 15 degrees down: camera x = world -Y,
  // y = down, z = forward.
  const double tilt = 15.0 * M_PI / 180.0;
  const Eigen::Vector3d forward(std::cos(tilt), 0, -std::sin(tilt));
  const Eigen::Vector3d right(0, -1, 0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d cam_from_world;
  cam_from_world.row(0) = right;
  cam_from_world.row(1) = down;
  cam_from_world.row(2) = forward;
  const Eigen::Vector3d eye(1.0, 2.5, 1.4);
  PointCloud view;
  for (const Point& p : room.points) {
    const Eigen::Vector3d c = cam_from_world * (room.origin + Eigen::Vector3d(p.x, p.y, p.z) - eye);
    if (c.z() <= 0 || std::hypot(c.x(), c.y()) > std::tan(0.5) * c.z()) continue;
    Point q = p;
    q.x = static_cast<float>(c.x());
    q.y = static_cast<float>(c.y());
    q.z = static_cast<float>(c.z());
    view.points.push_back(q);
  }
  ASSERT_GT(view.size(), 10000u);
  const UpEstimate e = EstimateUp(view);
  ASSERT_TRUE(e.found);
  EXPECT_TRUE(e.depth_view);
  EXPECT_EQ(e.method, "depth view");
  EXPECT_LT(Degrees(e.up, cam_from_world * Eigen::Vector3d::UnitZ()), 3.0) << e.up.transpose();
  // The same points moved off the origin are not a depth view.
  EXPECT_FALSE(EstimateUp(Rotated(view, Eigen::Matrix3d::Identity() * -1.0)).depth_view);
}

// Points without planes (a random cube's inside) give no estimate.
TEST(EstimateUp, NoPlanesNoEstimate) {
  PointCloud noise;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 50000; ++i) noise.points.push_back({u(rng), u(rng), u(rng), 0, 0, 0, 0});
  const UpEstimate e = EstimateUp(noise);
  EXPECT_FALSE(e.found);
  EXPECT_EQ(e.up, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(EstimateUp(PointCloud{}).found, false);
}

TEST(UpOptions, Check) {
  std::string why;
  EXPECT_TRUE(UpOptions{}.Check(&why));
  UpOptions o;
  o.samples = 10;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("samples"), std::string::npos);
  o = {};
  o.planarity = 0.5;
  EXPECT_FALSE(o.Check(&why));
  o = {};
  o.mode_angle_deg = 60;
  EXPECT_FALSE(o.Check(&why));
}

}  // namespace
}  // namespace autotour
