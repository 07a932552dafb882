// An independent check of the optical flow the controller regulates (paper Fig. 8): OpenCV's
// Farnebäck dense flow, computed from the rendered images alone, against the controller's
// reprojection flow (StepRecord::flow_mean, controller.cc MeanReprojectionFlow). OpenCV is a
// test-only dependency (cmake/find_opencv_flow.cmake); without it this test is skipped loudly.
// Measured numbers and the choice of parameters: docs/control.md, "The flow, measured
// independently".

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "autotour/control/control_test_scenes.h"
#include "autotour/control/explorer.h"
#include "tests/test_utils.h"

#if AUTOTOUR_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#endif

namespace autotour::control {
namespace {

#if AUTOTOUR_HAVE_OPENCV

// Farnebäck's parameters for 160x120 views and flows of a few pixels. One pyramid level below
// the image (80x60): OpenCV stops before a level would be under 32 px, so more levels change
// nothing here (measured), and none reads the 3 px flow 14 % short. A 15 px averaging window
// (about one blob of the stucco at 1.5 m; 9 and 21 px give median relative differences 0.029 and
// 0.048 against 0.035), 5 iterations, polynomial neighbourhood 5 with sigma 1.1 (OpenCV's
// recommended pair).
constexpr double kPyrScale = 0.5;
constexpr int kLevels = 1;
constexpr int kWinsize = 15;
constexpr int kIterations = 5;
constexpr int kPolyN = 5;
constexpr double kPolySigma = 1.1;
// Pixels this close (px) to the background or to a depth jump of more than 10 % are not measured:
// at silhouettes the flow is discontinuous and Farnebäck's window smears it.
constexpr int kSilhouetteBand = 2;

// What the test keeps of one step: its record and the frame it saw.
struct Step {
  StepRecord record;
  cv::Mat luminance;          // CV_32F, 0..255, the image Farnebäck sees
  cv::Mat measured;           // CV_8U, 1 where the flow is measured from this frame
  std::vector<bool> covered;  // the pixel shows the scene (not the white background)
};

// The silhouette mask: covered, and no background or depth jump within kSilhouetteBand.
cv::Mat MeasuredPixels(const render::Frame& f) {
  cv::Mat m(f.height, f.width, CV_8U, cv::Scalar(0));
  auto at = [&](int u, int v) { return static_cast<std::size_t>(v) * f.width + u; };
  for (int v = 0; v < f.height; ++v) {
    for (int u = 0; u < f.width; ++u) {
      bool ok = f.source[at(u, v)] != render::PixelSource::kBackground;
      for (int dv = -kSilhouetteBand; dv <= kSilhouetteBand && ok; ++dv) {
        for (int du = -kSilhouetteBand; du <= kSilhouetteBand && ok; ++du) {
          const int uu = std::clamp(u + du, 0, f.width - 1),
                    vv = std::clamp(v + dv, 0, f.height - 1);
          ok = f.source[at(uu, vv)] != render::PixelSource::kBackground &&
               std::abs(f.depth[at(uu, vv)] - f.depth[at(u, v)]) <= 0.1f * f.depth[at(u, v)];
        }
      }
      m.at<std::uint8_t>(v, u) = ok ? 1 : 0;
    }
  }
  return m;
}

// A minimisation tour of `steps` steps, every frame kept in memory.
std::vector<Step> RunTour(const Scene& scene, const Pose5& start, bool flow_off, int steps) {
  ExplorerOptions o;
  o.mode = Mode::kMinimise;
  o.steps = steps;
  o.controller.flow_off = flow_off;
  std::vector<Step> tour;
  Explorer(scene, o).Run(start, [&](const StepRecord& r, const render::Frame& f) {
    Step s;
    s.record = r;
    s.luminance =
        cv::Mat(f.height, f.width, CV_32F, const_cast<float*>(f.luminance.data())).clone();
    s.measured = MeasuredPixels(f);
    s.covered.resize(f.pixels());
    for (std::size_t i = 0; i < f.pixels(); ++i)
      s.covered[i] = f.source[i] != render::PixelSource::kBackground;
    tour.push_back(std::move(s));
  });
  return tour;
}

struct StepFlow {
  double controller = 0;  // flow_mean of the step (reprojection, every pixel)
  double farneback = 0;   // mean Farnebäck magnitude over the measured pixels, px
  double measured = 0;    // fraction of the view measured
};

// Farnebäck from frame a to frame b, averaged over the pixels of a that are measured and whose
// flow lands on the scene in b (a point in both frames).
StepFlow MeasureStep(const Step& a, const Step& b) {
  cv::Mat flow;
  cv::calcOpticalFlowFarneback(a.luminance, b.luminance, flow, kPyrScale, kLevels, kWinsize,
                               kIterations, kPolyN, kPolySigma, 0);
  const int w = a.luminance.cols, h = a.luminance.rows;
  double sum = 0;
  std::int64_t n = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!a.measured.at<std::uint8_t>(v, u)) continue;
      const cv::Point2f f = flow.at<cv::Point2f>(v, u);
      const long u1 = std::lround(u + f.x), v1 = std::lround(v + f.y);
      if (u1 < 0 || v1 < 0 || u1 >= w || v1 >= h ||
          !b.covered[static_cast<std::size_t>(v1 * w + u1)])
        continue;
      sum += std::hypot(f.x, f.y);
      ++n;
    }
  }
  StepFlow s;
  s.controller = a.record.flow_mean;
  s.farneback = n > 0 ? sum / static_cast<double>(n) : 0.0;
  s.measured = static_cast<double>(n) / (w * h);
  return s;
}

