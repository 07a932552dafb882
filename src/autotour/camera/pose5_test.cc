#include "autotour/camera/pose5.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

using testing::EigenNear;
using ::testing::HasSubstr;
using testing::kFiniteDiffStep;
using testing::kTolerance;
using testing::NumericJacobian;
using testing::TestRng;

using Matrix23 = Eigen::Matrix<double, 2, 3>;
using Matrix32 = Eigen::Matrix<double, 3, 2>;
using Matrix65 = Eigen::Matrix<double, 6, 5>;
using Matrix35 = Eigen::Matrix<double, 3, 5>;

constexpr double kPi = std::numbers::pi;
constexpr double kTol = kTolerance<double>;
// Central differences with step h = cbrt(eps) ~ 6e-6 on functions of unit scale (eye within 5
// units): truncation h^2 |f'''| / 6 and rounding eps |f| / h are both ~ 1e-10 at most.
constexpr double kFiniteDiffTol = 1e-8;

using testing::ExpectInputError;

double Uniform(double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(TestRng());
}

using testing::RandomUnitVector;
using testing::RandomVector;

Pose5 MakePose(const Eigen::Vector3d& eye, double pan_deg, double tilt_deg) {
  Pose5 q;
  q.eye = eye;
  q.pan = DegToRad(pan_deg);
  q.tilt = DegToRad(tilt_deg);
  return q;
}

Pose5 RandomPose(double max_tilt_deg = 89.0) {
  return MakePose(RandomVector(5.0), Uniform(-180, 180), Uniform(-max_tilt_deg, max_tilt_deg));
}

// The up vectors every pose test runs with: +Z (default), Y-down (Kinect/OpenCV scans), +X and
// -X (f0 falls back to +Y), and a random one.
std::vector<CameraFrame> TestFrames() {
  return {CameraFrame{}, CameraFrame::FromUp({0, -1, 0}), CameraFrame::FromUp({1, 0, 0}),
          CameraFrame::FromUp({-1, 0, 0}), CameraFrame::FromUp(RandomUnitVector())};
}

// The poses every Jacobian test runs with: at the origin with pan = tilt = 0 ("near zero"),
// pan = tilt = 0 away from the origin, generic, and tilt near +-89 degrees (near the singular
// +-90, see ClampTilt), plus random poses.
std::vector<Pose5> TestPoses() {
  std::vector<Pose5> poses = {
      MakePose(Eigen::Vector3d::Zero(), 0, 0), MakePose({1.5, -2.0, 0.7}, 0, 0),
      MakePose({0.3, 2.2, -1.1}, 37, -21),     MakePose({-2.0, 0.5, 3.0}, -130, 89),
      MakePose({4.0, -1.0, 0.2}, 75, -89),     MakePose({0.0, 0.0, 1.0}, 180, 88.9)};
  for (int i = 0; i < 5; ++i) poses.push_back(RandomPose());
  return poses;
}

std::string Describe(const Pose5& q, const CameraFrame& frame) {
  return "q = (" + std::to_string(q.eye.x()) + ", " + std::to_string(q.eye.y()) + ", " +
         std::to_string(q.eye.z()) + ", pan " + std::to_string(RadToDeg(q.pan)) + " deg, tilt " +
         std::to_string(RadToDeg(q.tilt)) + " deg), up = (" + std::to_string(frame.up.x()) + ", " +
         std::to_string(frame.up.y()) + ", " + std::to_string(frame.up.z()) + ")";
}

// --- The frame and the pose (DESIGN.md conventions) -------------------------------------------

TEST(CameraFrame, DefaultIsZUp) {
  const CameraFrame frame;
  EXPECT_THAT(frame.up, EigenNear(Eigen::Vector3d::UnitZ(), 0.0));
  EXPECT_THAT(frame.f0, EigenNear(Eigen::Vector3d::UnitX(), 0.0));
  EXPECT_THAT(frame.l0, EigenNear(Eigen::Vector3d::UnitY(), 0.0));
  const CameraFrame built = CameraFrame::FromUp({0, 0, 1});
  EXPECT_THAT(built.f0, EigenNear(frame.f0, 0.0));
  EXPECT_THAT(built.l0, EigenNear(frame.l0, 0.0));
}

