// autotour's Python module, the C++ half (`autotour._autotour`): a scan opened once (from a file
// or from NumPy arrays) for any number of views, probes and tours, each one library call
// (pipeline/: OpenScan/OpenCloud, RenderView, Probe, RunTour). python/autotour/__init__.py is the
// Python half: the public names, their docstrings and the Tour object (docs/python.md).
//
// Conventions shared with the command line, so that a Python call and the tool give the same
// bytes: poses are (x, y, z, pan_deg, tilt_deg) as --pose (degrees), the view is rendered with the
// CLI's defaults, options are TourConfig keys applied by tour::ApplyConfigJson, and an InputError
// becomes autotour.InputError (a ValueError) whose message is the CLI's line without
// "autotour: error: " (FormatInputError).
//
// The GIL is released while a scan is opened, a view rendered or probed and a tour run; a tour
// takes it again only to call the Python callback and to check for Ctrl-C (PyErr_CheckSignals).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "autotour/autotour.h"
#include "autotour/io/cloud_builder.h"
#include "autotour/pipeline/export_tour.h"

namespace py = pybind11;

namespace autotour::python {
namespace {

// --- JSON <-> Python -----------------------------------------------------------------------

py::object ToPython(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    case nlohmann::json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const auto& v : j) list.append(ToPython(v));
      return list;
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (auto it = j.begin(); it != j.end(); ++it) dict[py::str(it.key())] = ToPython(it.value());
      return dict;
    }
    default: throw InternalError("a JSON value of an unexpected type");
  }
}

// A Python value as JSON, for options; `key` names it in the error.
nlohmann::json ToJson(const py::handle& v, const std::string& key) {
  if (v.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) return v.cast<std::int64_t>();
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::dict>(v)) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [k, value] : v.cast<py::dict>()) {
      const std::string name = py::str(k);
      j[name] = ToJson(value, key.empty() ? name : key + "." + name);
    }
    return j;
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& value : v) j.push_back(ToJson(value, key));
    return j;
  }
  // NumPy scalars and anything else with __float__ / __index__.
  if (py::hasattr(v, "__index__")) return v.attr("__index__")().cast<std::int64_t>();
  if (py::hasattr(v, "__float__")) return v.attr("__float__")().cast<double>();
  throw InputError("option '" + key + "' has a value of Python type " +
                       std::string(py::str(v.get_type().attr("__name__"))) +
                       ", which is not a JSON value",
                   "explore options");
}

// --- camera arguments ------------------------------------------------------------------------

// (x, y, z, pan_deg, tilt_deg) as the CLI's --pose: degrees, |tilt| < 90, then ClampTilt.
Pose5 PoseFrom(const std::vector<double>& p, const std::string& where) {
  if (p.size() != 5) {
    throw InputError(
        "a pose is 5 numbers (x, y, z, pan_deg, tilt_deg), got " + std::to_string(p.size()), where);
  }
  const Pose5 q = PoseFromDegrees(p[0], p[1], p[2], p[3], p[4], where);
  return ClampTilt(q);
}

// The camera of `size`, `fov` (degrees) or `intrinsics` (fx, fy, cx, cy), `up`: ResolveCamera's.
pipeline::Camera CameraFrom(const std::pair<int, int>& size, double fov_deg,
                            const std::optional<std::vector<double>>& intrinsics,
                            const std::vector<double>& up) {
  if (up.size() != 3) throw InputError("up is 3 numbers (ux, uy, uz)", "up");
  pipeline::Camera camera;
  camera.frame = CameraFrame::FromUp(Eigen::Vector3d(up[0], up[1], up[2]), "up");
  if (size.first < 1 || size.second < 1 || size.first > kMaxImageSide ||
      size.second > kMaxImageSide) {
    throw InputError(fmt::format("expected (W, H) with 1 <= W, H <= {}, got ({}, {})",
                                 kMaxImageSide, size.first, size.second),
                     "size");
  }
  if (intrinsics) {
    if (intrinsics->size() != 4)
      throw InputError("intrinsics are 4 numbers (fx, fy, cx, cy)", "intrinsics");
    Intrinsics& k = camera.intrinsics;
    k.width = size.first;
    k.height = size.second;
    k.fx = (*intrinsics)[0];
    k.fy = (*intrinsics)[1];
    k.cx = (*intrinsics)[2];
    k.cy = (*intrinsics)[3];
  } else {
    if (!(fov_deg > 0 && fov_deg < 180))
      throw InputError("field of view must be in (0, 180) degrees", "fov");
    camera.intrinsics = Intrinsics::FromFov(size.first, size.second, fov_deg);
  }
  std::string why;
  if (!camera.intrinsics.Check(&why)) throw InputError(why, "intrinsics");
  return camera;
}

