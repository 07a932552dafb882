#include "autotour/features/obstacle.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spatial_grid.h"
#include "autotour/core/error.h"
#include "autotour/io/read_scan.h"
#include "autotour/synth/synthetic_scenes.h"
#include "tests/test_utils.h"

namespace autotour::features {
namespace {

using testing::EigenNear;

// Central differences of O: step and relative tolerance. With a 1e-6 step the truncation error
// h^2 O'''/6 stays below 1e-8 of the gradient for obstacles down to 1 cm away, rounding eps O / h
// below 1e-9 of it.
constexpr double kFdStep = 1e-6;
constexpr double kFdTolerance = 1e-7;

const synth::Texture kGrey = synth::Solid(synth::Rgb(0.5f, 0.5f, 0.5f));

// A camera at `eye` (world) with an arbitrary rotation (rotation vector w, radians).
Rigid3 CameraAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& w) {
  Rigid3 t;
  t.rotation = SO3Exp(w);
  t.translation = -t.rotation * eye;
  return t;
}

Eigen::Vector3d EyeOf(const Rigid3& cam_from_world) {
  return -cam_from_world.rotation.transpose() * cam_from_world.translation;
}

// The camera moved by the twist xi (camera/se3.h): new_cam_from_world = Exp(xi)^-1 old.
Rigid3 Moved(const Rigid3& cam_from_world, const Vector6d& xi) {
  return Rigid3::Exp(xi).Inverse() * cam_from_world;
}

// A pillar (axis +Z through the origin, radius 0.26 m, 3 m tall) on a 4 x 4 m floor.
PointCloud PillarScene(double spacing, bool floor = true) {
  PointCloud cloud;
  synth::AddCylinder({0, 0, 0}, 0.26, 3.0, spacing, kGrey, 11, &cloud);
  if (floor) {
    synth::AddRectangle({-2, -2, 0}, Eigen::Vector3d::UnitX(), 4.0, Eigen::Vector3d::UnitY(), 4.0,
                        spacing, kGrey, 12, &cloud);
  }
  return cloud;
}

// A 2 x 2 m wall in the plane x = 0 (y in [-1, 1], z in [0, 2]).
PointCloud Wall(double spacing) {
  PointCloud cloud;
  synth::AddRectangle({0, -1, 0}, Eigen::Vector3d::UnitY(), 2.0, Eigen::Vector3d::UnitZ(), 2.0,
                      spacing, kGrey, 13, &cloud);
  return cloud;
}

// A pose near `cam_from_world` at which no obstacle crosses the radius sphere within the finite
// difference steps (the hard cut-off of Eq. 3 makes O jump there), found by small deterministic
// nudges of the eye.
Rigid3 StablePose(const ObstacleField& field, Rigid3 t, double step) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const std::int64_t n = field.Evaluate(t).voxels;
    bool stable = true;
    for (int j = 0; j < 6 && stable; ++j) {
      for (const double sign : {-1.0, 1.0}) {
        Vector6d xi = Vector6d::Zero();
        xi[j] = sign * step;
        stable = stable && field.Evaluate(Moved(t, xi)).voxels == n;
      }
    }
    if (stable) return t;
    t.translation += Eigen::Vector3d(1.3e-4, -0.7e-4, 0.4e-4);
  }
  ADD_FAILURE() << "no stable pose found";
  return t;
}