TEST(CameraFrame, ReferenceForwardIsXProjectedOrYWhenUpIsX) {
  const CameraFrame ydown = CameraFrame::FromUp({0, -1, 0});
  EXPECT_THAT(ydown.f0, EigenNear(Eigen::Vector3d::UnitX(), kTol));
  EXPECT_THAT(ydown.l0, EigenNear(Eigen::Vector3d::UnitZ(), kTol));  // (0,-1,0) x (1,0,0)
  const CameraFrame xup = CameraFrame::FromUp({2, 0, 0});            // not unit: normalised
  EXPECT_THAT(xup.up, EigenNear(Eigen::Vector3d::UnitX(), kTol));
  EXPECT_THAT(xup.f0, EigenNear(Eigen::Vector3d::UnitY(), kTol));
  EXPECT_THAT(xup.l0, EigenNear(Eigen::Vector3d::UnitZ(), kTol));
  const CameraFrame tilted = CameraFrame::FromUp({1, 0, 1});
  EXPECT_THAT(tilted.f0, EigenNear(Eigen::Vector3d(1, 0, -1).normalized(), kTol));
}

TEST(CameraFrame, IsARightHandedOrthonormalBasis) {
  for (const CameraFrame& frame : TestFrames()) {
    Eigen::Matrix3d B;
    B << frame.f0, frame.l0, frame.up;
    EXPECT_THAT(B.transpose() * B, EigenNear(Eigen::Matrix3d::Identity(), kTol));
    EXPECT_NEAR(B.determinant(), 1.0, kTol);
  }
}

TEST(CameraFrame, RejectsZeroOrNonFiniteUp) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& up :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(nan, 0, 1), Eigen::Vector3d(0, inf, 0)}) {
    EXPECT_EQ(ExpectInputError([&] { CameraFrame::FromUp(up); }).where(), "--up");
  }
  EXPECT_EQ(ExpectInputError([] {
              CameraFrame::FromUp({0, 0, 0}, "config up");
            }).where(),
            "config up");
}