// --- the scan ----------------------------------------------------------------------------------

// A scan opened for views and tours. render() reads the scan only (any number at once); probe()
// and explore() use the scene's obstacle field, built on demand, so they take the scan's lock.
class Scan {
 public:
  Scan(pipeline::LoadedScene scene, SpacingOptions spacing, bool from_file)
      : scene_(std::move(scene)), spacing_(spacing), from_file_(from_file) {}

  pipeline::LoadedScene& scene() { return scene_; }
  const pipeline::OpenedScan& scan() const { return scene_.scan(); }
  const SpacingOptions& spacing() const { return spacing_; }
  bool from_file() const { return from_file_; }

  // Locks the scan for a probe or a tour (called without the GIL). A callback of a tour that
  // probes or tours the same scan would wait for itself: refused instead.
  std::unique_lock<std::mutex> Lock() {
    if (owner_.load() == std::this_thread::get_id()) {
      throw InputError(
          "this scan is busy with a tour on this thread: a tour's callback cannot probe or explore "
          "it",
          "callback");
    }
    std::unique_lock<std::mutex> lock(mutex_);
    owner_.store(std::this_thread::get_id());
    return lock;
  }
  void Unlock(std::unique_lock<std::mutex>* lock) {
    owner_.store(std::thread::id());
    lock->unlock();
  }

 private:
  pipeline::LoadedScene scene_;
  SpacingOptions spacing_;
  bool from_file_;
  std::mutex mutex_;
  std::atomic<std::thread::id> owner_{};
};

// Scoped Scan::Lock.
class ScanLock {
 public:
  explicit ScanLock(Scan& scan) : scan_(scan), lock_(scan.Lock()) {}
  ~ScanLock() { scan_.Unlock(&lock_); }
  ScanLock(const ScanLock&) = delete;
  ScanLock& operator=(const ScanLock&) = delete;

 private:
  Scan& scan_;
  std::unique_lock<std::mutex> lock_;
};

std::shared_ptr<Scan> ReadScan(const std::string& path, bool drop_invalid, bool strict, bool no_lod,
                               const std::string& cache, int scan) {
  pipeline::ScanSource source;
  source.path = path;
  source.read.drop_invalid = drop_invalid;
  source.read.strict = strict;
  source.read.e57_scan = scan;
  source.no_lod = no_lod;
  source.cache_dir = cache;
  std::optional<pipeline::LoadedScene> scene;
  {
    py::gil_scoped_release release;
    scene.emplace(pipeline::LoadedScene::Open(source));
  }
  return std::make_shared<Scan>(std::move(*scene), SpacingOptions{}, /*from_file=*/true);
}