// grad6 against central differences of O under the twist convention, grad_eye against central
// differences over the eye position, and their relation grad_eye = R^T grad6.head(3).
void ExpectGradientsMatchFiniteDiff(const ObstacleField& field, const Rigid3& pose,
                                    double step = kFdStep, double tolerance = kFdTolerance) {
  const Rigid3 t = StablePose(field, pose, step);
  const ObstacleCost c = field.Evaluate(t);
  const Eigen::MatrixXd J6 = testing::NumericJacobian(
      [&](const Eigen::VectorXd& xi) {
        return Eigen::VectorXd::Constant(1, field.Evaluate(Moved(t, xi)).cost);
      },
      Eigen::VectorXd::Zero(6), step);
  EXPECT_THAT(Eigen::VectorXd(J6.transpose()), EigenNear(Eigen::VectorXd(c.grad6), tolerance))
      << "O = " << c.cost << ", obstacles " << c.voxels;
  EXPECT_EQ(c.grad6.tail<3>(), Eigen::Vector3d::Zero());
  const Eigen::Vector3d eye = EyeOf(t);
  const Eigen::MatrixXd Je = testing::NumericJacobian(
      [&](const Eigen::VectorXd& e) {
        Rigid3 moved = t;
        moved.translation = -t.rotation * Eigen::Vector3d(e);
        return Eigen::VectorXd::Constant(1, field.Evaluate(moved).cost);
      },
      eye, step);
  EXPECT_THAT(Eigen::VectorXd(Je.transpose()),
              EigenNear(Eigen::VectorXd(c.grad_eye_in_world), tolerance));
  EXPECT_THAT(Eigen::VectorXd(t.rotation.transpose() * c.grad6.head<3>()),
              EigenNear(Eigen::VectorXd(c.grad_eye_in_world), 1e3 * testing::kTolerance<double>));
}

TEST(ObstacleOptions, Check) {
  std::string why;
  EXPECT_TRUE(ObstacleOptions{}.Check(&why));
  ObstacleOptions o;
  o.radius = 0.0;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("radius"), std::string::npos);
  o = {};
  o.radius = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.Check(nullptr));
  o = {};
  o.voxel = -0.01;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("voxel"), std::string::npos);
  const PointCloud cloud = Wall(0.05);
  EXPECT_THROW(ObstacleField(cloud, o), InputError);
}

TEST(ObstacleField, SinglePointClosedForm) {
  // One obstacle 0.4 m from the eye: O = 1/(2 0.16) = 3.125, dO/d(eye) = (p - eye)/d^4, in a
  // georeferenced-like cloud (origin at 10^3: world coordinates round at ~1e-13, hence the
  // relative tolerance 1e-10 and the finite-difference step 1e-5).
  PointCloud cloud;
  cloud.origin = Eigen::Vector3d(1000.0, -2000.0, 5.0);
  cloud.points.push_back(Point{0.25f, 0.125f, 0.0f, 0, 0, 0, 0});
  const Eigen::Vector3d p = cloud.WorldPosition(0);
  const Eigen::Vector3d dir = Eigen::Vector3d(0.48, 0.6, 0.64);  // unit
  const Eigen::Vector3d eye = p - 0.4 * dir;
  const Rigid3 t = CameraAt(eye, Eigen::Vector3d(0.3, -1.1, 0.7));
  for (const double voxel : {0.0, 0.05}) {
    ObstacleOptions o;
    o.voxel = voxel;
    const ObstacleField field(cloud, o);
    const ObstacleCost c = field.Evaluate(t);
    EXPECT_NEAR(c.cost, 3.125, 3.125 * 1e-10);
    EXPECT_THAT(Eigen::VectorXd(c.grad_eye_in_world),
                EigenNear(Eigen::VectorXd(0.4 * dir / std::pow(0.4, 4)), 1e-10));
    EXPECT_THAT(Eigen::VectorXd(c.grad6.head<3>()),
                EigenNear(Eigen::VectorXd(t * p / std::pow(0.4, 4)), 1e-10));  // cP / d^4
    EXPECT_EQ(c.points, 1);
    EXPECT_EQ(c.voxels, 1);
    EXPECT_NEAR(c.nearest, 0.4, 1e-10);
    ExpectGradientsMatchFiniteDiff(field, t, 1e-5, 1e-6);
  }
}

TEST(ObstacleField, NoObstacleGivesZero) {
  const PointCloud cloud = PillarScene(0.05);
  const PointCloud empty;
  for (const double voxel : {0.0, 0.05}) {
    ObstacleOptions o;
    o.voxel = voxel;
    for (const PointCloud* scene : {&cloud, &empty}) {
      const ObstacleField field(*scene, o);
      const ObstacleCost c = field.Evaluate(CameraAt({1.5, 1.2, 1.6}, {0.1, 0.2, 0.3}));
      EXPECT_EQ(c.cost, 0.0);
      EXPECT_EQ(c.grad6, Vector6d::Zero());
      EXPECT_EQ(c.grad_eye_in_world, Eigen::Vector3d::Zero());
      EXPECT_EQ(c.points, 0);
      EXPECT_EQ(c.voxels, 0);
      EXPECT_EQ(c.nearest, o.radius);
    }
  }
}