TEST(ParseUp, ParsesThreeNumbers) {
  EXPECT_THAT(ParseUp("0,-1,0").up, EigenNear(Eigen::Vector3d(0, -1, 0), 0.0));
  EXPECT_THAT(ParseUp("0,0,5").up, EigenNear(Eigen::Vector3d(0, 0, 1), 0.0));
  for (const char* text : {"0,0,0", "0,1", "0,1,0,0", "a,b,c", "0,nan,1"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(ExpectInputError([&] { ParseUp(text); }).where(), "--up");
  }
}

TEST(Pose5, KinectUpAndPan90IsTheIdentityCamera) {
  // DESIGN.md: with --up 0,-1,0, --pose 0,0,0,90,0 is the identity camera of a Kinect frame.
  const Pose5 q = ParsePose("0,0,0,90,0");
  const Rigid3 cam_from_world = CamFromWorld(q, CameraFrame::FromUp({0, -1, 0}));
  EXPECT_THAT(cam_from_world.rotation, EigenNear(Eigen::Matrix3d::Identity(), kTol));
  EXPECT_THAT(cam_from_world.translation, EigenNear(Eigen::Vector3d::Zero(), 0.0));
}

TEST(Pose5, AxesWithZUp) {
  const CameraFrame frame;
  // pan = tilt = 0: looking along +X, right = -Y, down = -Z.
  CameraAxes a = AxesInWorld(MakePose(Eigen::Vector3d::Zero(), 0, 0), frame);
  EXPECT_THAT(a.forward, EigenNear(Eigen::Vector3d(1, 0, 0), kTol));
  EXPECT_THAT(a.right, EigenNear(Eigen::Vector3d(0, -1, 0), kTol));
  EXPECT_THAT(a.down, EigenNear(Eigen::Vector3d(0, 0, -1), kTol));
  // Pan turns counter-clockwise about up: pan 90 looks along +Y.
  a = AxesInWorld(MakePose(Eigen::Vector3d::Zero(), 90, 0), frame);
  EXPECT_THAT(a.forward, EigenNear(Eigen::Vector3d(0, 1, 0), kTol));
  EXPECT_THAT(a.right, EigenNear(Eigen::Vector3d(1, 0, 0), kTol));
  // Tilt > 0 looks up.
  a = AxesInWorld(MakePose(Eigen::Vector3d::Zero(), 0, 30), frame);
  EXPECT_THAT(a.forward, EigenNear(Eigen::Vector3d(std::cos(kPi / 6), 0, 0.5), kTol));
  EXPECT_LT(a.down.z(), 0.0);
}

TEST(Pose5, RotationIsProperAndRollFree) {
  for (const CameraFrame& frame : TestFrames()) {
    for (int i = 0; i < 50; ++i) {
      const Pose5 q = RandomPose(i < 5 ? 89.999 : 89.0);
      SCOPED_TRACE(Describe(q, frame));
      const Rigid3 T = CamFromWorld(q, frame);
      const Eigen::Matrix3d& R = T.rotation;
      EXPECT_THAT(R * R.transpose(), EigenNear(Eigen::Matrix3d::Identity(), kTol));
      EXPECT_NEAR(R.determinant(), 1.0, kTol);
      // The camera x axis is horizontal (no roll) and the camera is upright (down . up <= 0).
      EXPECT_NEAR(R.row(0).dot(frame.up), 0.0, kTol);
      EXPECT_LE(R.row(1).dot(frame.up), 0.0);
      // The eye is the optical centre.
      EXPECT_THAT(T * q.eye, EigenNear(Eigen::Vector3d::Zero(), kTol));
    }
  }
}

TEST(Pose5, AxesFollowTheDesignFormulas) {
  // The closed-form right axis equals DESIGN.md's normalize(forward x up).
  for (const CameraFrame& frame : TestFrames()) {
    for (int i = 0; i < 20; ++i) {
      const Pose5 q = RandomPose();
      SCOPED_TRACE(Describe(q, frame));
      const CameraAxes a = AxesInWorld(q, frame);
      const Eigen::Vector3d forward =
          std::cos(q.tilt) * (std::cos(q.pan) * frame.f0 + std::sin(q.pan) * frame.l0) +
          std::sin(q.tilt) * frame.up;
      EXPECT_THAT(a.forward, EigenNear(forward, kTol));
      // normalize() divides by |cos(tilt)| >= sin(1 deg): rounding grows by up to ~60.
      EXPECT_THAT(a.right,
                  EigenNear(Eigen::Vector3d(forward.cross(frame.up).normalized()), 100 * kTol));
      EXPECT_THAT(a.down, EigenNear(Eigen::Vector3d(a.forward.cross(a.right)), kTol));
      const Rigid3 T = CamFromWorld(q, frame);
      EXPECT_THAT(Eigen::Vector3d(T.rotation.row(0)), EigenNear(a.right, 0.0));
      EXPECT_THAT(Eigen::Vector3d(T.rotation.row(1)), EigenNear(a.down, 0.0));
      EXPECT_THAT(Eigen::Vector3d(T.rotation.row(2)), EigenNear(a.forward, 0.0));
      EXPECT_THAT(T.translation, EigenNear(Eigen::Vector3d(-(T.rotation * q.eye)), 0.0));
    }
  }
}

TEST(Pose5, TiltPast90FoldsOntoPanPlus180) {
  // Documented in ClampTilt: (pan, 90 + e) is the same camera as (pan + 180, 90 - e).
  for (const CameraFrame& frame : TestFrames()) {
    const Rigid3 past = CamFromWorld(MakePose({1, 2, 3}, 30, 95), frame);
    const Rigid3 folded = CamFromWorld(MakePose({1, 2, 3}, 210, 85), frame);
    EXPECT_THAT(past.ToMatrix(), EigenNear(folded.ToMatrix(), 1e-14));
  }
}

TEST(Pose5, FromCamFromWorldInvertsCamFromWorld) {
  for (const CameraFrame& frame : TestFrames()) {
    for (int i = 0; i < 30; ++i) {
      const Pose5 q = RandomPose(89.9);
      SCOPED_TRACE(Describe(q, frame));
      const Pose5 back = FromCamFromWorld(CamFromWorld(q, frame), frame);
      EXPECT_THAT(back.ToVector(), EigenNear(q.ToVector(), 1e-12));
    }
  }
}

TEST(Pose5, FromCamFromWorldLookingStraightUp) {
  // forward exactly parallel to up: the pan comes from the right axis.
  const CameraFrame frame;
  Rigid3 T;
  const double pan = DegToRad(30);
  const Eigen::Vector3d right(std::sin(pan), -std::cos(pan), 0.0), forward(0, 0, 1);
  T.rotation.row(0) = right.transpose();
  T.rotation.row(1) = forward.cross(right).transpose();
  T.rotation.row(2) = forward.transpose();
  const Pose5 q = FromCamFromWorld(T, frame);
  EXPECT_NEAR(q.tilt, kPi / 2, kTol);
  EXPECT_NEAR(q.pan, pan, kTol);
}

TEST(Pose5, FromCamFromWorldDropsRoll) {
  const CameraFrame frame;
  const Pose5 q = MakePose({1, 2, 3}, 40, 20);
  const Rigid3 rolled =
      Rigid3::Exp((Vector6d() << 0, 0, 0, 0, 0, 0.3).finished()) * CamFromWorld(q, frame);
  EXPECT_THAT(FromCamFromWorld(rolled, frame).ToVector(), EigenNear(q.ToVector(), 1e-12));
}

TEST(Pose5, VectorAndAddition) {
  const Pose5 q = MakePose({1, 2, 3}, 10, 20);
  EXPECT_THAT(q.ToVector(),
              EigenNear((Vector5d() << 1, 2, 3, DegToRad(10), DegToRad(20)).finished(), 0.0));
  EXPECT_THAT(Pose5::FromVector(q.ToVector()).ToVector(), EigenNear(q.ToVector(), 0.0));
  const Vector5d dq = (Vector5d() << 0.5, -1, 2, 0.1, -0.2).finished();
  EXPECT_THAT((q + dq).ToVector(), EigenNear(Vector5d(q.ToVector() + dq), 0.0));
}

TEST(ParsePose, DegreesOnTheCommandLineRadiansInside) {
  const Pose5 q = ParsePose("1.5,-2,3e1, 90,-45");
  EXPECT_THAT(q.eye, EigenNear(Eigen::Vector3d(1.5, -2, 30), 0.0));
  EXPECT_NEAR(q.pan, kPi / 2, kTol);
  EXPECT_NEAR(q.tilt, -kPi / 4, kTol);
  EXPECT_NEAR(ParsePose("0,0,0,-540,89.99").pan, -3 * kPi, kTol);  // pan is not wrapped
}

TEST(ParsePose, RejectsBadPoses) {
  for (const char* text : {"", "1,2,3,4", "1,2,3,4,5,6", "1,2,x,4,5", "1,2,3,4,90", "1,2,3,4,-90",
                           "1,2,3,4,120", "1,2,3,inf,0", "nan,0,0,0,0"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(ExpectInputError([&] { ParsePose(text); }).where(), "--pose");
  }
  EXPECT_THAT(ExpectInputError([] { ParsePose("0,0,0,0,90"); }).message(), HasSubstr("tilt"));
  EXPECT_EQ(ExpectInputError([] { ParsePose("0", "--start"); }).where(), "--start");
}

TEST(ClampTilt, LimitsTiltToTheMargin) {
  const Pose5 q = MakePose({1, 2, 3}, 10, 89.5);
  const Pose5 clamped = ClampTilt(q);
  EXPECT_NEAR(clamped.tilt, DegToRad(89.0), kTol);
  EXPECT_EQ(clamped.pan, q.pan);
  EXPECT_THAT(clamped.eye, EigenNear(q.eye, 0.0));
  EXPECT_NEAR(ClampTilt(MakePose({0, 0, 0}, 0, -100)).tilt, DegToRad(-89.0), kTol);
  EXPECT_NEAR(ClampTilt(MakePose({0, 0, 0}, 0, 95), DegToRad(10)).tilt, DegToRad(80.0), kTol);
  const Pose5 inside = MakePose({0, 0, 0}, 0, 45);
  EXPECT_EQ(ClampTilt(inside).tilt, inside.tilt);
}

TEST(ClampTilt, RejectsBadMargins) {
  for (double margin : {0.0, -0.1, kPi / 2, 2.0, std::numeric_limits<double>::quiet_NaN()}) {
    SCOPED_TRACE(margin);
    EXPECT_EQ(ExpectInputError([&] { ClampTilt(Pose5{}, margin); }).where(), "tilt_margin");
  }
}

// --- The robot Jacobian (paper Eq. 21) ---------------------------------------------------------

TEST(CameraTwistFromQDot, MatchesFiniteDiffOfThePose) {
  // The documented relation: CamFromWorld(q + dq) = Exp(J dq)^-1 CamFromWorld(q) + O(|dq|^2),
  // i.e. J = d/d(dq) Log(CamFromWorld(q) CamFromWorld(q + dq)^-1) at dq = 0.
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      const Rigid3 cam_from_world = CamFromWorld(q, frame);
      const auto f = [&](const Eigen::VectorXd& dq) -> Eigen::VectorXd {
        return (cam_from_world * CamFromWorld(q + Vector5d(dq), frame).Inverse()).Log();
      };
      EXPECT_THAT(CameraTwistFromQDot(q, frame),
                  EigenNear(NumericJacobian(f, Eigen::VectorXd::Zero(5)), kFiniteDiffTol));
    }
  }
}