// Points from NumPy: xyz (N x 3, float32/float64, world coordinates), rgb (N x 3: uint8 0..255,
// or float 0..1 as Open3D's colours; None: the readers' height ramp). The points go through the
// readers' CloudBuilder: the same origin policy, the same checks and error for NaN/Inf.
std::shared_ptr<Scan> FromArrays(
    const py::array_t<double, py::array::c_style | py::array::forcecast>& xyz,
    const py::object& rgb, const std::string& name, bool drop_invalid, bool no_lod) {
  if (xyz.ndim() != 2 || xyz.shape(1) != 3) {
    std::string shape;
    for (py::ssize_t i = 0; i < xyz.ndim(); ++i)
      shape += (i > 0 ? " x " : "") + std::to_string(xyz.shape(i));
    throw InputError(
        "xyz must be an N x 3 array, not " + (shape.empty() ? std::string("a scalar") : shape),
        name);
  }
  const py::ssize_t n = xyz.shape(0);
  // (A default-constructed array_t is an empty array, not a null handle: the pointers below say
  // which colours were given.)
  py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> rgb8;
  py::array_t<double, py::array::c_style | py::array::forcecast> rgbf;
  const std::uint8_t* c8 = nullptr;
  const double* cf = nullptr;
  if (!rgb.is_none()) {
    py::array a = py::array::ensure(rgb);
    if (!a) throw InputError("rgb must be an array", name);
    if (a.ndim() != 2 || a.shape(1) != 3 || a.shape(0) != n) {
      throw InputError(fmt::format("rgb must be an N x 3 array with N = {} (the rows of xyz)", n),
                       name);
    }
    const char kind = a.dtype().kind();
    if (kind == 'f') {
      rgbf = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
      cf = rgbf.data();
    } else if (a.dtype().is(py::dtype::of<std::uint8_t>())) {
      rgb8 = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
      c8 = rgb8.data();
    } else {
      throw InputError(
          "rgb must be uint8 (0..255) or float (0..1), not " + std::string(py::str(a.dtype())),
          name);
    }
  }
  io::Scan scan;
  scan.info.path = name;
  scan.info.format = "arrays";
  io::ReadOptions read;
  read.drop_invalid = drop_invalid;
  const double* p = xyz.data();
  std::optional<std::shared_ptr<Scan>> out;
  {
    py::gil_scoped_release release;
    io::CloudBuilder builder(&scan, read);
    builder.Reserve(static_cast<std::uint64_t>(n));
    // Float colours as the PLY reader scales them: 0..1 unless a value exceeds 1 (then 0..255).
    double scale = 255.0;
    if (cf != nullptr) {
      for (py::ssize_t i = 0; i < 3 * n; ++i) {
        if (cf[i] > 1.0 + 1e-6) scale = 1.0;
      }
    }
    const auto to_byte = [scale](double v) -> std::uint8_t {
      v *= scale;
      if (!(v > 0)) return 0;  // also NaN
      if (v >= 255) return 255;
      return static_cast<std::uint8_t>(v + 0.5);
    };
    for (py::ssize_t i = 0; i < n; ++i) {
      std::uint8_t r = 0, g = 0, b = 0;
      if (c8 != nullptr) {
        r = c8[3 * i], g = c8[3 * i + 1], b = c8[3 * i + 2];
      } else if (cf != nullptr) {
        r = to_byte(cf[3 * i]), g = to_byte(cf[3 * i + 1]), b = to_byte(cf[3 * i + 2]);
      }
      builder.Add(p[3 * i], p[3 * i + 1], p[3 * i + 2], r, g, b, static_cast<std::uint64_t>(i));
    }
    scan.info.declared_points = static_cast<std::uint64_t>(n);
    scan.info.has_color = c8 != nullptr || cf != nullptr;
    scan.info.color_bits = c8 != nullptr ? 8 : cf != nullptr ? 32 : 0;
    scan.info.color_source = c8 != nullptr   ? ColorSource::kRgb8
                             : cf != nullptr ? ColorSource::kRgbFloat
                                             : ColorSource::kHeightRamp;
    io::FinishScan(&builder, io::IntensityVector{});
    io::ScanInfo info = scan.info;
    pipeline::OpenedScan opened =
        pipeline::OpenCloud(std::move(scan.cloud), std::move(info), no_lod);
    pipeline::ScanSource source;  // path empty: not a file
    source.no_lod = no_lod;
    source.read = read;
    out = std::make_shared<Scan>(pipeline::LoadedScene(std::move(opened), source), SpacingOptions{},
                                 /*from_file=*/false);
  }
  return *out;
}

py::dict Info(const Scan& scan) {
  return ToPython(pipeline::ScanJson(scan.scan())).cast<py::dict>();
}

