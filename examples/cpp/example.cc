// autotour as a C++ library: read a scan, render one view, run a 100-step tour with a progress
// callback (and stop it early if asked), all through the installed package (autotour/autotour.h).
//
//   autotour_example SCAN OUT_DIR [STEPS]
// writes OUT_DIR/view.png (the view at the tour's start) and the tour into OUT_DIR/tour, and
// prints one line per 25 steps and a last line "done: <steps> steps, termination <why>".

#include <autotour/autotour.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SCAN OUT_DIR [STEPS]\n", argv[0]);
    return 2;
  }
  namespace at = autotour;
  try {
    at::SetLogLevel(at::LogLevel::kWarn);
    const std::string out = argv[2];
    std::filesystem::create_directories(out);

    // 1. Read the scan (through its LOD octree, cached beside it) and describe it.
    at::pipeline::ScanSource source;
    source.path = argv[1];
    at::pipeline::LoadedScene scene = at::pipeline::LoadedScene::Open(source);
    const at::pipeline::OpenedScan& scan = scene.scan();
    std::printf("scan: %llu points, format %s, spacing %.4g\n",
                static_cast<unsigned long long>(scan.info.points), scan.info.format.c_str(),
                scan.spacing.median);

    // 2. One view from the middle of the scan's box, looking along +x, slightly down.
    at::pipeline::Camera camera;  // 320x240, 60 degrees, +Z up
    const at::Pose5 pose{scan.box.Center(), 0.0, at::DegToRad(-10.0)};
    const at::pipeline::ProbeResult view = at::pipeline::Probe(
        scene, camera, pose, at::control::ExplorerOptions{}, at::features::ObstacleOptions{});
    at::io::WritePng(out + "/view.png", view.frame.width, view.frame.height, 3,
                     view.frame.rgb.data());
    std::printf("view: entropy %.3f bits, coverage %.0f %%\n", view.entropy.entropy,
                100.0 * view.frame.Coverage());

    // 3. A tour from the automatic start and up axis (the tool's defaults), with a progress
    // callback.
    at::pipeline::TourRequest request;
    request.scan = source;
    request.auto_up = true;
    request.out = out + "/tour";
    request.force = true;
    request.config.explorer.steps = argc > 3 ? std::atoi(argv[3]) : 100;
    at::pipeline::TourCallbacks callbacks;
    callbacks.on_step = [](const at::control::StepRecord& r, const at::render::Frame&) {
      if ((r.step + 1) % 25 == 0) {
        std::printf("step %d: phase %s, entropy %.3f bits, flow %.2f px\n", r.step + 1,
                    at::control::ToString(r.phase), r.entropy, r.flow_mean);
      }
    };
    const at::pipeline::TourResult tour = at::pipeline::RunTour(scene, request, callbacks);
    std::printf("done: %d steps, termination %s\n", tour.summary.steps,
                at::control::ToString(tour.summary.termination));
    return 0;
  } catch (const at::InputError& e) {
    std::fprintf(stderr, "autotour_example: error: %s\n", at::FormatInputError(e).c_str());
    return 2;
  }
}