TEST(CameraTwistFromQDot, PointVelocityMatchesFiniteDiff) {
  // A static world point moves in the camera frame as d(x_in_cam)/dt = -v - w x x_in_cam, so
  // d(x_in_cam)/dq = [-I, [x_in_cam]x] J: the convention of the interaction matrix L_x.
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      const Eigen::Vector3d x_in_world = RandomVector(6.0);
      const Eigen::Vector3d x_in_cam = CamFromWorld(q, frame) * x_in_world;
      const Matrix65 J = CameraTwistFromQDot(q, frame);
      // [-I, [x]x] J, written blockwise.
      const Matrix35 dx_dq = -J.topRows<3>() + Hat(x_in_cam) * J.bottomRows<3>();
      const auto f = [&](const Eigen::VectorXd& qv) -> Eigen::VectorXd {
        return CamFromWorld(Pose5::FromVector(qv), frame) * x_in_world;
      };
      EXPECT_THAT(dx_dq, EigenNear(NumericJacobian(f, q.ToVector()), kFiniteDiffTol));
    }
  }
}

TEST(CameraTwistFromQDot, IsEq21) {
  // cJc = cVw wJw with cVw the velocity twist matrix of cam_from_world.
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      const Matrix6d cVw = CamFromWorld(q, frame).VelocityTwistMatrix();
      EXPECT_THAT(CameraTwistFromQDot(q, frame),
                  EigenNear(Matrix65(cVw * WorldTwistFromQDot(q, frame)), 1e-13));
    }
  }
}