// A NumPy array over a vector that the array owns (moved into a capsule: no copy).
template <typename T>
py::array OwningArray(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(data));
  py::capsule capsule(owned, [](void* v) { delete static_cast<std::vector<T>*>(v); });
  return py::array_t<T>(shape, owned->data(), capsule);
}

// One view as `autotour render` renders it (RenderOptions' and LodOptions' defaults unless
// given): (rgb uint8 H x W x 3, depth float32 H x W, +inf on background).
py::tuple Render(const Scan& scan, const std::vector<double>& pose, const std::pair<int, int>& size,
                 double fov, const std::optional<std::vector<double>>& intrinsics,
                 const std::vector<double>& up, const std::string& projection, double splat_scale,
                 int fill_levels, std::size_t point_budget, double lod_spacing_px, double far,
                 int threads) {
  const pipeline::Camera camera = CameraFrom(size, fov, intrinsics, up);
  const Pose5 q = PoseFrom(pose, "pose");
  render::RenderOptions options;
  options.projection = ValueOrThrow(render::kProjectionNames, projection, "projection");
  options.splat_scale = splat_scale;
  options.fill_levels = fill_levels;
  options.far = far;
  options.threads = threads;
  render::LodOptions lod;
  lod.point_budget = point_budget;
  lod.min_spacing_px = lod_spacing_px;
  std::string why;
  if (!lod.Check(&why)) throw InputError(why, "point_budget");
  render::Frame frame;
  {
    py::gil_scoped_release release;
    pipeline::RenderView(scan.scan(), CamFromWorld(q, camera.frame), camera.intrinsics, options,
                         lod, &frame);
  }
  const py::ssize_t h = frame.height, w = frame.width;
  return py::make_tuple(OwningArray(std::move(frame.rgb), {h, w, 3}),
                        OwningArray(std::move(frame.depth), {h, w}));
}

// What `autotour probe --json` prints for the same pose and options.
py::dict Probe(Scan& scan, const std::vector<double>& pose, const std::pair<int, int>& size,
               double fov, const std::optional<std::vector<double>>& intrinsics,
               const std::vector<double>& up, int bins, const std::string& spline, double blur,
               const std::string& hessian, double radius, double voxel, std::size_t point_budget,
               double lod_spacing_px, int threads) {
  const pipeline::Camera camera = CameraFrom(size, fov, intrinsics, up);
  const Pose5 q = PoseFrom(pose, "pose");
  control::ExplorerOptions options;
  options.entropy.bins = bins;
  if (spline != "cubic" && spline != "quadratic") {
    throw InputError("spline must be 'quadratic' or 'cubic', not '" + spline + "'", "spline");
  }
  options.entropy.spline =
      spline == "quadratic" ? features::SplineOrder::kQuadratic : features::SplineOrder::kCubic;
  options.entropy.blur_sigma = blur;
  if (hessian == "probability") {
    options.entropy.hessian = features::HessianTerms::kProbability;
  } else if (hessian == "first-order-image") {
    options.entropy.hessian = features::HessianTerms::kFirstOrderImage;
  } else if (hessian == "second-order-image") {
    options.entropy.hessian = features::HessianTerms::kSecondOrderImage;
  } else {
    throw InputError(
        "hessian must be 'second-order-image', 'first-order-image' or 'probability', not '" +
            hessian + "'",
        "hessian");
  }
  options.render.threads = threads;
  options.lod.point_budget = point_budget;
  options.lod.min_spacing_px = lod_spacing_px;
  features::ObstacleOptions obstacles;
  obstacles.radius = radius;
  obstacles.voxel = voxel;
  std::string why;
  if (!options.entropy.Check(&why)) throw InputError(why, "entropy options");
  if (!obstacles.Check(&why)) throw InputError(why, "radius/voxel");
  if (!options.lod.Check(&why)) throw InputError(why, "point_budget");
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    const ScanLock lock(scan);
    j = pipeline::ProbeJson(pipeline::Probe(scan.scene(), camera, q, options, obstacles));
  }
  return ToPython(j).cast<py::dict>();
}

