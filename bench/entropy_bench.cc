// Entropy benchmark (features: entropy and its derivatives). Times, on one thread, side by side in
// one run and on the same rendered 320x240 view:
//   * the blur and image derivatives alone (ImageGradientFilter::Compute, with and without the
//     second derivatives),
//   * E alone (EntropyEvaluator::Entropy: blur + spline histogram),
//   * E + gradient + Hessian (EntropyEvaluator::Evaluate) for each Hessian choice, the default
//     (second-order image term) first.
// View: the Sibenik cathedral nave start (-17, 0, 1.6) pan 0 tilt 5 from ../shared/data if
// present, else the sample scene data/sample/room.ply from (0.8, 2.5, 1.6). Prints the median of
// --reps evaluations (default 500) and the ratio to E alone. Usage:
//   entropy_bench [--reps R] [--shared DIR] [--sample PATH]

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spacing.h"
#include "autotour/features/entropy.h"
#include "autotour/io/read_scan.h"
#include "autotour/render/splat_renderer.h"

namespace {

// CPU time of the calling thread, milliseconds: unlike wall time it does not count the time the
// thread waits for a core, so other work on the (2, shared) cores does not inflate the figures.
double ThreadMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Median thread CPU time of fn() over reps calls (after 10 warm-up calls), milliseconds.
template <typename Fn>
double TimeMs(int reps, Fn&& fn) {
  for (int i = 0; i < 10; ++i) fn();
  std::vector<double> t;
  t.reserve(reps);
  for (int i = 0; i < reps; ++i) {
    const double t0 = ThreadMs();
    fn();
    t.push_back(ThreadMs() - t0);
  }
  return Median(t);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 500;
  std::string shared = "../shared/data", sample = "data/sample/room.ply";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--reps"))
      reps = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--shared"))
      shared = argv[i + 1];
    else if (!std::strcmp(argv[i], "--sample"))
      sample = argv[i + 1];
  }
  using namespace autotour;
  const std::string cathedral = shared + "/cathedral_sibenik/sibenik.ply";
  Pose5 pose;
  std::string scene, path;
  if (std::filesystem::exists(cathedral)) {
    path = cathedral;
    pose.eye = {-17.0, 0.0, 1.6};
    pose.tilt = DegToRad(5);
    scene = "sibenik.ply, nave start (-17, 0, 1.6) pan 0 tilt 5";
  } else {
    path = sample;
    pose.eye = {0.8, 2.5, 1.6};
    scene = sample + ", (0.8, 2.5, 1.6) pan 0 tilt 0";
  }
  const io::Scan scan = io::ReadScan(path);
  const double spacing = EstimateSpacing(scan.cloud).median;  // as `autotour render` does
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  const CameraFrame frame_axes = CameraFrame::FromUp(Eigen::Vector3d::UnitZ());
  render::SplatRenderer renderer;
  render::Frame frame;
  renderer.Render(scan.cloud, static_cast<float>(spacing), CamFromWorld(pose, frame_axes), K,
                  &frame);
  const features::TwistFromQDot J = CameraTwistFromQDot(pose, frame_axes);

  const features::EntropyOptions defaults;
  std::printf(
      "scene: %s; 320x240, 60 deg, coverage %.1f %%; one thread; median CPU time of %d "
      "evaluations\n",
      scene.c_str(), 100.0 * frame.Coverage(), reps);
  std::printf(
      "options: %d bins, %s spline, blur sigma %.1f px (%s), border %d px, occluder radius %d "
      "px\n\n",
      defaults.bins, features::ToString(defaults.spline), defaults.blur_sigma,
      features::ToString(defaults.filter), defaults.Border(), defaults.OccluderRadius());

  features::ImageGradientFilter first_filter(
      {defaults.blur_sigma, defaults.filter, /*second_derivatives=*/false});
  features::ImageGradientFilter second_filter(
      {defaults.blur_sigma, defaults.filter, /*second_derivatives=*/true});
  features::ImageGradients g;
  const double t_grad1 = TimeMs(
      reps, [&] { first_filter.Compute(frame.luminance.data(), frame.width, frame.height, &g); });
  const double t_grad2 = TimeMs(
      reps, [&] { second_filter.Compute(frame.luminance.data(), frame.width, frame.height, &g); });

  std::vector<float> blurred;
  const double t_blur = TimeMs(reps, [&] {
    first_filter.Blur(frame.luminance.data(), frame.width, frame.height, &blurred);
  });
  features::EntropyEvaluator entropy_only(defaults);
  double sink = 0.0;
  const double t_e = TimeMs(reps, [&] { sink += entropy_only.Entropy(frame); });

  std::printf("| evaluation | ms | ratio to E alone |\n|---|---|---|\n");
  std::printf("| blur alone | %.3f | %.2f |\n", t_blur, t_blur / t_e);
  std::printf("| blur + first derivatives (filter alone) | %.3f | %.2f |\n", t_grad1,
              t_grad1 / t_e);
  std::printf("| blur + first and second derivatives (filter alone) | %.3f | %.2f |\n", t_grad2,
              t_grad2 / t_e);
  std::printf("| E alone (blur + histogram) | %.3f | 1.00 |\n", t_e);
  for (const features::HessianTerms terms :
       {features::HessianTerms::kSecondOrderImage, features::HessianTerms::kFirstOrderImage,
        features::HessianTerms::kProbability}) {
    features::EntropyOptions o = defaults;
    o.hessian = terms;
    features::EntropyEvaluator ev(o);
    features::EntropyResult r;
    const double t = TimeMs(reps, [&] {
      ev.Evaluate(frame, K, J, &r);
      sink += r.entropy;
    });
    std::printf("| E + gradient + Hessian (%s%s) | %.3f | %.2f |\n", features::ToString(terms),
                terms == defaults.hessian ? ", default" : "", t, t / t_e);
  }
  std::printf(
      "\n(DESIGN.md's peer figure for the entropy gradient and Hessian: ~1.5 ms at 320x240.)\n");
  return sink == 0.123 ? 1 : 0;
}