TEST(ObstacleField, GradientMatchesFiniteDiffAtGenericPoses) {
  const PointCloud cloud = PillarScene(0.02);
  for (const double voxel : {0.05, 0.0}) {
    ObstacleOptions o;
    o.voxel = voxel;
    const ObstacleField field(cloud, o);
    ExpectGradientsMatchFiniteDiff(field, CameraAt({0.55, 0.31, 0.62}, {0.2, -0.4, 1.3}));
    ExpectGradientsMatchFiniteDiff(field, CameraAt({-0.2, 0.8, 0.45}, {-1.0, 0.5, 0.1}));
    // A roll-free camera from the 5-DOF pose, as the controller builds it.
    ExpectGradientsMatchFiniteDiff(
        field, CamFromWorld(Pose5{{0.7, -0.45, 0.5}, DegToRad(150.0), DegToRad(-10.0)}, {}));
  }
}

TEST(ObstacleField, GradientMatchesFiniteDiffNearASurface) {
  const PointCloud cloud = PillarScene(0.02);
  for (const double voxel : {0.05, 0.0}) {
    ObstacleOptions o;
    o.voxel = voxel;
    const ObstacleField field(cloud, o);
    // 3 cm from the pillar's surface, 2 cm above the floor, and both.
    ExpectGradientsMatchFiniteDiff(field, CameraAt({0.29 * 0.6, 0.29 * 0.8, 1.2}, {0.3, 0.2, 0.1}));
    ExpectGradientsMatchFiniteDiff(field, CameraAt({1.1, -0.7, 0.02}, {1.2, 0.0, -0.4}));
    ExpectGradientsMatchFiniteDiff(field, CameraAt({0.0, -0.3, 0.03}, {0.0, 0.9, 0.0}));
    // Towards a plane the cost grows like pi rho ln(r / D) (continuum limit of Eq. 3), the
    // gradient like pi rho / D: from 10 cm to 2 cm, O x1.6-1.7 and |dO/d eye| x2.8 (x5 in the
    // continuum; 2 cm is the sampling step).
    const ObstacleCost far = field.Evaluate(CameraAt({1.1, -0.7, 0.10}, {0, 0, 0}));
    const ObstacleCost near = field.Evaluate(CameraAt({1.1, -0.7, 0.02}, {0, 0, 0}));
    EXPECT_GT(near.cost, 1.5 * far.cost);
    EXPECT_GT(near.grad_eye_in_world.norm(), 2.0 * far.grad_eye_in_world.norm());
    EXPECT_LT(near.grad_eye_in_world.z(), 0.0);  // dO/dz < 0: up, away from the floor, is down O
  }
}

TEST(ObstacleField, CostTendsToInfinityAtTheObstacles) {
  // A 1 cm lattice on the plane z = 0, x and y at 0.005 + 0.01 i, and an anchor point at the
  // origin so that the voxels are [0.05 i, 0.05 (i + 1)): each holds 25 points whose centroid is
  // the voxel's centre. Approaching the point (0.475, 0.525, 0), a raw point and a voxel centroid,
  // the cost grows like 1/(2 D^2) without bound, the rest of the plane adding a bounded amount
  // (~pi rho ln(r / spacing): 1.5e5 raw at 10^4 points / m^2, 4e3 voxelised).
  PointCloud cloud;
  cloud.points.push_back(Point{0.0f, 0.0f, 0.0f, 0, 0, 0, 0});
  for (int j = 0; j < 100; ++j)
    for (int i = 0; i < 100; ++i)
      cloud.points.push_back(Point{0.005f + 0.01f * i, 0.005f + 0.01f * j, 0.0f, 0, 0, 0, 0});
  for (const double voxel : {0.05, 0.0}) {
    ObstacleOptions o;
    o.voxel = voxel;
    const ObstacleField field(cloud, o);
    const double rest_bound = voxel > 0 ? 1e4 : 2e5;
    const Eigen::Vector3d target(0.475, 0.525, 0.0);
    double previous = 0.0;
    for (const double D : {0.1, 0.03, 1e-2, 1e-3, 1e-4}) {
      const ObstacleCost c = field.Evaluate(CameraAt(target + Eigen::Vector3d(0, 0, D), {0, 0, 0}));
      EXPECT_GT(c.cost, previous);
      EXPECT_GE(c.cost, 0.5 / (D * D) * (1 - 1e-6)) << "D " << D;  // the nearest term alone
      EXPECT_LT(c.cost - 0.5 / (D * D), rest_bound) << "D " << D;  // plus the rest of the plane
      EXPECT_NEAR(c.nearest, D, 1e-7);
      previous = c.cost;
    }
    EXPECT_GT(previous, 5e7);
    // Crossing the surface between obstacles (the corner shared by 4 voxels, midway between 4
    // raw points) the cost stays finite, as for any point sum; measured against 30 cm away.
    const Eigen::Vector3d between =
        voxel > 0 ? Eigen::Vector3d(0.5, 0.5, 0.0) : Eigen::Vector3d(0.48, 0.52, 0.0);
    const double at_surface = field.Evaluate(CameraAt(between, {0, 0, 0})).cost;
    const double away =
        field.Evaluate(CameraAt(between + Eigen::Vector3d(0, 0, 0.3), {0, 0, 0})).cost;
    std::printf("voxel %.2f: O between obstacles on the surface %.0f, 30 cm above %.0f (x%.1f)\n",
                voxel, at_surface, away, at_surface / away);
    EXPECT_GT(at_surface, 2.0 * away);
  }
}