// The small dict a tour's callback receives after each step.
py::dict StepDict(const control::StepRecord& r) {
  py::dict d;
  d["step"] = r.step;
  d["phase"] = control::ToString(r.phase);
  d["pose"] = py::make_tuple(r.pose.eye.x(), r.pose.eye.y(), r.pose.eye.z(), RadToDeg(r.pose.pan),
                             RadToDeg(r.pose.tilt));
  d["entropy"] = r.entropy;
  d["flow_mean"] = r.flow_mean;
  d["step_length"] = r.step_length;
  d["coverage"] = r.coverage;
  d["obstacles"] = r.obstacles;
  d["nearest_obstacle"] = r.nearest_obstacle;
  d["surface_seen"] = r.surface_seen;
  d["recovering"] = r.recovering;
  d["to_goal"] = r.to_goal;
  return d;
}

// What a tour run from Python returns to autotour/__init__.py (the Tour object reads the rest from
// its directory).
py::dict ResultDict(const pipeline::TourResult& result) {
  py::dict d;
  d["out"] = result.out;
  d["steps"] = result.summary.steps;
  d["termination"] = control::ToString(result.summary.termination);
  d["interrupted"] = result.summary.interrupted;
  return d;
}

// A tour into `out` (an empty or new directory unless force): RunTour on this scan, with
// `options` (TourConfig keys, nested or dotted) applied over the defaults, then steps and mode.
// `callback(step_dict)` after each step; False stops the tour. Ctrl-C stops it cleanly too, and
// KeyboardInterrupt is raised once its outputs are written. Returns what RunTour returns.
py::dict Explore(Scan& scan, const py::object& start, std::optional<int> steps,
                 const std::optional<std::string>& mode, const std::string& out,
                 const py::object& callback, const py::dict& options, bool force,
                 const std::pair<int, int>& size, double fov,
                 const std::optional<std::vector<double>>& intrinsics,
                 const std::vector<double>& up, bool auto_up, std::optional<std::uint64_t> seed) {
  pipeline::TourRequest request;
  request.auto_up = auto_up;
  tour::TourConfig& config = request.config;
  // The options first, so that steps and mode given as arguments win (as the CLI's flags do).
  tour::ApplyConfigJson(ToJson(options, ""), &config, "explore options");
  if (steps) config.explorer.steps = *steps;
  // seed as the CLI's --seed: the spacing estimate's sample and the automatic start.
  if (seed) config.spacing.seed = *seed;
  if (mode) {
    if (*mode == "max") {
      config.explorer.mode = control::Mode::kMaximise;
    } else if (*mode == "min") {
      config.explorer.mode = control::Mode::kMinimise;
    } else if (*mode == "alternate") {
      config.explorer.mode = control::Mode::kAlternate;
    } else {
      throw InputError("mode must be 'max', 'min' or 'alternate', not '" + *mode + "'", "mode");
    }
  }
  std::string why;
  if (!config.Check(&why)) throw InputError(why, "explore options");
  request.camera = CameraFrom(size, fov, intrinsics, up);
  if (!start.is_none() &&
      !(py::isinstance<py::str>(start) && start.cast<std::string>() == "auto")) {
    if (py::isinstance<py::str>(start)) {
      throw InputError("start must be None, 'auto' or (x, y, z, pan_deg, tilt_deg), not '" +
                           start.cast<std::string>() + "'",
                       "start");
    }
    request.start = PoseFrom(start.cast<std::vector<double>>(), "start");
  }
  request.auto_start.seed = seed.value_or(1);  // the CLI's default
  request.out = out;
  request.force = force;
  const pipeline::ScanSource& source = scan.scene().source();
  request.scan = source;
  // The spacing estimate is part of the scan: options that change it need the scan read again
  // (a file), which RunTour(request) does; points given as arrays keep the default estimate.
  const bool same_spacing = config.spacing.queries == scan.spacing().queries &&
                            config.spacing.seed == scan.spacing().seed;
  if (!same_spacing && !scan.from_file()) {
    throw InputError(
        "seed and the spacing.* options change the spacing estimate of the points, fixed when "
        "Scan.from_arrays made the scan: leave them at their defaults (seed None or 1)",
        "explore options");
  }

  std::atomic<bool> stop{false};
  std::optional<py::error_already_set> error;  // raised by the callback, or KeyboardInterrupt
  pipeline::TourCallbacks callbacks;
  callbacks.stop = &stop;
  callbacks.on_step = [&](const control::StepRecord& r, const render::Frame&) {
    if (stop.load()) return;
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {  // Ctrl-C (SIGINT's Python handler raised KeyboardInterrupt)
      error.emplace();
      stop.store(true);
      return;
    }
    if (callback.is_none()) return;
    try {
      const py::object result = callback(StepDict(r));
      if (!result.is_none() && !py::bool_(result)) stop.store(true);
    } catch (py::error_already_set& e) {
      error.emplace(std::move(e));
      stop.store(true);
    }
  };
  pipeline::TourResult result;
  {
    py::gil_scoped_release release;
    const ScanLock lock(scan);
    result = same_spacing ? pipeline::RunTour(scan.scene(), request, callbacks)
                          : pipeline::RunTour(request, callbacks);
  }
  if (error) throw std::move(*error);
  py::dict d = ResultDict(result);
  d["start"] = py::make_tuple(result.start.eye.x(), result.start.eye.y(), result.start.eye.z(),
                              RadToDeg(result.start.pan), RadToDeg(result.start.tilt));
  d["planned_steps"] = result.planned_steps;
  const Eigen::Vector3d& u =
      request.auto_up && result.up_choice ? result.up_choice->up : request.camera.frame.up;
  d["up"] = py::make_tuple(u.x(), u.y(), u.z());
  return d;
}