TEST(WorldTwistFromQDot, MatchesFiniteDiffOfThePose) {
  // The world-frame (spatial) twist: world_from_cam(q + dq) = Exp(wJw dq) world_from_cam(q).
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      const Rigid3 cam_from_world = CamFromWorld(q, frame);
      const auto f = [&](const Eigen::VectorXd& dq) -> Eigen::VectorXd {
        return (CamFromWorld(q + Vector5d(dq), frame).Inverse() * cam_from_world).Log();
      };
      EXPECT_THAT(WorldTwistFromQDot(q, frame),
                  EigenNear(NumericJacobian(f, Eigen::VectorXd::Zero(5)), kFiniteDiffTol));
    }
  }
}

TEST(CameraTwistFromQDot, ClosedFormColumns) {
  // v = R dt; pan turns about up = (0, -cos t, sin t) in the camera; tilt about camera +x.
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      const Eigen::Matrix<double, 6, 5> J = CameraTwistFromQDot(q, frame);
      EXPECT_THAT(Eigen::Matrix3d(J.topLeftCorner<3, 3>()),
                  EigenNear(CamFromWorld(q, frame).rotation, 0.0));
      EXPECT_THAT(Matrix32(J.topRightCorner<3, 2>()), EigenNear(Matrix32::Zero(), 0.0));
      EXPECT_THAT(Eigen::Matrix3d(J.bottomLeftCorner<3, 3>()),
                  EigenNear(Eigen::Matrix3d::Zero(), 0.0));
      EXPECT_THAT(Eigen::Vector3d(J.block<3, 1>(3, 3)),
                  EigenNear(Eigen::Vector3d(0, -std::cos(q.tilt), std::sin(q.tilt)), kTol));
      EXPECT_THAT(Eigen::Vector3d(J.block<3, 1>(3, 4)), EigenNear(Eigen::Vector3d(1, 0, 0), kTol));
    }
  }
}

