#include "autotour/camera/intrinsics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

using testing::EigenNear;
using ::testing::HasSubstr;
using testing::kTolerance;

constexpr double kTol = kTolerance<double>;
constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// Calls f, expects an InputError, and returns it.
using testing::ExpectInputError;

TEST(Intrinsics, FromFovFollowsTheConvention) {
  const Intrinsics k = Intrinsics::FromFov(320, 240, 60.0);
  EXPECT_EQ(k.width, 320);
  EXPECT_EQ(k.height, 240);
  EXPECT_NEAR(k.fx, 160.0 / std::tan(30.0 * kRadPerDeg), kTol * k.fx);
  EXPECT_EQ(k.fy, k.fx);
  EXPECT_EQ(k.cx, 159.5);
  EXPECT_EQ(k.cy, 119.5);
  EXPECT_NEAR(k.HorizontalFovDeg(), 60.0, 1e-12);
  EXPECT_NEAR(k.VerticalFovDeg(), 2.0 * std::atan(120.0 / k.fy) / kRadPerDeg, 1e-12);
}

TEST(Intrinsics, DefaultIs320x240At60Degrees) {
  const Intrinsics d, k = Intrinsics::FromFov(320, 240, 60.0);
  EXPECT_EQ(d.width, k.width);
  EXPECT_EQ(d.height, k.height);
  EXPECT_NEAR(d.fx, k.fx, kTol * k.fx);
  EXPECT_NEAR(d.fy, k.fy, kTol * k.fy);
  EXPECT_EQ(d.cx, k.cx);
  EXPECT_EQ(d.cy, k.cy);
}

TEST(Intrinsics, ImageEdgesAreAtHalfTheFieldOfView) {
  // Pixel centres at integer coordinates: the image spans u in [-0.5, W - 0.5].
  const Intrinsics k = Intrinsics::FromFov(640, 480, 90.0);
  const double half = std::tan(45.0 * kRadPerDeg);
  EXPECT_NEAR(k.Project(Eigen::Vector3d(-half, 0, 1)).x(), -0.5, 1e-12);
  EXPECT_NEAR(k.Project(Eigen::Vector3d(half, 0, 1)).x(), 639.5, 1e-12);
  EXPECT_THAT(k.Project(Eigen::Vector3d(0, 0, 7)), EigenNear(Eigen::Vector2d(319.5, 239.5), kTol));
}

TEST(Intrinsics, ProjectFollowsEq10) {
  Intrinsics k;
  k.fx = 300;
  k.fy = 310;
  k.cx = 150;
  k.cy = 100;
  const Eigen::Vector3d x_in_cam(0.4, -0.3, 2.0);
  EXPECT_THAT(k.Project(x_in_cam),
              EigenNear(Eigen::Vector2d(300 * 0.2 + 150, 310 * -0.15 + 100), kTol));
  EXPECT_THAT(k.Normalize(210, 100 - 46.5), EigenNear(Eigen::Vector2d(0.2, -0.15), kTol));
}

TEST(Intrinsics, UnprojectInvertsProjectAndDepthIsZ) {
  const Intrinsics k = Intrinsics::FromFov(320, 240, 75.0);
  for (const auto& [u, v, depth] : {std::tuple{0.0, 0.0, 1.0}, std::tuple{319.0, 239.0, 12.5},
                                    std::tuple{100.25, 33.75, 0.01}}) {
    const Eigen::Vector3d x_in_cam = k.Unproject(u, v, depth);
    EXPECT_EQ(x_in_cam.z(), depth);
    EXPECT_THAT(k.Project(x_in_cam), EigenNear(Eigen::Vector2d(u, v), kTol));
  }
}

TEST(Intrinsics, FromFovRejectsBadInput) {
  for (double fov : {0.0, -10.0, 180.0, 200.0, std::numeric_limits<double>::quiet_NaN()}) {
    SCOPED_TRACE(fov);
    const InputError e = ExpectInputError([&] { Intrinsics::FromFov(320, 240, fov); });
    EXPECT_EQ(e.where(), "--fov");
  }
  EXPECT_EQ(ExpectInputError([] { Intrinsics::FromFov(0, 240, 60); }).where(), "--size");
  EXPECT_EQ(ExpectInputError([] { Intrinsics::FromFov(320, -1, 60); }).where(), "--size");
  EXPECT_EQ(ExpectInputError([] { Intrinsics::FromFov(kMaxImageSide + 1, 2, 60); }).where(),
            "--size");
  EXPECT_NO_THROW(Intrinsics::FromFov(1, 1, 179.0));
}

