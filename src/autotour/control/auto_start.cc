#include "autotour/control/auto_start.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <unordered_map>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/control/explorer.h"
#include "autotour/features/entropy.h"

namespace autotour::control {

bool AutoStartOptions::Check(std::string* why) const {
  bool tilts_ok = !tilts_deg.empty();
  for (double t : tilts_deg) tilts_ok = tilts_ok && std::abs(t) < 89;
  if (eyes < 1 || pans < 1 || !tilts_ok || !(clearance >= 1) ||
      !(min_coverage >= 0 && min_coverage <= 1) || !(band >= 0)) {
    if (why != nullptr) {
      *why = "start: eyes and pans must be >= 1, tilts_deg not empty and each within (-89, 89), clearance >= 1, "
             "min_coverage in [0, 1], band >= 0";
    }
    return false;
  }
  return true;
}

namespace {

double Uniform(std::mt19937_64* rng) { return static_cast<double>((*rng)() >> 11) * 0x1.0p-53; }

// The lowest and highest surface voxel of each column along up (cells of four voxels on the plane
// (f0, l0)).
class Columns {
 public:
  Columns(const features::SurfaceVoxels& voxels, const CameraFrame& frame)
      : frame_(frame), cell_(4.0 * voxels.voxel()) {
    for (std::size_t i = 0; i < voxels.size(); ++i) {
      const Eigen::Vector3d x = voxels.Center(i);
      const double h = x.dot(frame.up);
      auto [it, inserted] = range_.try_emplace(Key(x), h, h);
      if (!inserted) {
        it->second.first = std::min(it->second.first, h);
        it->second.second = std::max(it->second.second, h);
      }
    }
  }
  // Whether the eye is inside the occupied volume (auto_start.h): `margin` above the lowest voxel
  // of its column, below max(the highest - margin, the lowest + band).
  bool Inside(const Eigen::Vector3d& eye, double margin, double band) const {
    const auto it = range_.find(Key(eye));
    if (it == range_.end()) return false;
    const double h = eye.dot(frame_.up), lo = it->second.first, hi = it->second.second;
    return h >= lo + margin && h <= std::max(hi - margin, lo + band);
  }

 private:
  std::int64_t Key(const Eigen::Vector3d& x) const {
    const auto a = static_cast<std::int64_t>(std::floor(x.dot(frame_.f0) / cell_));
    const auto b = static_cast<std::int64_t>(std::floor(x.dot(frame_.l0) / cell_));
    return a * 0x100000000LL + (b & 0xffffffffLL);
  }
  CameraFrame frame_;
  double cell_;
  std::unordered_map<std::int64_t, std::pair<double, double>> range_;
};

}  // namespace

StartChoice Explorer::ChooseStart(const AutoStartOptions& o) const {
  std::string why;
  if (!o.Check(&why)) throw InputError(why, "start options");
  StartChoice best;
  const BoundingBox box = scene_.lod != nullptr ? scene_.lod->box() : ComputeBoundingBox(*scene_.cloud);
  const double diagonal = box.Extent().norm();
  const double band = o.band > 0 ? o.band : 0.25 * diagonal;
  const double safety = options_.controller.safety_distance;
  const Columns columns(*surface_, scene_.frame);
  render::LodRenderer lod_renderer(options_.render, options_.lod);
  render::SplatRenderer renderer(options_.render);
  features::EntropyEvaluator entropy(options_.entropy);
  render::Frame view;
  std::vector<double> scores;
  std::mt19937_64 rng(o.seed);
  const int max_draws = 100 * o.eyes;
  while (best.eyes < o.eyes && best.drawn < max_draws) {
    ++best.drawn;
    const Eigen::Vector3d u(Uniform(&rng), Uniform(&rng), Uniform(&rng));
    Pose5 q;
    q.eye = box.min + u.cwiseProduct(box.Extent());
    if (!columns.Inside(q.eye, o.clearance * safety, band)) continue;
    if (scene_.obstacles != nullptr && scene_.obstacles->Nearest(CamFromWorld(q, scene_.frame)) < o.clearance * safety) {
      continue;
    }
    ++best.eyes;
    const double first_pan = 2.0 * M_PI * Uniform(&rng);
    for (int v = 0; v < o.pans * static_cast<int>(o.tilts_deg.size()); ++v) {
      const int k = v % o.pans;
      q.pan = std::remainder(first_pan + 2.0 * M_PI * k / o.pans, 2.0 * M_PI);
      q.tilt = o.tilts_deg[static_cast<std::size_t>(v / o.pans)] * M_PI / 180.0;
      const Rigid3 cam_from_world = CamFromWorld(q, scene_.frame);
      if (scene_.lod != nullptr) {
        lod_renderer.Render(*scene_.lod, cam_from_world, scene_.intrinsics, &view);
      } else {
        renderer.Render(*scene_.cloud, static_cast<float>(scene_.spacing), cam_from_world, scene_.intrinsics, &view);
      }
      const double coverage = view.Coverage();
      if (coverage < o.min_coverage) continue;
      const double e = entropy.Entropy(view);
      ++best.views;
      scores.push_back(e);
      if (!best.found || e > best.entropy) {
        best.found = true;
        best.pose = q;
        best.entropy = e;
        best.coverage = coverage;
      }
    }
  }
  if (!scores.empty()) {
    std::nth_element(scores.begin(), scores.begin() + scores.size() / 2, scores.end());
    best.entropy_median = scores[scores.size() / 2];
  }
  return best;
}

}  // namespace autotour::control
