#pragma once

// autotour's public C++ API in one header (what `cmake --install` installs, with the headers these
// include; docs/library.md). The layers, lowest first (docs/architecture.md):
//   core      errors (InputError: a one-line message and where), logging
//   cloud     points (PointCloud), bounding boxes, spacing, the LOD octree
//   io        ReadScan (PLY, PCD, LAS, text), WritePly, PNG/PFM images
//   camera    the 5-DOF pose (Pose5: eye, pan, tilt; no roll), its frame and intrinsics
//   render    the splat renderer and the LOD renderer (render::Frame: RGB + depth)
//   features  the photometric entropy and its derivatives, obstacles, coverage
//   control   the control step and the explorer (paper Sec. 2-3)
//   tour      the options of a tour (TourConfig) and its recorded outputs
//   pipeline  a scan opened for views and tours, Probe, RunTour and ResumeTour: the entry points
//
// A tour in three lines:
//   autotour::pipeline::TourRequest request;
//   request.scan.path = "room.ply"; request.out = "room.tour"; request.config.explorer.steps = 100;
//   autotour::pipeline::RunTour(request);

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/cloud/octree.h"
#include "autotour/cloud/point_cloud.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/features/entropy.h"
#include "autotour/features/obstacle.h"
#include "autotour/io/image_io.h"
#include "autotour/io/ply_writer.h"
#include "autotour/io/read_scan.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/pipeline/open_scan.h"
#include "autotour/pipeline/run_tour.h"
#include "autotour/render/frame.h"
#include "autotour/render/splat_renderer.h"
#include "autotour/tour/config.h"
#include "autotour/tour/summary.h"
#include "autotour/tour/trajectory.h"
#include "autotour/version.h"
