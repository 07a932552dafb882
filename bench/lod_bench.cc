// LOD octree benchmark (issue 6). Modes, each measured side by side in one run:
//   lod_bench quality SCAN [--up X,Y,Z] [--poses N] [--budget P] [--px S] [--dump DIR]
//       LOD render vs full render over N random poses (coverage >= 0.5 in the full render):
//       PSNR (RGB) and entropy difference (bits), points drawn, render times.
//   lod_bench build SCAN [--cache DIR] [--threads T] [--heap]
//       read, spacing, octree build into the cache (throughput, peak RSS), then a reload. The
//       points are read into a FileArena in the cache's directory as `autotour` does for the LOD
//       (--heap: into anonymous memory); a thread samples RssAnon every 20 ms for its peak.
//   lod_bench steps SCAN --start X,Y,Z,PAN,TILT [--up X,Y,Z] [--steps N] [--threads T] [--no-lod]
//                  [--leave frontier|entropy]  (the alternate tour's leave phase, default frontier)
//       full control steps (render, entropy with derivatives, obstacles, flow regulation) of the
//       explorer at 320x240: steps/s and per-step wall time, and the last pose (two builds that
//       print the same one took the same path).
//   lod_bench ratio SCAN --against SCAN2 --start X,Y,Z,PAN,TILT [--up X,Y,Z] [--steps N] [--threads
//   T]
//           [--block B] [--warm W]
//       the tours of `steps` on both scans in one process, in turns of B steps (default 30; two
//       threads pass a baton, only one runs at a time), the first W steps of each turn (default
//       5) not timed: the other tour's turn has evicted this one's points from the caches, which
//       a single tour never sees. Each turn's timed steps are then next, within a second, to the
//       other tour's, under the same machine speed, which drifts by +-20 % between separate runs.
//       Per-step medians, their ratio SCAN / SCAN2, and the last poses (as `steps` prints them).
//   lod_bench views SCAN [--start X,Y,Z,PAN,TILT] [--poses N] [--reps R] [--budget P]
//       the LOD render alone at 320x240: the --start pose and random poses (coverage >= 0.3), each
//       rendered R times; the mean of the per-view medians, with selection and splatting.

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/octree_cache.h"
#include "autotour/cloud/spacing.h"
#include "autotour/control/explorer.h"
#include "autotour/features/entropy.h"
#include "autotour/features/obstacle.h"
#include "autotour/io/image_io.h"
#include "autotour/io/read_scan.h"
#include "autotour/pipeline/loaded_scene.h"
#include "autotour/render/lod_traversal.h"

namespace {

using namespace autotour;
using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A /proc/self/status value in MiB ("RssAnon:", "VmHWM:"), or -1.
double StatusMiB(const char* key) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  char line[256];
  double v = -1;
  const std::size_t n = std::strlen(key);
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::strncmp(line, key, n) == 0) v = std::atof(line + n) / 1024.0;
  }
  std::fclose(f);
  return v;
}

// Samples RssAnon (anonymous resident memory: the heap, not the page cache of mapped files)
// every 20 ms while it lives; peak() is the largest sample.
class AnonSampler {
 public:
  AnonSampler()
      : thread_([this] {
          while (!stop_) {
            double v = StatusMiB("RssAnon:");
            double p = peak_.load();
            while (v > p && !peak_.compare_exchange_weak(p, v)) {
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
          }
        }) {}
  ~AnonSampler() {
    stop_ = true;
    thread_.join();
  }
  double peak() const { return peak_.load(); }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<double> peak_{0};
  std::thread thread_;
};

double PeakRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

double Psnr(const render::Frame& a, const render::Frame& b) {
  double se = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = static_cast<double>(a.rgb[i]) - b.rgb[i];
    se += d * d;
  }
  const double mse = se / static_cast<double>(a.rgb.size());
  return mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
}