using autotour::testing::CoefficientOfVariation;
using autotour::testing::Mean;
double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct Series {
  std::vector<double> controller, farneback, relative_difference, measured;
};

// `steady`: only the steps of the regulated tour at their regulated speed (from step 10, the target
// is C and the last step's flow was within max_accel of it: with the camera's dynamics the flow
// builds up from rest, and follows a target that a bound of one step cuts below C smoothly,
// Explorer.FlowRegulationKeepsTheVisualSpeedConstant).
Series Measure(const std::vector<Step>& tour, bool steady = false) {
  Series s;
  const ControllerOptions defaults;
  for (std::size_t k = 0; k + 1 < tour.size(); ++k) {
    EXPECT_FALSE(tour[k].record.recovering) << "step " << k;
    if (steady) {
      const double C = defaults.flow;
      if (k < 10 || std::abs(tour[k].record.diagnostics.target_flow - C) >= 0.05 * C ||
          std::abs(tour[k - 1].record.flow_mean - C) > defaults.max_accel) {
        continue;
      }
    }
    const StepFlow f = MeasureStep(tour[k], tour[k + 1]);
    s.controller.push_back(f.controller);
    s.farneback.push_back(f.farneback);
    s.relative_difference.push_back(std::abs(f.farneback - f.controller) / f.controller);
    s.measured.push_back(f.measured);
  }
  return s;
}

// Prints the steps whose reprojection flow is within [lo, hi) px.
void Print(const char* name, const Series& s, double lo, double hi) {
  Series t;
  std::size_t first = s.controller.size(), last = 0;
  for (std::size_t k = 0; k < s.controller.size(); ++k) {
    if (s.controller[k] < lo || s.controller[k] >= hi) continue;
    t.controller.push_back(s.controller[k]);
    t.farneback.push_back(s.farneback[k]);
    t.relative_difference.push_back(s.relative_difference[k]);
    t.measured.push_back(s.measured[k]);
    first = std::min(first, k);
    last = std::max(last, k);
  }
  if (t.controller.empty()) return;
  std::printf(
      "%-9s %2zu steps (%2zu-%2zu) with flow in [%g, %g) px: reprojection mean %.3f px CoV %.3f | "
      "Farneback mean %.3f px CoV %.3f | median |rel diff| %.3f | measured %.2f of the view\n",
      name, t.controller.size(), first, last, lo, hi, Mean(t.controller),
      CoefficientOfVariation(t.controller), Mean(t.farneback), CoefficientOfVariation(t.farneback),
      Median(t.relative_difference), Mean(t.measured));
}

// Fig. 8, measured on the images: in the textured corridor (Farnebäck needs texture wherever it
// measures; on the plain corridor's plaster it reads 1.2 of the 3 px, docs/control.md), from
// the start of Explorer.FlowRegulationKeepsTheVisualSpeedConstant, 80 minimisation steps with
// flow regulation (judged on its steady steps, see Measure) and with --flow off.
TEST(FlowCrossCheck, FarnebackSeesTheRegulatedFlowConstant) {
  const testing::TestScene s(testing::Corridor(/*textured=*/true));
  Pose5 start;
  start.eye = {1.0, 0.0, 1.5};
  const std::vector<Step> regulated_tour = RunTour(s.scene, start, /*flow_off=*/false, 80);
  const std::vector<Step> raw_tour = RunTour(s.scene, start, /*flow_off=*/true, 80);
  ASSERT_EQ(regulated_tour.size(), 80u);
  ASSERT_EQ(raw_tour.size(), 80u);
  const Series regulated = Measure(regulated_tour, /*steady=*/true), raw = Measure(raw_tour);
  EXPECT_GE(regulated.controller.size(), 30u);
  const double all = std::numeric_limits<double>::infinity();
  Print("regulated", regulated, 0, all);
  Print("all reg.", Measure(regulated_tour), 0, all);
  Print("flow off", raw, 0, all);
  Print("flow off", raw, 0, 0.1);  // the raw Newton step: mostly tiny ...
  Print("flow off", raw, 0.1, 1);
  Print("flow off", raw, 1, all);  // ... with bursts

  // Most of the view is measured: the comparison is about the flow of the view, not of a corner.
  EXPECT_GT(Mean(regulated.measured), 0.7);
  EXPECT_GT(Mean(raw.measured), 0.7);
  // Agreement with the controller's flow where the flow is regulated (3 px): median relative
  // difference 0.035 measured, asserted at 0.15; and no bias beyond 10 % on the mean (0.965).
  EXPECT_LE(Median(regulated.relative_difference), 0.15);
  EXPECT_NEAR(Mean(regulated.farneback) / Mean(regulated.controller), 1.0, 0.1);
  // Fig. 8: the visual speed measured on the images is nearly constant with regulation (CoV
  // 0.083 measured) and far steadier than without (2.87).
  const double cv_regulated = CoefficientOfVariation(regulated.farneback);
  const double cv_raw = CoefficientOfVariation(raw.farneback);
  EXPECT_LE(cv_regulated, 0.2);
  EXPECT_LT(cv_regulated, 0.5 * cv_raw);
}