// --- Interaction matrices (paper Eq. 9-10) -----------------------------------------------------

// Normalised coordinates of the point x_in_cam seen by the camera moved by twist xi (unit time):
// new_cam_from_old = Exp(xi)^-1.
Eigen::VectorXd MovedXY(const Eigen::Vector3d& x_in_cam, const Eigen::VectorXd& xi) {
  const Eigen::Vector3d moved = Rigid3::Exp(Vector6d(xi)).Inverse() * x_in_cam;
  return Eigen::Vector2d(moved.x() / moved.z(), moved.y() / moved.z());
}

struct ImagePoint {
  double x, y, Z;
};

TEST(InteractionMatrixXY, MatchesFiniteDiff) {
  // Generic points, near the image centre, at a wide angle, and at small depth.
  for (const ImagePoint& p : std::vector<ImagePoint>{{0.3, -0.2, 2.5},
                                                     {0.0, 0.0, 1.0},
                                                     {1e-6, -1e-6, 3.0},
                                                     {-0.9, 0.7, 0.4},
                                                     {0.2, 0.1, 1e-2},
                                                     {-0.1, 0.3, 1e-3}}) {
    SCOPED_TRACE(::testing::Message() << "x " << p.x << " y " << p.y << " Z " << p.Z);
    const Eigen::Vector3d x_in_cam(p.x * p.Z, p.y * p.Z, p.Z);
    const auto f = [&](const Eigen::VectorXd& xi) { return MovedXY(x_in_cam, xi); };
    // The step scales with the depth so that h/Z stays small (the function's scale is Z).
    const double h = kFiniteDiffStep<double> * std::min(1.0, p.Z);
    const Eigen::MatrixXd numeric = NumericJacobian(f, Eigen::VectorXd::Zero(6), h);
    EXPECT_THAT(InteractionMatrixXY(p.x, p.y, p.Z), EigenNear(numeric, kFiniteDiffTol));
  }
}

TEST(InteractionMatrixXY, AtInfinityOnlyRotationsMoveThePoint) {
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Matrix<double, 2, 6> L = InteractionMatrixXY(0.4, -0.3, inf);
  EXPECT_TRUE(L.allFinite());
  EXPECT_THAT(Matrix23(L.leftCols<3>()), EigenNear(Matrix23::Zero(), 0.0));
  // A direction (point at infinity) is only rotated by the camera motion.
  const Eigen::Vector3d direction(0.4, -0.3, 1.0);
  const auto f = [&](const Eigen::VectorXd& xi) -> Eigen::VectorXd {
    const Eigen::Vector3d moved = Rigid3::Exp(Vector6d(xi)).Inverse().rotation * direction;
    return Eigen::Vector2d(moved.x() / moved.z(), moved.y() / moved.z());
  };
  EXPECT_THAT(L, EigenNear(NumericJacobian(f, Eigen::VectorXd::Zero(6)), kFiniteDiffTol));
  // The rotational columns do not depend on the depth.
  EXPECT_THAT(Matrix23(L.rightCols<3>()),
              EigenNear(Matrix23(InteractionMatrixXY(0.4, -0.3, 2).rightCols<3>()), 0.0));
}

TEST(InteractionMatrixXY, RejectsNonPositiveDepth) {
  EXPECT_THROW(InteractionMatrixXY(0, 0, 0.0), InternalError);
  EXPECT_THROW(InteractionMatrixXY(0, 0, -1.0), InternalError);
  EXPECT_THROW(InteractionMatrixXY(0, 0, std::numeric_limits<double>::quiet_NaN()), InternalError);
}