// PSNR of the luminance after a Gaussian blur of sigma 2 px (the entropy's pre-blur: what the
// controller sees), background included.
double BlurredLuminancePsnr(const render::Frame& a, const render::Frame& b) {
  const int w = a.width, h = a.height, r = 6;
  std::vector<float> k(2 * r + 1);
  float sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5f * i * i / 4.0f);
  for (float& x : k) x /= sum;
  auto blur = [&](const std::vector<float>& in) {
    std::vector<float> tmp(in.size()), out(in.size());
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        float acc = 0;
        for (int i = -r; i <= r; ++i) acc += k[i + r] * in[y * w + std::clamp(x + i, 0, w - 1)];
        tmp[y * w + x] = acc;
      }
    }
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        float acc = 0;
        for (int i = -r; i <= r; ++i) acc += k[i + r] * tmp[std::clamp(y + i, 0, h - 1) * w + x];
        out[y * w + x] = acc;
      }
    }
    return out;
  };
  const std::vector<float> ba = blur(a.luminance), bb = blur(b.luminance);
  double se = 0;
  for (std::size_t i = 0; i < ba.size(); ++i) se += (ba[i] - bb[i]) * (ba[i] - bb[i]);
  const double mse = se / static_cast<double>(ba.size());
  return mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
}

Eigen::Vector3d ParseVec(const std::string& s) {
  Eigen::Vector3d v;
  if (std::sscanf(s.c_str(), "%lf,%lf,%lf", &v.x(), &v.y(), &v.z()) != 3) {
    std::fprintf(stderr, "bad vector %s\n", s.c_str());
    std::exit(2);
  }
  return v;
}

struct Args {
  std::string mode, scan, up = "0,0,1", dump, cache, start, against, leave = "frontier";
  int poses = 50, steps = 200, threads = 0, reps = 15, block = 30, warm = 5;
  std::size_t budget = render::LodOptions{}.point_budget;
  double px = render::LodOptions{}.min_spacing_px;
  bool no_lod = false;
  bool heap = false;
  int max_splat = 24;
};

// The octree of the scan from the cache in --cache DIR (built there if missing or stale), or
// built in memory without --cache. Reads the scan only when `cloud` is non-null or it must build.
Octree OpenTree(const Args& a, io::Scan* scan) {
  const std::string path =
      a.cache.empty()
          ? ""
          : a.cache + "/" + std::filesystem::path(a.scan).filename().string() + ".bench.atlod";
  const OctreeCacheKey key{FingerprintScan(a.scan), 0};
  OctreeOptions options;
  options.threads = a.threads;
  std::string why;
  if (!path.empty()) {
    auto c = LoadOctreeCache(path, key, options, &why);
    if (c) {
      if (scan != nullptr) *scan = io::ReadScan(a.scan);
      return std::move(c->octree);
    }
  }
  io::Scan local = io::ReadScan(a.scan);
  const double spacing = EstimateSpacing(local.cloud).median;
  Octree tree = path.empty()
                    ? Octree::Build(local.cloud, spacing, options)
                    : WriteOctreeCache(path, local.cloud, spacing, key, options, "").octree;
  if (scan != nullptr) *scan = std::move(local);
  return tree;
}

// The scan as the tool opens it (pipeline/): through its LOD octree, cached in --cache DIR or
// built in memory without --cache, or every point with --no-lod.
pipeline::LoadedScene OpenScene(const Args& a, const std::string& path) {
  pipeline::ScanSource source;
  source.path = path;
  source.no_lod = a.no_lod;
  source.cache_dir = a.cache;
  source.octree.threads = a.threads;
  if (a.no_lod || !a.cache.empty()) return pipeline::LoadedScene::Open(source);
  io::Scan scan = io::ReadScan(path);
  return pipeline::LoadedScene(
      pipeline::OpenCloud(std::move(scan.cloud), scan.info, false, source.octree), source);
}

// --start X,Y,Z,PAN,TILT (degrees).
bool ParseStart(const std::string& text, Pose5* start) {
  double pan = 0, tilt = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf,%lf,%lf", &start->eye.x(), &start->eye.y(),
                  &start->eye.z(), &pan, &tilt) != 5) {
    return false;
  }
  start->pan = pan * std::numbers::pi / 180;
  start->tilt = tilt * std::numbers::pi / 180;
  return true;
}

