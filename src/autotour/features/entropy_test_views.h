#pragma once

// Rendered views for the entropy's tests and studies (features/entropy_test.cc,
// bench/entropy_studies.cc): scenes, an evaluator that re-renders, central differences over
// re-rendered views and the comparisons of analytic and finite-difference derivatives.
// Header-only; needs autotour_io and autotour_synth besides autotour_features.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/camera/se3.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/cloud/spacing.h"
#include "autotour/features/entropy.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/frame.h"
#include "autotour/render/splat_renderer.h"
#include "autotour/synth/synthetic_scenes.h"

namespace autotour::features::entropy_views {

// Space-separated coefficients, 4 significant digits.
inline std::string Format(const Eigen::VectorXd& v) {
  std::string out;
  char buf[32];
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s%.4g", k ? " " : "", v[k]);
    out += buf;
  }
  return out;
}

// A scan with what the renderer needs, as `autotour render` sets it up.
struct Scene {
  PointCloud cloud;
  float spacing = 0.0f;
  CameraFrame frame;  // up +Z
  Intrinsics intrinsics = Intrinsics::FromFov(320, 240, 60);
};

// A 4 m x 3 m vertical painting (PosterTexture 4: fractal colour noise with a dark frame) in the
// plane x = 2.5, seen from the origin looking along +X (pan 0); sampled every 4 mm, i.e. ~2 points
// per pixel side at 2.5 m. `width`/`height` smaller than the view leave white background around.
inline Scene Plane(double width = 4.0, double height = 3.0, double spacing = 0.004) {
  Scene s;
  synth::AddRectangle(Eigen::Vector3d(2.5, width / 2, -height / 2), -Eigen::Vector3d::UnitY(),
                      width, Eigen::Vector3d::UnitZ(), height, spacing,
                      synth::PosterTexture(4, width, height, 11), 5, &s.cloud);
  s.spacing = static_cast<float>(EstimateSpacing(s.cloud).median);
  return s;
}

inline Scene LoadScene(const std::string& path) {
  Scene s;
  s.cloud = io::ReadScan(path).cloud;
  s.spacing = static_cast<float>(EstimateSpacing(s.cloud).median);
  return s;
}

// Renders and evaluates views of a scene with one set of entropy options.
class ViewProbe {
 public:
  ViewProbe(const Scene& scene, const EntropyOptions& options)
      : scene_(scene), evaluator_(options) {}

  double Entropy(const Rigid3& cam_from_world) {
    renderer_.Render(scene_.cloud, scene_.spacing, cam_from_world, scene_.intrinsics, &frame_);
    return evaluator_.Entropy(frame_);
  }
  double Entropy(const Pose5& q) { return Entropy(CamFromWorld(q, scene_.frame)); }

  EntropyResult Analytic(const Pose5& q) {
    renderer_.Render(scene_.cloud, scene_.spacing, CamFromWorld(q, scene_.frame), scene_.intrinsics,
                     &frame_);
    EntropyResult r;
    evaluator_.Evaluate(frame_, scene_.intrinsics, CameraTwistFromQDot(q, scene_.frame), &r);
    return r;
  }

  // d(-E)/dq by central differences over re-rendered views: steps h_t (scene units) for the
  // translations and h_r (radians) for pan and tilt.
  Vector5d FiniteDiffGrad5(const Pose5& q, double h_t, double h_r) {
    Vector5d g;
    for (int k = 0; k < 5; ++k) {
      const double h = k < 3 ? h_t : h_r;
      Vector5d dq = Vector5d::Zero();
      dq[k] = h;
      g[k] = -(Entropy(q + dq) - Entropy(q + (-dq))) / (2 * h);
    }
    return g;
  }

  // d(-E)/dxi by central differences along the twists (new_cam_from_world = Exp(xi)^-1 *
  // cam_from_world, camera/se3.h): steps h_v (scene units) and h_w (radians).
  Vector6d FiniteDiffGrad6(const Rigid3& cam_from_world, double h_v, double h_w) {
    Vector6d g;
    for (int k = 0; k < 6; ++k) {
      const double h = k < 3 ? h_v : h_w;
      Vector6d xi = Vector6d::Zero();
      xi[k] = h;
      g[k] = -(Entropy(Rigid3::Exp(xi).Inverse() * cam_from_world) -
               Entropy(Rigid3::Exp(-xi).Inverse() * cam_from_world)) /
             (2 * h);
    }
    return g;
  }

  const render::Frame& frame() const { return frame_; }

 private:
  const Scene& scene_;
  EntropyEvaluator evaluator_;
  render::SplatRenderer renderer_;
  render::Frame frame_;
};