TEST(ObstacleField, VoxelisedCostEqualsABruteForceVoxelisation) {
  // Reference: voxels of side 5 cm on the lattice at the cloud's minimum corner, centroid = mean of
  // the points, O and its eye gradient summed over the centroids within the radius; the raw count
  // and the nearest point by brute force. The field stores centroids as float (relative 1e-7).
  PointCloud cloud;
  cloud.origin = Eigen::Vector3d(20.0, -30.0, 2.0);
  std::uniform_real_distribution<float> u(-0.8f, 0.8f);
  auto& rng = testing::TestRng();
  for (int i = 0; i < 30000; ++i) {
    const float x = u(rng), y = u(rng);
    cloud.points.push_back(Point{x, y, 0.3f * std::sin(3.0f * x) + 0.05f * u(rng), 0, 0, 0, 0});
  }
  const ObstacleOptions options;  // radius 1 m, voxel 5 cm
  const ObstacleField field(cloud, options);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30);
  for (const Point& p : cloud.points) lo = lo.cwiseMin(Eigen::Vector3d(p.x, p.y, p.z));
  std::map<std::array<std::int64_t, 3>, std::pair<Eigen::Vector3d, int>> voxels;
  for (const Point& p : cloud.points) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    std::array<std::int64_t, 3> key;
    for (int a = 0; a < 3; ++a)
      key[a] = static_cast<std::int64_t>(std::floor((x[a] - lo[a]) / 0.05));
    auto& v = voxels[key];
    if (v.second == 0) v.first.setZero();
    v.first += x;
    ++v.second;
  }
  for (const Eigen::Vector3d& eye_local :
       {Eigen::Vector3d(0.1, 0.2, 0.6), Eigen::Vector3d(-0.5, 0.4, 0.1),
        Eigen::Vector3d(0.9, -0.9, 0.9)}) {
    const Eigen::Vector3d eye = cloud.origin + eye_local;
    double cost = 0.0;
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    std::int64_t n_vox = 0, n_points = 0;
    double nearest = options.radius;
    for (const auto& [key, v] : voxels) {
      const Eigen::Vector3d d = v.first / v.second - eye_local;
      if (d.squaredNorm() > 1.0) continue;
      cost += 0.5 / d.squaredNorm();
      grad += d / (d.squaredNorm() * d.squaredNorm());
      ++n_vox;
    }
    for (const Point& p : cloud.points) {
      const double d = (Eigen::Vector3d(p.x, p.y, p.z) - eye_local).norm();
      n_points += d <= 1.0 ? 1 : 0;
      nearest = std::min(nearest, d);
    }
    const ObstacleCost c = field.Evaluate(CameraAt(eye, {0.4, 0.1, -0.2}));
    EXPECT_EQ(c.voxels, n_vox);
    EXPECT_EQ(c.points, n_points);
    EXPECT_NEAR(c.cost, cost, 1e-5 * cost);
    EXPECT_THAT(Eigen::VectorXd(c.grad_eye_in_world), EigenNear(Eigen::VectorXd(grad), 1e-5));
    EXPECT_NEAR(c.nearest, nearest, 1e-6);
    EXPECT_GT(n_vox, 100);
  }
  // A moved field answers the same.
  ObstacleField moved = ObstacleField(cloud, options);
  const PointCloud empty;
  ObstacleField target(empty, options);
  target = std::move(moved);
  const Rigid3 t = CameraAt(cloud.origin + Eigen::Vector3d(0.1, 0.2, 0.6), {0, 0, 0});
  EXPECT_EQ(target.Evaluate(t).cost, field.Evaluate(t).cost);
}