// `autotour export DIR --format F -o OUT` (see autotour.Tour.export).
py::dict ExportTour(const std::string& dir, const std::string& format, const std::string& out,
                    std::optional<std::pair<int, int>> size, std::size_t points, bool force) {
  pipeline::ExportRequest request;
  const auto f = ValueOf(pipeline::kExportFormatNames, format);
  if (!f) {
    throw InputError("format must be one of " + JoinNames(pipeline::kExportFormatNames, ", ") +
                         ", not '" + format + "'",
                     "format");
  }
  request.format = *f;
  request.out = out;
  request.force = force;
  request.points = points;
  if (size) {
    request.width = size->first;
    request.height = size->second;
  }
  pipeline::ExportResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::ExportTour(dir, request);
  }
  py::dict d;
  d["out"] = r.out;
  d["poses"] = r.poses;
  d["images"] = r.images;
  d["points"] = r.points;
  return d;
}

// Continues a stopped tour (`explore --resume DIR`).
py::dict Resume(const std::string& dir, std::optional<int> threads) {
  pipeline::ResumeOverrides overrides;
  overrides.threads = threads;
  std::atomic<bool> stop{false};
  std::optional<py::error_already_set> error;
  pipeline::TourCallbacks callbacks;
  callbacks.stop = &stop;
  callbacks.on_step = [&](const control::StepRecord&, const render::Frame&) {
    if (stop.load()) return;
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      error.emplace();
      stop.store(true);
    }
  };
  pipeline::TourResult result;
  {
    py::gil_scoped_release release;
    result = pipeline::ResumeTour(dir, overrides, callbacks);
  }
  if (error) throw std::move(*error);
  return ResultDict(result);
}

}  // namespace
}  // namespace autotour::python