inline double Cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.dot(b) / (a.norm() * b.norm());
}

// The cosine after expressing each component per step (bits per step instead of bits per unit):
// translations and angles then weigh by the image motion they cause, not by their units.
inline double StepScaledCosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double h_t,
                               double h_r, int translations) {
  Eigen::VectorXd w(a.size());
  for (Eigen::Index k = 0; k < a.size(); ++k) w[k] = k < translations ? h_t : h_r;
  return Cosine(a.cwiseProduct(w), b.cwiseProduct(w));
}

// Median depth of the scene pixels of a frame (scene units; 1 if there are none).
inline double MedianDepth(const render::Frame& f) {
  std::vector<float> z;
  for (const float d : f.depth) {
    if (std::isfinite(d)) z.push_back(d);
  }
  if (z.empty()) return 1.0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

// Finite-difference steps for re-rendered views: kFiniteDiffPixels of image motion, i.e.
// h_r = px / fx radians and h_t = px Z / fx scene units at the median depth Z. Chosen from the
// measurement in docs/entropy.md: below ~1 px the differences are dominated by rendering noise
// (splats snapping to pixels), above ~6 px by the curvature of E.
inline constexpr double kFiniteDiffPixels = 3.0;

struct Steps {
  double h_t, h_r;
};
inline Steps StepsFor(const render::Frame& frame, const Intrinsics& K) {
  return {kFiniteDiffPixels * MedianDepth(frame) / K.fx, kFiniteDiffPixels / K.fx};
}

inline const Pose5 kPlanePose{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)};
inline const Pose5 kPlanePose2{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)};

inline std::string ToText(const Eigen::MatrixXd& m, const Eigen::IOFormat& fmt) {
  std::ostringstream out;
  out << m.format(fmt);
  return out.str();
}

// The Hessian (terms kept: first-order image model) against central differences of the analytic
// gradient over re-rendered views, per column of the 5-DOF Hessian.
inline double HessianAgreement(const Scene& scene, const Pose5& q, const EntropyOptions& o,
                               const std::string& what, double* magnitude_ratio = nullptr) {
  ViewProbe probe(scene, o);
  const EntropyResult r = probe.Analytic(q);
  const Steps h = StepsFor(probe.frame(), scene.intrinsics);
  // Differences at the chosen step and at twice it (how well defined the "truth" is).
  auto fd_hessian = [&](double scale) {
    Matrix5d m;
    for (int k = 0; k < 5; ++k) {
      Vector5d dq = Vector5d::Zero();
      dq[k] = scale * (k < 3 ? h.h_t : h.h_r);
      m.col(k) = (probe.Analytic(q + dq).grad5 - probe.Analytic(q + (-dq)).grad5) / (2 * dq[k]);
    }
    return Matrix5d(0.5 * (m + m.transpose()));
  };
  const Matrix5d fd = fd_hessian(1.0), fd2 = fd_hessian(2.0);
  // Compare in step-scaled units (H_ij h_i h_j), where translations and angles weigh alike.
  Vector5d w;
  w << h.h_t, h.h_t, h.h_t, h.h_r, h.h_r;
  const Matrix5d a = w.asDiagonal() * r.hess5 * w.asDiagonal();
  const Matrix5d b = w.asDiagonal() * fd * w.asDiagonal();
  const Matrix5d b2 = w.asDiagonal() * fd2 * w.asDiagonal();
  const double c = a.cwiseProduct(b).sum() / (a.norm() * b.norm());
  const double c_truth = b2.cwiseProduct(b).sum() / (b2.norm() * b.norm());
  Eigen::IOFormat fmt(3, 0, " ", "\n", "  [", "]");
  std::printf("%s: finite-difference Hessians at %g and %g px agree to cosine %.3f\n", what.c_str(),
              kFiniteDiffPixels, 2 * kFiniteDiffPixels, c_truth);
  std::printf(
      "%s (%s, bins %d, blur %.1f): Hessian cosine %.3f, |analytic| / |fd| = %.2f, "
      "|analytic - fd| / |fd| = %.3f (step-scaled)\n",
      what.c_str(), ToString(o.hessian), o.bins, o.blur_sigma, c, a.norm() / b.norm(),
      (a - b).norm() / b.norm());
  if (magnitude_ratio != nullptr) *magnitude_ratio = a.norm() / b.norm();
  if (std::getenv("AUTOTOUR_PRINT_HESSIANS") != nullptr) {
    std::printf("  analytic:\n%s\n  fd of the analytic gradient:\n%s\n",
                ToText(r.hess5, fmt).c_str(), ToText(fd, fmt).c_str());
  }
  return c;
}

}  // namespace autotour::features::entropy_views