TEST(ObstacleField, NonFinitePoseIsABug) {
  const PointCloud cloud = Wall(0.05);
  const ObstacleField field(cloud, ObstacleOptions{});
  Rigid3 t;
  t.translation.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(field.Evaluate(t), InternalError);
}

TEST(ObstacleField, CoincidentObstacleStaysFinite) {
  PointCloud cloud;
  cloud.points.push_back(Point{1, 2, 3, 0, 0, 0, 0});
  const ObstacleField field(cloud, ObstacleOptions{});
  const ObstacleCost c = field.Evaluate(CameraAt({1, 2, 3}, {0, 0, 0}));
  EXPECT_DOUBLE_EQ(c.cost, 0.5e12);  // floored at 1e-6 of the radius
  EXPECT_EQ(c.grad_eye_in_world, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.nearest, 0.0);
}

TEST(ObstacleField, CountFallsAsTheEyeLeavesAPillar) {
  // The paper's Fig. 6: moving away from the pillar, fewer obstacles within 1 m, lower cost.
  const PointCloud cloud = PillarScene(0.01, /*floor=*/false);
  for (const double voxel : {0.05, 0.0}) {
    ObstacleOptions o;
    o.voxel = voxel;
    const ObstacleField field(cloud, o);
    ObstacleCost previous;
    bool first = true;
    for (const double gap : {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9}) {
      const Eigen::Vector3d eye =
          (0.26 + gap) * Eigen::Vector3d(0.6, -0.8, 0) + Eigen::Vector3d(0, 0, 1.5);
      const ObstacleCost c = field.Evaluate(CameraAt(eye, {0.0, 0.0, 0.4}));
      EXPECT_NEAR(c.nearest, gap, 0.01);
      if (!first) {
        EXPECT_LT(c.points, previous.points) << "gap " << gap;
        EXPECT_LT(c.voxels, previous.voxels) << "gap " << gap;
        EXPECT_LT(c.cost, previous.cost) << "gap " << gap;
      }
      // The descent direction -dO/d(eye) points away from the pillar's axis.
      EXPECT_GT(-c.grad_eye_in_world.normalized().dot(Eigen::Vector3d(0.6, -0.8, 0)), 0.99);
      previous = c;
      first = false;
    }
    EXPECT_EQ(field.Evaluate(CameraAt({1.3, 0.0, 1.5}, {0, 0, 0})).points, 0);
  }
}

// A 2 x 2 m wall through (0, 0, 1) with unit normal `normal` (the eye goes along it).
PointCloud SlantedWall(double spacing, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d s = normal.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d t = normal.cross(s).normalized();
  PointCloud cloud;
  synth::AddRectangle(Eigen::Vector3d(0, 0, 1) - s - t, s, 2.0, t, 2.0, spacing, kGrey, 14, &cloud);
  return cloud;
}