int Quality(const Args& a) {
  io::Scan scan;
  auto t0 = Clock::now();
  const Octree tree = OpenTree(a, &scan);
  const double spacing = tree.spacing();
  std::printf("%s: %zu points, spacing %.4g, octree %zu nodes, %d levels, opened in %.2f s\n",
              a.scan.c_str(), scan.cloud.size(), spacing, tree.nodes().size(), tree.Stats().levels,
              Seconds(t0));
  const BoundingBox box = ComputeBoundingBox(scan.cloud);
  const CameraFrame frame = CameraFrame::FromUp(ParseVec(a.up));
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  std::mt19937_64 rng(20261213u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  render::RenderOptions ro;
  ro.threads = a.threads;
  ro.max_splat_px = a.max_splat;
  render::LodRenderer lod(ro, render::LodOptions{a.budget, a.px});
  render::SplatRenderer full(ro);
  features::EntropyEvaluator entropy;
  render::Frame fa, fb;
  std::vector<double> psnr, dent, drawn, lod_ms, full_ms, blurred;
  int tries = 0;
  while (static_cast<int>(psnr.size()) < a.poses && tries < 100 * a.poses) {
    ++tries;
    Pose5 q;
    q.eye = box.min + (box.max - box.min)
                          .cwiseProduct(Eigen::Vector3d(0.15 + 0.7 * u(rng), 0.15 + 0.7 * u(rng),
                                                        0.15 + 0.7 * u(rng)));
    q.pan = 2 * std::numbers::pi * u(rng);
    q.tilt = 0.6 * (u(rng) - 0.5);
    const Rigid3 cam = CamFromWorld(q, frame);
    t0 = Clock::now();
    full.Render(scan.cloud, static_cast<float>(spacing), cam, K, &fb);
    const double tf = Seconds(t0);
    if (fb.Coverage() < 0.5) continue;
    lod.Render(tree, cam, K, &fa);  // once to fault the pages in (as the tour's previous steps do)
    t0 = Clock::now();
    lod.Render(tree, cam, K, &fa);
    const double tl = Seconds(t0);
    psnr.push_back(Psnr(fa, fb));
    blurred.push_back(BlurredLuminancePsnr(fa, fb));
    dent.push_back(entropy.Entropy(fa) - entropy.Entropy(fb));
    drawn.push_back(static_cast<double>(lod.selection().points));
    lod_ms.push_back(1e3 * tl);
    full_ms.push_back(1e3 * tf);
    if (!a.dump.empty()) {
      std::filesystem::create_directories(a.dump);
      const std::string base = a.dump + "/" + std::to_string(psnr.size() - 1);
      io::WritePng(base + "_lod.png", fa.width, fa.height, 3, fa.rgb.data());
      io::WritePng(base + "_full.png", fb.width, fb.height, 3, fb.rgb.data());
    }
    const render::RenderTimings& rt = lod.renderer().timings();
    std::printf(
        "pose %2zu eye %.2f %.2f %.2f: PSNR %.2f dB, dE %+.4f bits, drawn %.0f (%zu nodes%s), cov "
        "%.3f/%.3f; "
        "LOD ms: select %.2f splat %.2f merge %.2f resolve %.2f fill %.2f\n",
        psnr.size() - 1, q.eye.x(), q.eye.y(), q.eye.z(), psnr.back(), dent.back(), drawn.back(),
        lod.selection().nodes, lod.selection().budget_reached ? ", budget" : "", fa.Coverage(),
        fb.Coverage(), lod.select_ms(), rt.splat_ms, rt.merge_ms, rt.resolve_ms, rt.fill_ms);
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  std::vector<double> abs_dent, mse;
  for (double d : dent) abs_dent.push_back(std::abs(d));
  for (double p : psnr) mse.push_back(255.0 * 255.0 / std::pow(10.0, p / 10.0));
  std::vector<double> sorted = psnr;
  std::sort(sorted.begin(), sorted.end());
  std::printf(
      "PSNR of the mean MSE over the poses %.2f dB; PSNR 10th percentile %.2f dB, median %.2f dB; "
      "poses >= 30 dB: %zu of %zu\n",
      10.0 * std::log10(255.0 * 255.0 / mean(mse)), sorted[sorted.size() / 10],
      sorted[sorted.size() / 2],
      static_cast<std::size_t>(
          std::count_if(psnr.begin(), psnr.end(), [](double p) { return p >= 30.0; })),
      psnr.size());
  std::vector<double> sb = blurred;
  std::sort(sb.begin(), sb.end());
  std::printf(
      "luminance PSNR after the entropy's 2 px blur: mean %.2f dB, min %.2f dB, median %.2f dB; "
      "poses >= 30 dB: %zu of %zu\n",
      mean(blurred), sb.front(), sb[sb.size() / 2],
      static_cast<std::size_t>(
          std::count_if(blurred.begin(), blurred.end(), [](double p) { return p >= 30.0; })),
      blurred.size());
  std::printf(
      "SUMMARY %zu poses: PSNR mean %.2f dB min %.2f dB; |dE| mean %.4f max %.4f bits; drawn mean "
      "%.0f of %zu; "
      "render LOD %.1f ms, full %.1f ms (mean)\n",
      psnr.size(), mean(psnr), *std::min_element(psnr.begin(), psnr.end()), mean(abs_dent),
      *std::max_element(abs_dent.begin(), abs_dent.end()), mean(drawn), tree.size(), mean(lod_ms),
      mean(full_ms));
  return 0;
}

int Build(const Args& a) {
  const AnonSampler anon;
  const std::string dir =
      a.cache.empty() ? std::filesystem::temp_directory_path().string() : a.cache;
  io::ReadOptions read;
  if (!a.heap)
    read.point_storage = std::make_shared<FileArena>(std::filesystem::absolute(dir).string());
  auto t0 = Clock::now();
  io::Scan scan = io::ReadScan(a.scan, read);
  const double read_s = Seconds(t0);
  const double anon_read = anon.peak();
  t0 = Clock::now();
  SpacingOptions so;
  so.threads = a.threads;
  const SpacingEstimate spacing = EstimateSpacing(scan.cloud, so);
  const double spacing_s = Seconds(t0);
  const std::string path =
      dir + "/" + std::filesystem::path(a.scan).filename().string() + ".bench.atlod";
  OctreeCacheKey key{FingerprintScan(a.scan), 0};
  OctreeOptions options;
  options.threads = a.threads;
  const double rss_before = PeakRssMiB();
  t0 = Clock::now();
  {
    const CachedOctree c = WriteOctreeCache(path, scan.cloud, spacing.median, key, options, "");
    const double build_s = Seconds(t0);
    const OctreeStats s = c.octree.Stats();
    std::printf(
        "%s: %zu points (%s); read %.2f s, spacing %.2f s (median %.9g, p90 %.9g); LOD build into "
        "the cache "
        "%.2f s = %.2f M points/s (%zu nodes, %d levels, %.0f MiB); peak RSS %.0f MiB before the "
        "build, "
        "%.0f MiB after; peak RssAnon %.1f MiB after the read, %.0f MiB at the end (point array "
        "%.0f MiB)\n",
        a.scan.c_str(), scan.cloud.size(), a.heap ? "heap" : "file arena", read_s, spacing_s,
        spacing.median, spacing.p90, build_s, scan.cloud.size() / build_s / 1e6, s.nodes, s.levels,
        static_cast<double>(c.file_bytes) / (1 << 20), rss_before, PeakRssMiB(), anon_read,
        anon.peak(), static_cast<double>(scan.cloud.size() * sizeof(Point)) / (1 << 20));
  }
  t0 = Clock::now();
  std::string why;
  const auto loaded = LoadOctreeCache(path, key, options, &why);
  std::printf("reload (validate + map): %.3f s%s\n", Seconds(t0),
              loaded ? "" : (" FAILED: " + why).c_str());
  return 0;
}

int Steps(const Args& a) {
  auto t0 = Clock::now();
  pipeline::LoadedScene loaded = OpenScene(a, a.scan);
  const double load_s = Seconds(t0);
  const pipeline::OpenedScan& opened = loaded.scan();
  const std::optional<Octree>& tree = opened.octree;
  const features::ObstacleOptions oo;
  t0 = Clock::now();
  const control::Scene scene =
      loaded.View({CameraFrame::FromUp(ParseVec(a.up)), Intrinsics::FromFov(320, 240, 60)}, oo);
  const features::ObstacleField& obstacles = *scene.obstacles;
  const double obstacle_s = Seconds(t0);
  control::ExplorerOptions eo;
  eo.steps = a.steps;
  eo.threads = a.threads;
  eo.lod = render::LodOptions{a.budget, a.px};
  eo.leave = a.leave == "entropy" ? control::Leave::kEntropy : control::Leave::kFrontier;
  control::Explorer explorer(scene, eo);
  Pose5 start;
  if (!ParseStart(a.start, &start)) {
    std::fprintf(stderr, "bad --start\n");
    return 2;
  }
  // Breakdown at the start pose: render, entropy with derivatives, one obstacle query (medians of
  // 20).
  {
    const Rigid3 cam = CamFromWorld(start, scene.frame);
    const auto J = CameraTwistFromQDot(start, scene.frame);
    render::RenderOptions ro;
    ro.threads = a.threads;
    features::EntropyEvaluator ev(eo.entropy);
    features::EntropyResult er;
    render::Frame fr;
    std::vector<double> r_ms, e_ms, o_ms;
    std::int64_t near_points = 0;
    for (int k = 0; k < 20; ++k) {
      auto t = Clock::now();
      pipeline::RenderView(opened, cam, scene.intrinsics, ro, eo.lod, &fr);
      r_ms.push_back(1e3 * Seconds(t));
      t = Clock::now();
      ev.Evaluate(fr, scene.intrinsics, J, &er);
      e_ms.push_back(1e3 * Seconds(t));
      t = Clock::now();
      near_points = obstacles.Evaluate(cam).points;
      o_ms.push_back(1e3 * Seconds(t));
    }
    std::sort(r_ms.begin(), r_ms.end());
    std::sort(e_ms.begin(), e_ms.end());
    std::sort(o_ms.begin(), o_ms.end());
    std::printf(
        "at the start pose: render %.2f ms (%zu points drawn), entropy+derivatives %.2f ms, "
        "obstacle query %.2f ms "
        "(%lld points within the radius)\n",
        r_ms[10], pipeline::RenderView(opened, cam, scene.intrinsics, ro, eo.lod, &fr), e_ms[10],
        o_ms[10], static_cast<long long>(near_points));
  }
  std::vector<double> step_ms;
  auto last = Clock::now();
  Pose5 last_pose = start;
  double entropy_sum = 0;
  const control::ExplorerSummary s =
      explorer.Run(start, [&](const control::StepRecord& r, const render::Frame&) {
        last_pose = r.pose;
        entropy_sum += r.entropy;
        const auto now = Clock::now();
        step_ms.push_back(std::chrono::duration<double, std::milli>(now - last).count());
        last = now;
      });
  std::sort(step_ms.begin(), step_ms.end());
  // The path, to check that two builds took the same one (a timing compares like with like).
  std::printf("last pose %.9f %.9f %.9f %.9f %.9f, entropy sum %.9f\n", last_pose.eye.x(),
              last_pose.eye.y(), last_pose.eye.z(), last_pose.pan, last_pose.tilt, entropy_sum);
  std::printf(
      "%s (%s, %d threads): %zu points, load %.2f s, obstacle index %.2f s; %d steps in %.2f s = "
      "%.1f steps/s; "
      "step median %.2f ms, p90 %.2f ms; termination %s\n",
      a.scan.c_str(), tree ? "LOD" : "every point", a.threads, opened.size(), load_s, obstacle_s,
      s.steps, s.control_seconds, s.steps / s.control_seconds, step_ms[step_ms.size() / 2],
      step_ms[step_ms.size() * 9 / 10], control::ToString(s.termination));
  return 0;
}

// Render time alone, for comparing renderer builds side by side: --poses views (the --start pose,
// then random poses with coverage >= 0.3), each rendered --reps times; per view the median.
int Views(const Args& a) {
  const Octree tree = OpenTree(a, nullptr);
  const CameraFrame frame = CameraFrame::FromUp(ParseVec(a.up));
  const Intrinsics K = Intrinsics::FromFov(320, 240, 60);
  render::RenderOptions ro;
  ro.threads = a.threads;
  render::LodRenderer lod(ro, render::LodOptions{a.budget, a.px});
  render::Frame f;
  const BoundingBox box = tree.box();
  std::mt19937_64 rng(20261213u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double sum = 0, sum_select = 0, sum_splat = 0;
  std::size_t points = 0;
  int poses = 0;
  for (int k = 0; poses < a.poses && k < 100 * a.poses; ++k) {
    Pose5 q;
    if (k == 0 && !a.start.empty()) {
      if (!ParseStart(a.start, &q)) {
        std::fprintf(stderr, "bad --start\n");
        return 2;
      }
    } else {
      q.eye = box.min + (box.max - box.min)
                            .cwiseProduct(Eigen::Vector3d(0.15 + 0.7 * u(rng), 0.15 + 0.7 * u(rng),
                                                          0.15 + 0.7 * u(rng)));
      q.pan = 2 * std::numbers::pi * u(rng);
      q.tilt = 0.6 * (u(rng) - 0.5);
    }
    const Rigid3 cam = CamFromWorld(q, frame);
    lod.Render(tree, cam, K, &f);
    if (f.Coverage() < 0.3) continue;
    std::vector<double> ms, sel, spl;
    for (int r = 0; r < a.reps; ++r) {
      const auto t0 = Clock::now();
      lod.Render(tree, cam, K, &f);
      ms.push_back(1e3 * Seconds(t0));
      sel.push_back(lod.select_ms());
      spl.push_back(lod.renderer().timings().splat_ms);
    }
    std::sort(sel.begin(), sel.end());
    std::sort(spl.begin(), spl.end());
    sum_select += sel[sel.size() / 2];
    sum_splat += spl[spl.size() / 2];
    std::sort(ms.begin(), ms.end());
    sum += ms[ms.size() / 2];
    points += lod.selection().points;
    ++poses;
  }
  std::printf(
      "%d views of %s: render %.2f ms per view (mean of the medians of %d; selection %.2f, "
      "splatting %.2f), "
      "%.0f points drawn per view\n",
      poses, a.scan.c_str(), sum / poses, a.reps, sum_select / poses, sum_splat / poses,
      static_cast<double>(points) / poses);
  return 0;
}

// Two tours in turns: see the top of the file.
int Ratio(const Args& a) {
  if (a.against.empty() || a.block < 1 || a.warm < 0 || a.warm >= a.block) {
    std::fprintf(stderr, "ratio needs --against SCAN, --block >= 1 and 0 <= --warm < --block\n");
    return 2;
  }
  Pose5 start;
  if (!ParseStart(a.start, &start)) {
    std::fprintf(stderr, "bad --start\n");
    return 2;
  }
  struct Side {
    std::string scan;
    std::unique_ptr<pipeline::LoadedScene> loaded;
    control::Scene scene;
    std::vector<double> ms;  // timed steps
    Pose5 last;
    double entropy_sum = 0;
    int steps = 0;
  };
  Side sides[2];
  sides[0].scan = a.scan;
  sides[1].scan = a.against;
  for (Side& s : sides) {
    s.loaded = std::make_unique<pipeline::LoadedScene>(OpenScene(a, s.scan));
    s.scene =
        s.loaded->View({CameraFrame::FromUp(ParseVec(a.up)), Intrinsics::FromFov(320, 240, 60)},
                       features::ObstacleOptions{});
    s.last = start;
  }
  std::mutex mutex;
  std::condition_variable cv;
  int turn = 0;
  bool done[2] = {false, false};
  auto tour = [&](int k) {
    Side& s = sides[k];
    control::ExplorerOptions eo;
    eo.steps = a.steps;
    eo.threads = a.threads;
    eo.lod = render::LodOptions{a.budget, a.px};
    eo.leave = a.leave == "entropy" ? control::Leave::kEntropy : control::Leave::kFrontier;
    control::Explorer explorer(s.scene, eo);
    auto wait_turn = [&] {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [&] { return turn == k || done[1 - k]; });
    };
    auto pass = [&](bool finished) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        turn = 1 - k;
        done[k] = done[k] || finished;
      }
      cv.notify_all();
    };
    wait_turn();
    auto last = Clock::now();
    explorer.Run(start, [&](const control::StepRecord& r, const render::Frame&) {
      const auto now = Clock::now();
      if (s.steps % a.block >= a.warm)
        s.ms.push_back(std::chrono::duration<double, std::milli>(now - last).count());
      ++s.steps;
      s.last = r.pose;
      s.entropy_sum += r.entropy;
      if (s.steps % a.block == 0) {
        pass(false);
        wait_turn();
      }
      last = Clock::now();
    });
    pass(true);
  };
  std::thread other(tour, 1);
  tour(0);
  other.join();
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  for (const Side& s : sides) {
    std::printf(
        "%s: %d steps (%zu timed), step median %.2f ms; last pose %.9f %.9f %.9f %.9f %.9f, "
        "entropy sum %.9f\n",
        s.scan.c_str(), s.steps, s.ms.size(), median(s.ms), s.last.eye.x(), s.last.eye.y(),
        s.last.eye.z(), s.last.pan, s.last.tilt, s.entropy_sum);
  }
  std::printf(
      "step median ratio %.3f (%d-step tours in turns of %d steps, %d untimed; %d threads)\n",
      median(sides[0].ms) / median(sides[1].ms), a.steps, a.block, a.warm, a.threads);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(
        stderr,
        "usage: lod_bench quality|build|steps SCAN [options] (see the top of lod_bench.cc)\n");
    return 2;
  }
  Args a;
  a.mode = argv[1];
  a.scan = argv[2];
  for (int i = 3; i < argc; ++i) {
    const std::string f = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", f.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (f == "--up")
      a.up = next();
    else if (f == "--poses")
      a.poses = std::stoi(next());
    else if (f == "--budget")
      a.budget = std::stoul(next());
    else if (f == "--px")
      a.px = std::stod(next());
    else if (f == "--dump")
      a.dump = next();
    else if (f == "--cache")
      a.cache = next();
    else if (f == "--threads")
      a.threads = std::stoi(next());
    else if (f == "--start")
      a.start = next();
    else if (f == "--against")
      a.against = next();
    else if (f == "--block")
      a.block = std::stoi(next());
    else if (f == "--warm")
      a.warm = std::stoi(next());
    else if (f == "--steps")
      a.steps = std::stoi(next());
    else if (f == "--reps")
      a.reps = std::stoi(next());
    else if (f == "--no-lod")
      a.no_lod = true;
    else if (f == "--leave")
      a.leave = next();
    else if (f == "--heap")
      a.heap = true;
    else if (f == "--max-splat")
      a.max_splat = std::stoi(next());
    else {
      std::fprintf(stderr, "unknown option %s\n", f.c_str());
      return 2;
    }
  }
  if (a.mode == "quality") return Quality(a);
  if (a.mode == "build") return Build(a);
  if (a.mode == "steps") return Steps(a);
  if (a.mode == "views") return Views(a);
  if (a.mode == "ratio") return Ratio(a);
  std::fprintf(stderr, "unknown mode %s\n", a.mode.c_str());
  return 2;
}