TEST(InteractionMatrixUV, MatchesFiniteDiffInPixels) {
  Intrinsics k = Intrinsics::FromFov(320, 240, 60);
  k.fy *= 1.1;  // non-square pixels and an off-centre principal point: Eq. 10 in full
  k.cx += 3.0;
  for (const ImagePoint& p : std::vector<ImagePoint>{
           {12.0, 200.0, 3.0}, {k.cx, k.cy, 1.0}, {300.0, 5.0, 0.05}, {160.0, 120.0, 40.0}}) {
    SCOPED_TRACE(::testing::Message() << "u " << p.x << " v " << p.y << " Z " << p.Z);
    const Eigen::Vector3d x_in_cam = k.Unproject(p.x, p.y, p.Z);
    const auto f = [&](const Eigen::VectorXd& xi) -> Eigen::VectorXd {
      return k.Project(Rigid3::Exp(Vector6d(xi)).Inverse() * x_in_cam);
    };
    const double h = kFiniteDiffStep<double> * std::min(1.0, p.Z);
    // Pixels: the function's scale is fx ~ 280, so the relative tolerance is kept.
    EXPECT_THAT(InteractionMatrixUV(k, p.x, p.y, p.Z),
                EigenNear(NumericJacobian(f, Eigen::VectorXd::Zero(6), h), kFiniteDiffTol));
    Eigen::Matrix<double, 2, 6> expected =
        InteractionMatrixXY((p.x - k.cx) / k.fx, (p.y - k.cy) / k.fy, p.Z);
    expected.row(0) *= k.fx;
    expected.row(1) *= k.fy;
    EXPECT_THAT(InteractionMatrixUV(k, p.x, p.y, p.Z), EigenNear(expected, 0.0));
  }
}

TEST(InteractionMatrixUV, ChainRuleThroughTheRobotJacobian) {
  // The controller's chain rule (paper Eq. 23): du/dq = L_u cJc, checked end to end against
  // finite differences of the projection of a world point under CamFromWorld(q).
  const Intrinsics k = Intrinsics::FromFov(320, 240, 70);
  for (const CameraFrame& frame : TestFrames()) {
    for (const Pose5& q : TestPoses()) {
      SCOPED_TRACE(Describe(q, frame));
      // A world point in front of the camera, seen at a random pixel at depth 0.5 to 8.
      const Eigen::Vector3d x_in_cam =
          k.Unproject(Uniform(0, k.width - 1), Uniform(0, k.height - 1), Uniform(0.5, 8.0));
      const Eigen::Vector3d x_in_world = CamFromWorld(q, frame).Inverse() * x_in_cam;
      const Eigen::Vector2d uv = k.Project(x_in_cam);
      const auto f = [&](const Eigen::VectorXd& qv) -> Eigen::VectorXd {
        return k.Project(CamFromWorld(Pose5::FromVector(qv), frame) * x_in_world);
      };
      const Eigen::Matrix<double, 2, 5> J_uv_q =
          InteractionMatrixUV(k, uv.x(), uv.y(), x_in_cam.z()) * CameraTwistFromQDot(q, frame);
      EXPECT_THAT(J_uv_q, EigenNear(NumericJacobian(f, q.ToVector()), kFiniteDiffTol));
    }
  }
}

TEST(PoseFromDegrees, IsParsePoseWithoutTheText) {
  const Pose5 q = PoseFromDegrees(1.0, 2.0, 3.0, 90.0, -30.0, "pose");
  const Pose5 p = ParsePose("1,2,3,90,-30");
  EXPECT_EQ(q.eye, p.eye);
  EXPECT_DOUBLE_EQ(q.pan, p.pan);
  EXPECT_DOUBLE_EQ(q.tilt, p.tilt);
  EXPECT_THROW(PoseFromDegrees(std::nan(""), 0, 0, 0, 0, "pose"), InputError);
  EXPECT_THROW(PoseFromDegrees(0, 0, 0, 0, 90.0, "pose"), InputError);
}

}  // namespace
}  // namespace autotour