TEST(ObstacleField, DensityIndependenceOfTheVoxelNormalisation) {
  // The same surfaces sampled at 0.5, 1, 2 and 3 cm (jittered grid: 40,000 to 1,100 points per
  // m^2): the raw sum of Eq. 3 scales with the density (x9 from 3 cm to 1 cm), the voxel sum
  // does not, to within the voxels that a coarse sampling leaves empty where a slanted or curved
  // surface only clips a voxel's corner (+27 % from 3 cm to 1 cm on a slanted wall, +5 % from
  // 1 cm to 0.5 cm: it converges as the sampling gets denser).
  const Eigen::Vector3d slant = Eigen::Vector3d(0.8, 0.35, 0.3).normalized();
  const std::vector<double> spacings = {0.005, 0.01, 0.02, 0.03};
  std::printf(
      "| scene | gap m | raw 0.5 cm | 1 cm | 2 cm | 3 cm | voxel 0.5 cm | 1 cm | 2 cm | "
      "3 cm |\n");
  for (const int scene : {0, 1, 2}) {
    auto make = [&](double spacing) {
      if (scene == 0) return Wall(spacing);
      if (scene == 1) return SlantedWall(spacing, slant);
      return PillarScene(spacing, false);
    };
    const char* name = scene == 0 ? "wall" : scene == 1 ? "slanted wall" : "pillar r 0.26";
    std::vector<PointCloud> clouds;
    for (const double sp : spacings) clouds.push_back(make(sp));
    ObstacleOptions raw;
    raw.voxel = 0.0;
    const ObstacleOptions vox;
    std::vector<ObstacleField> raw_fields, vox_fields;
    for (const PointCloud& c : clouds) {
      raw_fields.emplace_back(c, raw);
      vox_fields.emplace_back(c, vox);
    }
    for (const double gap : {0.3, 0.6}) {
      const Eigen::Vector3d eye = scene == 0   ? Eigen::Vector3d(gap, 0.013, 1.007)
                                  : scene == 1 ? Eigen::Vector3d(0, 0, 1) + gap * slant
                                               : Eigen::Vector3d(0.26 + gap, 0.0, 1.5);
      const Rigid3 t = CameraAt(eye, {0.1, 0.2, 0.3});
      double o_raw[4], o_vox[4];
      for (int k = 0; k < 4; ++k) {
        o_raw[k] = raw_fields[k].Evaluate(t).cost;
        o_vox[k] = vox_fields[k].Evaluate(t).cost;
      }
      std::printf("| %s | %.1f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f |\n", name,
                  gap, o_raw[0], o_raw[1], o_raw[2], o_raw[3], o_vox[0], o_vox[1], o_vox[2],
                  o_vox[3]);
      // Raw: x4 per halving of the spacing, x9 from 3 cm to 1 cm.
      EXPECT_GT(o_raw[0] / o_raw[1], 3.6);
      EXPECT_GT(o_raw[1] / o_raw[3], 8.0);
      EXPECT_LT(o_raw[1] / o_raw[3], 10.0);
      // Voxelised: within 30 % from 3 cm to 0.5 cm, within 6 % from 1 cm to 0.5 cm.
      EXPECT_GT(o_vox[3] / o_vox[0], 0.7);
      EXPECT_LT(o_vox[3] / o_vox[0], 1.01);
      EXPECT_GT(o_vox[1] / o_vox[0], 0.94);
      EXPECT_LT(o_vox[1] / o_vox[0], 1.01);
    }
  }
}

TEST(ObstacleField, CostAlongAnApproachIsSmooth) {
  // The eye walks towards the wall from 0.7 m to 0.1 m in 1 mm steps. Between steps O changes by
  // the gradient (trapezoid rule) plus 1/(2 r^2) = 0.5 per obstacle that enters the sphere (the
  // hard cut-off of Eq. 3, raw or voxelised alike). Measured: the largest step residual relative
  // to O, and the share of the whole change that the gradient predicts.
  struct Case {
    const char* name;
    double spacing, voxel;
  };
  for (const Case& k : {Case{"raw 1 cm", 0.01, 0.0}, Case{"raw 3 cm", 0.03, 0.0},
                        Case{"voxel 1 cm", 0.01, 0.05}, Case{"voxel 3 cm", 0.03, 0.05}}) {
    const PointCloud wall = Wall(k.spacing);
    ObstacleOptions o;
    o.voxel = k.voxel;
    const ObstacleField field(wall, o);
    double worst = 0.0, explained = 0.0;
    const ObstacleCost first = field.Evaluate(CameraAt({0.7, 0.013, 1.007}, {0, 0, 0}));
    ObstacleCost prev = first;
    for (int step = 1; step <= 600; ++step) {
      const double x = 0.7 - 0.001 * step;
      const ObstacleCost c = field.Evaluate(CameraAt({x, 0.013, 1.007}, {0, 0, 0}));
      const double predicted =
          -0.001 * 0.5 * (c.grad_eye_in_world.x() + prev.grad_eye_in_world.x());
      const double residual = (c.cost - prev.cost) - predicted;
      worst = std::max(worst, std::abs(residual) / c.cost);
      explained += predicted;
      if (k.voxel > 0.0) {
        EXPECT_LT(std::abs(residual) / c.cost, 0.02) << k.name << " x " << x;
      }
      prev = c;
    }
    // Over the whole path the gradient accounts for the change of O except the obstacles that
    // enter the sphere: for a plane, O(D) = pi rho ln(r / D) and the gradient integrates to
    // pi rho (ln(0.7 / 0.1) - (0.7^2 - 0.1^2) / 2), i.e. 87.7 % of the change.
    const double share = explained / (prev.cost - first.cost);
    std::printf(
        "%s: largest unpredicted step change %.3f %% of O; the gradient explains %.1f %% "
        "of the change from 0.7 to 0.1 m\n",
        k.name, 100.0 * worst, 100.0 * share);
    EXPECT_NEAR(share, 0.877, 0.03) << k.name;
  }
}

