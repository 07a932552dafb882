#include "autotour/tour/trajectory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "autotour/camera/pose5.h"
#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour::tour {
namespace {

using autotour::testing::EigenNear;

// Formatting keeps 6 decimals of position and 9 of the quaternion.
constexpr double kPrintedPosition = 1e-6;
constexpr double kPrintedRotation = 1e-8;

// Every up vector the conventions mention: +Z (default), a Y-down scan, up along X.
const std::vector<Eigen::Vector3d> kUps = {{0, 0, 1}, {0, -1, 0}, {1, 0, 0}, {0.3, -0.2, 0.9}};

TEST(Trajectory, RoundTripsThroughTheTextFormat) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto& rng = autotour::testing::TestRng();
  for (const Eigen::Vector3d& up : kUps) {
    const CameraFrame frame = CameraFrame::FromUp(up);
    for (int i = 0; i < 50; ++i) {
      Pose5 q;
      q.eye = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 100.0;
      q.pan = 4.0 * u(rng);
      q.tilt = 1.5 * u(rng);
      const Rigid3 cam_from_world = CamFromWorld(q, frame);
      const TumPose pose = TumPoseFromCamFromWorld(0.04 * i, cam_from_world);
      EXPECT_GE(pose.world_from_cam.w(), 0.0);
      // The camera centre is the eye; the quaternion's x axis is horizontal (no roll).
      EXPECT_THAT(pose.position, EigenNear(q.eye, 1e-12));
      const Eigen::Matrix3d R = pose.world_from_cam.toRotationMatrix();
      EXPECT_NEAR(R.col(0).dot(frame.up), 0.0, 1e-12);
      EXPECT_LE(R.col(1).dot(frame.up), 1e-12);  // y (down) never points up
      const TumPose parsed = ParseTumLine(FormatTumLine(pose), "test");
      EXPECT_NEAR(parsed.t, 0.04 * i, kPrintedPosition);
      EXPECT_THAT(parsed.position, EigenNear(q.eye, kPrintedPosition));
      const Rigid3 back = CamFromWorldFromTumPose(parsed);
      EXPECT_THAT(back.rotation, EigenNear(cam_from_world.rotation, kPrintedRotation));
      EXPECT_THAT(back.translation, EigenNear(cam_from_world.translation, 1e-5));
      const Pose5 q_back = FromCamFromWorld(back, frame);
      EXPECT_THAT(q_back.eye, EigenNear(q.eye, kPrintedPosition));
      EXPECT_NEAR(q_back.tilt, q.tilt, 1e-7);
      EXPECT_NEAR(std::remainder(q_back.pan - q.pan, 2 * std::numbers::pi), 0.0, 1e-7);
    }
  }
}

TEST(Trajectory, KinectIdentityCameraIsTheIdentityQuaternion) {
  // DESIGN.md: with --up 0,-1,0, --pose 0,0,0,90,0 is the identity camera of a Kinect frame.
  const CameraFrame frame = CameraFrame::FromUp({0, -1, 0});
  Pose5 q;
  q.pan = DegToRad(90.0);
  const TumPose pose = TumPoseFromCamFromWorld(0.0, CamFromWorld(q, frame));
  EXPECT_EQ(
      FormatTumLine(pose),
      "0.000000 0.000000 0.000000 0.000000 0.000000000 0.000000000 0.000000000 1.000000000\n");
}

TEST(Trajectory, ParseRejectsMalformedLines) {
  EXPECT_THROW(ParseTumLine("1 2 3", "f"), InputError);
  EXPECT_THROW(ParseTumLine("0 0 0 0 0 0 0 1 9", "f"), InputError);
  EXPECT_THROW(ParseTumLine("0 0 0 0 0 0 0 2", "f"), InputError);  // not unit
  EXPECT_THROW(ParseTumLine("0 0 0 0 x 0 0 1", "f"), InputError);
  EXPECT_NO_THROW(ParseTumLine("0 0 0 0 0 0 0 1\n", "f"));
}

TEST(Trajectory, ReadTumSkipsCommentsAndNamesTheLine) {
  const std::string f = autotour::testing::WriteTempFile(
      "t.tum", "# t tx ty tz qx qy qz qw\n0 1 2 3 0 0 0 1\n\n0.04 1 2 3 0 0 0 1\nbad\n");
  try {
    ReadTum(f);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), f + ":5");
  }
}

}  // namespace
}  // namespace autotour::tour
