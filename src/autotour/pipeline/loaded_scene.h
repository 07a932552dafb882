#pragma once

// A scan opened for rendering, probing and touring (open_scan.h) with what the control loop needs
// of it beyond the points: the obstacle field's index and the report's top-view points. One
// LoadedScene serves any number of views and tours; the tools and the Python module hold one.

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/control/explorer.h"
#include "autotour/features/obstacle.h"
#include "autotour/pipeline/open_scan.h"
#include "autotour/render/frame.h"
#include "autotour/render/lod_traversal.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::pipeline {

// The camera views are taken with: world up and pinhole intrinsics (DESIGN.md conventions).
struct Camera {
  CameraFrame frame;
  Intrinsics intrinsics = Intrinsics::FromFov(320, 240, 60.0);
};

class LoadedScene {
 public:
  // Opens the scan file (open_scan.h); InputError for a bad file or a scan without points.
  static LoadedScene Open(const ScanSource& source, const SpacingOptions& spacing = {});
  // A scan already opened (OpenCloud for points in memory). `source` records where it came from
  // (path empty: not a file), `spacing` the options its spacing was estimated with.
  LoadedScene(OpenedScan scan, ScanSource source, const SpacingOptions& spacing = {});
  LoadedScene(LoadedScene&&) noexcept;
  LoadedScene& operator=(LoadedScene&&) noexcept;
  ~LoadedScene();

  const OpenedScan& scan() const;
  const ScanSource& source() const;
  // The options the spacing estimate was made with (a tour with other spacing options needs the
  // scan opened again: RunTour refuses it).
  const SpacingOptions& spacing_options() const;
  // The obstacle field for `options`, built on first use and kept while the options stay the same.
  // Not thread-safe, and asking for other options replaces the field that scenes from View point
  // to: one tour or probe at a time per LoadedScene (views, RenderView, may run concurrently).
  const features::ObstacleField& Obstacles(const features::ObstacleOptions& options);
  // The time the last obstacle index took to build.
  double obstacle_seconds() const;
  // The points of the report's top view: every point (no LOD) or the octree's top levels (at most
  // 2 M points, drawn on first use).
  const PointCloud* ReportCloud();
  // What the explorer explores: this scan seen with `camera`, obstacles for `obstacles`. The
  // scene points into this object, which must outlive it.
  control::Scene View(const Camera& camera, const features::ObstacleOptions& obstacles);
  // The scan as summary.json's "scene" describes it: ScanJson, the file's size in bytes (-1 when
  // not a file: part of the tour's identity for --resume) and obstacle_index_seconds.
  nlohmann::json Json() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

// Renders one view as the explorer and `autotour render` do: through the LOD octree when the
// scan has one, else every point with the global median spacing. Returns the points drawn.
std::size_t RenderView(const OpenedScan& scan, const Rigid3& cam_from_world,
                       const Intrinsics& intrinsics, const render::RenderOptions& render,
                       const render::LodOptions& lod, render::Frame* frame);

// What the controller sees at one pose (`autotour probe`): the view rendered exactly as the
// explorer renders it with `options` (LOD unless the scan has none), the entropy E (bits) with its
// gradient and Hessian in 6 DOF (twist [v, w], camera frame) and 5 DOF (q = tx, ty, tz, pan, tilt;
// Eq. 21-22), and the obstacle cost O (Eq. 3) with its gradient.
struct ProbeResult {
  render::Frame frame;
  features::EntropyResult entropy;
  features::ObstacleCost obstacle;
  std::size_t drawn = 0;    // points drawn
  double entropy_ms = 0.0;  // entropy + derivatives, first call
};
ProbeResult Probe(LoadedScene& scene, const Camera& camera, const Pose5& pose,
                  const control::ExplorerOptions& options,
                  const features::ObstacleOptions& obstacles);
// The JSON of `probe --json`: entropy, grad6, hess6, grad5, hess5, obstacle_cost, obstacle_grad6,
// obstacles, coverage.
nlohmann::json ProbeJson(const ProbeResult& probe);

}  // namespace autotour::pipeline