// ---- The real scan (SYNTHETIC cathedral, 6 M points, ../shared/data) -----------------------

const PointCloud& Cathedral(const std::string& path) {
  static const io::Scan scan = io::ReadScan(path);
  return scan.cloud;
}

TEST(ObstacleFieldCathedral, GridMatchesBruteForceOnTheRealScan) {
  AT_SHARED_DATA_OR_SKIP(path, "cathedral_sibenik/sibenik.ply");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "SKIPPED LOUDLY: " << path << " is absent";
  const PointCloud& cloud = Cathedral(path);
  ASSERT_EQ(cloud.size(), 5999980u);
  const SpatialGrid grid(cloud);
  EXPECT_FALSE(grid.hashed());
  auto& rng = testing::TestRng();
  std::uniform_real_distribution<double> ux(-15, 15), uy(-3, 3), uz(0.5, 3);
  std::vector<std::uint32_t> found, expected;
  std::size_t total = 0;
  for (int t = 0; t < 24; ++t) {
    const Eigen::Vector3d c(ux(rng), uy(rng), uz(rng));
    const double r = (t % 3 == 0) ? 0.3 : 1.0;
    expected.clear();
    const Eigen::Vector3d q = c - cloud.origin;
    std::int64_t nearest = -1;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const double d2 = SquaredDistance(cloud.points[i], q);
      if (d2 <= r * r) expected.push_back(static_cast<std::uint32_t>(i));
      if (d2 < best) {
        best = d2;
        nearest = static_cast<std::int64_t>(i);
      }
    }
    grid.RadiusSearch(c, r, &found);
    std::sort(found.begin(), found.end());
    ASSERT_EQ(found, expected) << c.transpose();
    EXPECT_EQ(grid.CountInRadius(c, r), expected.size());
    EXPECT_EQ(grid.Nearest(c)->index, nearest);
    total += expected.size();
  }
  EXPECT_GT(total, 10000u);
}

TEST(ObstacleFieldCathedral, CostRisesTowardsAColumnAndTheDescentPointsAway) {
  AT_SHARED_DATA_OR_SKIP(path, "cathedral_sibenik/sibenik.ply");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "SKIPPED LOUDLY: " << path << " is absent";
  const PointCloud& cloud = Cathedral(path);
  const ObstacleField field(cloud, ObstacleOptions{});
  // SOURCES.md start 2: (-7.35, 2.85, 1.6), pan 135 deg, faces the column at (-8.41, 3.91),
  // 1.5 m from its axis, 1.24 m from its surface. Walk along the view axis towards it.
  const Eigen::Vector3d axis(-8.41, 3.91, 1.6);
  const Eigen::Vector3d start(-7.35, 2.85, 1.6);
  const Eigen::Vector3d away = (start - axis).normalized();
  ObstacleCost previous;
  std::printf("| distance to axis m | nearest m | points | voxels | O | |dO/d eye| |\n");
  for (const double to_axis : {1.499, 1.2, 1.0, 0.8, 0.6, 0.45, 0.35}) {
    const Eigen::Vector3d eye = axis + to_axis * away;
    const Rigid3 t = CamFromWorld(Pose5{eye, DegToRad(135.0), 0.0}, {});
    const ObstacleCost c = field.Evaluate(t);
    std::printf("| %.3f | %.3f | %lld | %lld | %.2f | %.1f |\n", to_axis, c.nearest,
                static_cast<long long>(c.points), static_cast<long long>(c.voxels), c.cost,
                c.grad_eye_in_world.norm());
    if (to_axis > 1.3) {
      EXPECT_EQ(c.points, 0);  // the start is 1.24 m from the column: nothing within 1 m
      EXPECT_EQ(c.cost, 0.0);
    } else {
      EXPECT_NEAR(c.nearest, to_axis - 0.26, 0.03);
      EXPECT_GT(c.cost, previous.cost);
      EXPECT_GT(c.points, previous.points);
      // The descent direction -dO/d(eye) points away from the column (horizontal, radial).
      EXPECT_GT(-c.grad_eye_in_world.normalized().dot(away), 0.95);
      // The same in the camera frame: the column is ahead (+z), dO/dv_z > 0.
      EXPECT_GT(c.grad6[2], 0.0);
    }
    previous = c;
  }
  ExpectGradientsMatchFiniteDiff(field, CameraAt(axis + 0.55 * away, {0.2, -0.3, 0.4}));
}