TEST(Intrinsics, CheckAcceptsGoodAndExplainsBad) {
  std::string why;
  EXPECT_TRUE(Intrinsics().Check(&why));
  EXPECT_TRUE(Intrinsics::FromFov(17, 3, 120).Check(nullptr));

  const auto bad = [](auto mutate, const char* expected) {
    Intrinsics k;
    mutate(k);
    std::string reason;
    EXPECT_FALSE(k.Check(&reason));
    EXPECT_THAT(reason, HasSubstr(expected));
    EXPECT_FALSE(k.Check(nullptr));
  };
  bad([](Intrinsics& k) { k.width = 0; }, "image size");
  bad([](Intrinsics& k) { k.height = kMaxImageSide + 1; }, "image size");
  bad([](Intrinsics& k) { k.fx = 0; }, "focal");
  bad([](Intrinsics& k) { k.fy = -3; }, "focal");
  bad([](Intrinsics& k) { k.fx = std::numeric_limits<double>::infinity(); }, "focal");
  bad([](Intrinsics& k) { k.fy = std::numeric_limits<double>::quiet_NaN(); }, "focal");
  bad([](Intrinsics& k) { k.cy = std::numeric_limits<double>::quiet_NaN(); }, "principal");
  bad([](Intrinsics& k) { k.cx = std::numeric_limits<double>::infinity(); }, "principal");
}

TEST(ParseSize, ParsesWidthAndHeight) {
  const ImageSize s = ParseSize("320x240");
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.height, 240);
  EXPECT_EQ(ParseSize("1x1").width, 1);
  EXPECT_EQ(ParseSize("16384x2").width, kMaxImageSide);
  EXPECT_EQ(ParseSize("0640x0480").height, 480);
}

TEST(ParseSize, RejectsMalformedSizes) {
  for (const char* text :
       {"", "320", "320x", "x240", "0x240", "320x0", "-320x240", "+320x240", "320x240x", "320X240",
        " 320x240", "320 x240", "32.5x240", "axb", "16385x2", "99999999999x2", "1e3x2"}) {
    SCOPED_TRACE(text);
    const InputError e = ExpectInputError([&] { ParseSize(text); });
    EXPECT_EQ(e.where(), "--size");
    EXPECT_THAT(e.message(), HasSubstr("WxH"));
  }
  EXPECT_EQ(ExpectInputError([] { ParseSize("bad", "--equirect-size"); }).where(),
            "--equirect-size");
}

TEST(ParseIntrinsics, ParsesFourNumbers) {
  const Intrinsics k = ParseIntrinsics("500,510.5,319.5, 239.5", ImageSize{640, 480});
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
  EXPECT_EQ(k.fx, 500.0);
  EXPECT_EQ(k.fy, 510.5);
  EXPECT_EQ(k.cx, 319.5);
  EXPECT_EQ(k.cy, 239.5);
  EXPECT_EQ(ParseIntrinsics("+2e2,2e2,-5,1e1", ImageSize{}).cx, -5.0);
}

TEST(ParseIntrinsics, RejectsBadLists) {
  for (const char* text :
       {"", "500,500,160", "500,500,160,120,1", "a,500,160,120", "500,,160,120", "500,500,160,120,",
        "0,500,160,120", "500,-1,160,120", "nan,500,160,120", "500,inf,160,120", "500,500,nan,1",
        "1e400,500,160,120", "500;500;160;120", "0x1f4,500,160,120"}) {
    SCOPED_TRACE(text);
    const InputError e = ExpectInputError([&] { ParseIntrinsics(text, ImageSize{}); });
    EXPECT_EQ(e.where(), "--intrinsics");
  }
}

TEST(ParseNumbers, ReturnsExactlyN) {
  const auto [a, b, c] = ParseNumbers<3>(" 1 ,\t-2.5,3e2", "--x");
  EXPECT_EQ(a, 1.0);
  EXPECT_EQ(b, -2.5);
  EXPECT_EQ(c, 300.0);
  EXPECT_THAT(ExpectInputError([] { ParseNumbers<2>("1,2,3", "--x"); }).message(),
              HasSubstr("3 values"));
  EXPECT_THAT(ExpectInputError([] { ParseNumbers<2>("1,x", "--x"); }).message(),
              HasSubstr("'x' is not a number"));
}

}  // namespace
}  // namespace autotour
