#include "autotour/pipeline/export_tour.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/io/image_io.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/pipeline/run_tour.h"
#include "autotour/tour/export.h"
#include "autotour/tour/output_dir.h"
#include "autotour/tour/summary.h"
#include "autotour/tour/trajectory.h"

namespace autotour::pipeline {
namespace {

bool NeedsImages(ExportFormat f) {
  return f == ExportFormat::kColmap || f == ExportFormat::kNerfstudio;
}

// The tour's intrinsics at width x height: the same horizontal field of view and the principal
// point at the same place relative to the image centre, square pixels kept (fy scales as fx).
Intrinsics Scaled(const Intrinsics& k, int width, int height) {
  if (width == 0 && height == 0) return k;
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide) {
    throw InputError(fmt::format("the image size must be 1..{} pixels a side, got {}x{}",
                                 kMaxImageSide, width, height),
                     "--size");
  }
  const double s = static_cast<double>(width) / k.width;
  Intrinsics out;
  out.width = width;
  out.height = height;
  out.fx = k.fx * s;
  out.fy = k.fy * s;
  out.cx = 0.5 * (width - 1) + s * (k.cx - 0.5 * (k.width - 1));
  out.cy = 0.5 * (height - 1) + s * (k.cy - 0.5 * (k.height - 1));
  return out;
}

// The output may be created: absent, or (a directory format) an empty directory; with force,
// anything but the tour itself.
void CheckOut(const std::string& out, bool directory, bool force, const std::string& tour_dir) {
  namespace fs = std::filesystem;
  if (out.empty()) throw InputError("the output path is missing", "-o");
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(out, tour_dir, ec)) {
    throw InputError("the export would write into the tour's own directory", out);
  }
  if (!fs::exists(out, ec) || force) return;
  if (directory && fs::is_directory(out, ec) && fs::is_empty(out, ec)) return;
  throw InputError(directory ? "the output directory exists and is not empty (--force replaces "
                               "the export's files)"
                             : "the output file exists (--force replaces it)",
                   out);
}

// About `count` points of the scan, spread over it: its LOD's top levels (as many whole nodes as
// fit; a root larger than that: the next budget that holds it, then a stride), or every point with
// a stride.
std::vector<tour::ExportPoint> ScanSample(const OpenedScan& scan, std::size_t count) {
  std::vector<tour::ExportPoint> points;
  auto add = [&](const PointCloud& cloud) {
    const std::size_t stride = std::max<std::size_t>(1, (cloud.size() + count - 1) / count);
    for (std::size_t i = 0; i < cloud.size(); i += stride) {
      const Point& p = cloud.points[i];
      points.push_back({cloud.origin + Eigen::Vector3d(p.x, p.y, p.z), p.r, p.g, p.b});
    }
  };
  if (count == 0) return points;
  if (scan.octree) {
    PointCloud top;
    for (std::size_t budget = count; top.points.empty() && budget / 4 < scan.size(); budget *= 4) {
      top = scan.octree->CoarseCloud(budget);
    }
    add(top);
  } else if (scan.cloud) {
    add(*scan.cloud);
  }
  return points;
}

}  // namespace

ExportResult ExportTour(const std::string& dir, const ExportRequest& request) {
  namespace fs = std::filesystem;
  const std::string summary_path = (fs::path(dir) / tour::kSummaryFile).string();
  const std::string tum_path = (fs::path(dir) / "trajectory.tum").string();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError("no such tour directory", dir);
  if (!fs::exists(summary_path, ec))
    throw InputError("not a tour directory (no summary.json)", dir);
  const nlohmann::json summary = tour::ReadSummary(summary_path);
  if (!summary.contains("options")) throw InputError("summary.json has no options", summary_path);
  const TourRequest tour = RequestFromJson(summary["options"], summary_path);
  const std::vector<tour::TumPose> tum = tour::ReadTum(tum_path);
  if (tum.empty()) throw InputError("the tour has no step to export", tum_path);
  const bool images = NeedsImages(request.format);
  const Intrinsics k = Scaled(tour.camera.intrinsics, request.width, request.height);
  CheckOut(request.out, images, request.force, dir);
  if (request.format == ExportFormat::kOpen3d &&
      fs::path(request.out).extension().string() != ".json") {
    throw InputError("Open3D reads a camera trajectory from a .json file name", request.out);
  }
  if (request.format == ExportFormat::kBlender &&
      fs::path(request.out).extension().string() != ".py") {
    throw InputError("the Blender export is a Python script: name it .py", request.out);
  }

  std::vector<Rigid3> poses;
  std::vector<double> times;
  for (const tour::TumPose& p : tum) {
    poses.push_back(tour::CamFromWorldFromTumPose(p));
    times.push_back(p.t);
  }
  ExportResult result;
  result.out = request.out;
  result.poses = static_cast<int>(poses.size());

  switch (request.format) {
    case ExportFormat::kTum: {
      std::string s;
      for (const tour::TumPose& p : tum) s += tour::FormatTumLine(p);
      tour::WriteFileAtomic(request.out, s);
      return result;
    }
    case ExportFormat::kCsv: {
      std::vector<Pose5> q;
      for (const Rigid3& p : poses) q.push_back(FromCamFromWorld(p, tour.camera.frame));
      tour::WriteCsvTrajectory(request.out, k, times, q);
      return result;
    }
    case ExportFormat::kOpen3d: tour::WriteOpen3dTrajectory(request.out, k, poses); return result;
    case ExportFormat::kColmap:
    case ExportFormat::kNerfstudio:
    case ExportFormat::kBlender: break;
  }

  LoadedScene scene = LoadedScene::Open(tour.scan, tour.config.spacing);
  if (request.format == ExportFormat::kBlender) {
    const std::vector<tour::ExportPoint> points = ScanSample(scene.scan(), request.points);
    result.points = points.size();
    tour::WriteBlenderScript(request.out, k, poses, tour.config.recording.fps, points,
                             scene.scan().origin);
    return result;
  }
  // The views along the path at the export's size, as the explorer renders them.
  const fs::path out(request.out);
  fs::create_directories(out / "images");
  std::vector<std::string> names;
  render::Frame frame;
  // The splat cap is in pixels: at another size it scales with the width, so that a near surface
  // closes as it does in the tour's views.
  render::RenderOptions render = tour.config.explorer.render;
  render.max_splat_px =
      std::max(1, static_cast<int>(std::lround(render.max_splat_px * static_cast<double>(k.width) /
                                               tour.camera.intrinsics.width)));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const std::string name = fmt::format("{:06d}.png", i);
    RenderView(scene.scan(), poses[i], k, render, tour.config.explorer.lod, &frame);
    io::WritePng((out / "images" / name).string(), frame.width, frame.height, 3, frame.rgb.data());
    names.push_back(name);
    ++result.images;
    if (request.on_image) request.on_image(result.images, result.poses);
  }
  if (request.format == ExportFormat::kNerfstudio) {
    std::vector<std::string> paths;
    for (const std::string& n : names) paths.push_back("images/" + n);
    tour::WriteNerfstudio((out / "transforms.json").string(), k, poses, paths);
    return result;
  }
  // COLMAP: a subsample of the scan (the LOD's top levels, spatially even) as points3D.
  const std::vector<tour::ExportPoint> points = ScanSample(scene.scan(), request.points);
  result.points = points.size();
  tour::WriteColmapModel((out / "sparse" / "0").string(), k, poses, names, points);
  return result;
}

}  // namespace autotour::pipeline