// The octree field gives what the cloud field gives (same lattice, full resolution), at poses
// near the surfaces of a real scan, raw and voxelised.
TEST(ObstacleField, FromTheOctreeMatchesTheCloudField) {
  AT_SHARED_DATA_OR_SKIP(path, "indoor_kitchen_7scenes/redkitchen_fused_1cm.ply");
  const io::Scan scan = io::ReadScan(path);
  OctreeOptions tree_options;
  tree_options.leaf_points = 5000;
  const Octree tree = Octree::Build(scan.cloud, 0.01, tree_options);
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_int_distribution<std::size_t> pick(0, scan.cloud.size() - 1);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (const double voxel : {0.05, 0.0}) {
    ObstacleOptions options;
    options.voxel = voxel;
    const ObstacleField cloud_field(scan.cloud, options);
    const ObstacleField tree_field(tree, options);
    for (int k = 0; k < 40; ++k) {  // 20 poses, each twice: the second from the voxel cache
      if (k == 20) rng.seed(testing::kTestSeed);
      // Near a scan point, so that the sphere holds thousands of points.
      const Eigen::Vector3d eye =
          scan.cloud.WorldPosition(pick(rng)) + Eigen::Vector3d(u(rng), u(rng), u(rng));
      const Rigid3 cam = CameraAt(eye, Eigen::Vector3d(0.1, -0.2, 0.3));
      const ObstacleCost a = cloud_field.Evaluate(cam), b = tree_field.Evaluate(cam);
      ASSERT_GT(a.points, 100);
      EXPECT_NEAR(b.cost, a.cost, 1e-4 * a.cost) << "voxel " << voxel << " pose " << k;
      EXPECT_THAT(b.grad6, EigenNear(a.grad6, 1e-3 * a.grad6.norm() + 1e-9));
      // Raw: the exact count. Voxelised: the points of the summed voxels (documented), which
      // differ from it by the points of the voxels the sphere cuts.
      EXPECT_NEAR(static_cast<double>(b.points), static_cast<double>(a.points),
                  voxel > 0 ? 0.1 * a.points : 2.0);
      EXPECT_NEAR(static_cast<double>(b.voxels), static_cast<double>(a.voxels),
                  2.0 + 0.002 * a.voxels);
      EXPECT_NEAR(b.nearest, a.nearest, 1e-6);
      // Nearest() is Evaluate().nearest without the rest, in both fields.
      EXPECT_EQ(cloud_field.Nearest(cam), a.nearest);
      EXPECT_EQ(tree_field.Nearest(cam), b.nearest);
    }
    // Far from the scan: nothing within the radius.
    const Rigid3 away = CameraAt(scan.cloud.WorldPosition(0) + Eigen::Vector3d(0, 0, 100),
                                 Eigen::Vector3d(0.1, -0.2, 0.3));
    EXPECT_EQ(tree_field.Nearest(away), options.radius);
    EXPECT_EQ(cloud_field.Nearest(away), options.radius);
  }
}

}  // namespace
}  // namespace autotour::features