// Issue 14, measured on the images: the cosine between successive optical-flow fields
// (Farnebäck between frames k and k+1, and k+1 and k+2, over the pixels measured in both) of a
// long alternate tour in the textured corridor. With the camera's dynamics the image keeps moving
// the same way (median >= 0.8, <= 3 % below 0, as the controller's own reprojected fields say);
// without them (the paper's Eq. 24) it shakes.
TEST(FlowCrossCheck, FarnebackSeesSuccessiveFlowFieldsAgree) {
  const testing::TestScene s(testing::Corridor(/*textured=*/true));
  Pose5 start;
  start.eye = {1.0, 0.0, 1.5};
  auto run = [&](bool dynamics) {
    ExplorerOptions o;
    o.mode = Mode::kAlternate;
    o.steps = 240;
    o.controller.dynamics = dynamics;
    std::vector<Step> tour;
    std::vector<double> own;  // the controller's reprojected-field cosines
    Explorer(s.scene, o).Run(start, [&](const StepRecord& r, const render::Frame& f) {
      Step st;
      st.record = r;
      st.luminance =
          cv::Mat(f.height, f.width, CV_32F, const_cast<float*>(f.luminance.data())).clone();
      st.measured = MeasuredPixels(f);
      tour.push_back(std::move(st));
      if (std::isfinite(r.flow_cosine)) own.push_back(r.flow_cosine);
    });
    std::vector<cv::Mat> flows;
    for (std::size_t k = 0; k + 1 < tour.size(); ++k) {
      cv::Mat flow;
      cv::calcOpticalFlowFarneback(tour[k].luminance, tour[k + 1].luminance, flow, kPyrScale,
                                   kLevels, kWinsize, kIterations, kPolyN, kPolySigma, 0);
      flows.push_back(flow);
    }
    std::vector<double> cosines;
    for (std::size_t k = 0; k + 1 < flows.size(); ++k) {
      double ab = 0, aa = 0, bb = 0;
      for (int v = 0; v < flows[k].rows; ++v) {
        for (int u = 0; u < flows[k].cols; ++u) {
          if (!tour[k].measured.at<std::uint8_t>(v, u) ||
              !tour[k + 1].measured.at<std::uint8_t>(v, u))
            continue;
          const cv::Point2f a = flows[k].at<cv::Point2f>(v, u),
                            b = flows[k + 1].at<cv::Point2f>(v, u);
          ab += a.dot(b);
          aa += a.dot(a);
          bb += b.dot(b);
        }
      }
      // Both fields must be measurable: below 0.05 px Farnebäck reads its own noise.
      if (aa > 0 && bb > 0 && std::min(aa, bb) > 0.05 * 0.05 * 100)
        cosines.push_back(ab / std::sqrt(aa * bb));
    }
    int negative = 0;
    for (double c : cosines) negative += c < 0;
    const double median = cosines.empty() ? 0.0 : Median(cosines);
    std::printf(
        "dynamics %d: %zu Farneback field pairs, cosine median %.3f, %.3f below 0 (the "
        "controller's own: median %.3f)\n",
        dynamics, cosines.size(), median,
        cosines.empty() ? 1.0 : static_cast<double>(negative) / cosines.size(),
        own.empty() ? 0.0 : Median(own));
    return std::make_pair(median,
                          cosines.empty() ? 1.0 : static_cast<double>(negative) / cosines.size());
  };
  const auto smooth = run(true), shaky = run(false);
  EXPECT_GE(smooth.first, 0.8);
  EXPECT_LE(smooth.second, 0.03);
  EXPECT_LT(shaky.first, smooth.first - 0.3);
}

#else

TEST(FlowCrossCheck, FarnebackSeesSuccessiveFlowFieldsAgree) {
  GTEST_SKIP() << "SKIPPED LOUDLY: OpenCV (test-only) was not found when configuring; "
                  "scripts/install_deps.sh installs it";
}

TEST(FlowCrossCheck, FarnebackSeesTheRegulatedFlowConstant) {
  GTEST_SKIP()
      << "SKIPPED LOUDLY: OpenCV (test-only: libopencv-video-dev, libopencv-imgproc-dev, "
         "libopencv-core-dev) was not found when configuring; scripts/install_deps.sh installs it";
}

#endif

}  // namespace
}  // namespace autotour::control