PYBIND11_MODULE(_autotour, m) {
  using namespace autotour::python;
  namespace at = autotour;
  m.doc() =
      "autotour's C++ core; use the package `autotour` (python/autotour/__init__.py, "
      "docs/python.md)";
  m.attr("__version__") = at::kVersion;

  static py::exception<at::InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const at::InputError& e) {
      PyErr_SetString(input_error.ptr(), at::FormatInputError(e).c_str());
    } catch (const at::InternalError& e) {
      PyErr_SetString(PyExc_RuntimeError, (std::string("internal error: ") + e.what()).c_str());
    }
  });

  m.def(
      "set_log_level",
      [](const std::string& level) {  // see autotour.set_log_level
        if (level == "quiet") {
          at::SetLogLevel(at::LogLevel::kQuiet);
        } else if (level == "warn") {
          at::SetLogLevel(at::LogLevel::kWarn);
        } else if (level == "info") {
          at::SetLogLevel(at::LogLevel::kInfo);
        } else if (level == "debug") {
          at::SetLogLevel(at::LogLevel::kDebug);
        } else {
          throw at::InputError(
              "log level must be 'quiet', 'warn', 'info' or 'debug', not '" + level + "'", "level");
        }
      },
      "Sets what the library logs on stderr: quiet, warn, info or debug");

  py::class_<Scan, std::shared_ptr<Scan>>(
      m, "Scan", "A scan opened for views, probes and tours (autotour.Scan wraps it)")
      .def("info", &Info, "The dict of `autotour info --json` (pipeline::ScanJson)")
      .def(
          "__len__", [](const Scan& s) { return s.scan().size(); }, "The number of points")
      .def("render", &Render, py::arg("pose"), py::arg("size"), py::arg("fov"),
           py::arg("intrinsics"), py::arg("up"), py::arg("projection"), py::arg("splat_scale"),
           py::arg("fill_levels"), py::arg("point_budget"), py::arg("lod_spacing_px"),
           py::arg("far"), py::arg("threads"),
           "(rgb uint8 HxWx3, depth float32 HxW) as `autotour render` (see autotour.Scan.render)")
      .def("probe", &Probe, py::arg("pose"), py::arg("size"), py::arg("fov"), py::arg("intrinsics"),
           py::arg("up"), py::arg("bins"), py::arg("spline"), py::arg("blur"), py::arg("hessian"),
           py::arg("radius"), py::arg("voxel"), py::arg("point_budget"), py::arg("lod_spacing_px"),
           py::arg("threads"), "The dict of `autotour probe --json` (see autotour.Scan.probe)")
      .def("explore", &Explore, py::arg("start"), py::arg("steps"), py::arg("mode"), py::arg("out"),
           py::arg("callback"), py::arg("options"), py::arg("force"), py::arg("size"),
           py::arg("fov"), py::arg("intrinsics"), py::arg("up"), py::arg("auto_up"),
           py::arg("seed"),
           "Runs a tour into `out` (see autotour.Scan.explore); returns out, steps, termination, "
           "interrupted, start, "
           "planned_steps");
  m.def("read_scan", &ReadScan, py::arg("path"), py::arg("drop_invalid"), py::arg("strict"),
        py::arg("no_lod"), py::arg("cache"), py::arg("scan"),
        "Opens a scan file (see autotour.read_scan)");
  m.def("from_arrays", &FromArrays, py::arg("xyz"), py::arg("rgb"), py::arg("name"),
        py::arg("drop_invalid"), py::arg("no_lod"),
        "A scan of NumPy points (see autotour.Scan.from_arrays)");
  m.def("export_tour", &ExportTour, py::arg("dir"), py::arg("format"), py::arg("out"),
        py::arg("size"), py::arg("points"), py::arg("force"),
        "Exports a tour (see autotour.Tour.export)");
  m.def("resume", &Resume, py::arg("dir"), py::arg("threads"),
        "Continues a stopped tour (see autotour.resume)");

  // The defaults of the CLI's options, so that the Python signatures cannot drift from them.
  const at::render::RenderOptions render;
  const at::render::LodOptions lod;
  const at::features::EntropyOptions entropy;
  const at::features::ObstacleOptions obstacles;
  py::dict defaults;
  defaults["splat_scale"] = render.splat_scale;
  defaults["fill_levels"] = render.fill_levels;
  defaults["far"] = render.far;
  defaults["point_budget"] = lod.point_budget;
  defaults["lod_spacing_px"] = lod.min_spacing_px;
  defaults["bins"] = entropy.bins;
  defaults["blur"] = entropy.blur_sigma;
  defaults["radius"] = obstacles.radius;
  defaults["voxel"] = obstacles.voxel;
  m.attr("DEFAULTS") = defaults;
}
