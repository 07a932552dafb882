#include "autotour/control/auto_start.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "autotour/control/explorer.h"
#include "autotour/core/error.h"
#include "autotour/core/random.h"
#include "autotour/features/entropy.h"

namespace autotour::control {

bool AutoStartOptions::Check(std::string* why) const {
  bool tilts_ok = !tilts_deg.empty();
  for (double t : tilts_deg) tilts_ok = tilts_ok && std::abs(t) < 89;
  if (eyes < 1 || pans < 1 || !tilts_ok || !(clearance >= 1) ||
      !(min_coverage >= 0 && min_coverage <= 1) || !(band >= 0)) {
    if (why != nullptr) {
      *why =
          "start: eyes and pans must be >= 1, tilts_deg not empty and each within (-89, 89), "
          "clearance >= 1, "
          "min_coverage in [0, 1], band >= 0";
    }
    return false;
  }
  return true;
}

StartChoice Explorer::ChooseStart(const AutoStartOptions& o) const {
  std::string why;
  if (!o.Check(&why)) throw InputError(why, "start options");
  StartChoice best;
  const BoundingBox box =
      scene_.lod != nullptr ? scene_.lod->box() : ComputeBoundingBox(*scene_.cloud);
  const double diagonal = box.Extent().norm();
  const double band = o.band > 0 ? o.band : 0.25 * diagonal;
  const double safety = options_.controller.safety_distance;
  const features::FloorMap& columns = *floors_;
  const double margin = o.clearance * safety;
  // Inside the occupied volume (auto_start.h); walking (ExplorerOptions::style), within the band
  // above the floor.
  auto inside = [&](const Eigen::Vector3d& eye) {
    const auto c = columns.Column(eye, 0);
    if (!c) return false;
    const double h = columns.Height(eye), lo = c->first, hi = c->second;
    if (options_.style == Style::kWalk) {
      const double f = columns.Floor(eye, options_.walk.step, 0);
      return h >= f + options_.walk.low && h <= f + options_.walk.high;
    }
    return h >= lo + margin && h <= std::max(hi - margin, lo + band);
  };
  SceneRenderer views(scene_, options_.render, options_.lod);
  features::EntropyEvaluator entropy(options_.entropy);
  render::Frame view;
  std::vector<double> scores;
  Pose5 fallback;
  double fallback_coverage = 0.0, fallback_entropy = 0.0;
  std::mt19937_64 rng(o.seed);
  const int max_draws = 100 * o.eyes;
  while (best.eyes < o.eyes && best.drawn < max_draws) {
    ++best.drawn;
    const Eigen::Vector3d u = UniformUnitCube(&rng);
    Pose5 q;
    q.eye = box.min + u.cwiseProduct(box.Extent());
    if (!inside(q.eye)) continue;
    if (scene_.obstacles != nullptr &&
        scene_.obstacles->Nearest(CamFromWorld(q, scene_.frame)) < o.clearance * safety) {
      continue;
    }
    ++best.eyes;
    const double first_pan = 2.0 * M_PI * UniformUnit(&rng);
    for (int v = 0; v < o.pans * static_cast<int>(o.tilts_deg.size()); ++v) {
      const int k = v % o.pans;
      q.pan = std::remainder(first_pan + 2.0 * M_PI * k / o.pans, 2.0 * M_PI);
      q.tilt = o.tilts_deg[static_cast<std::size_t>(v / o.pans)] * M_PI / 180.0;
      const Rigid3 cam_from_world = CamFromWorld(q, scene_.frame);
      views.Render(cam_from_world, scene_.intrinsics, &view);
      const double coverage = view.Coverage();
      const bool counts = coverage >= o.min_coverage;
      if (!counts && coverage <= fallback_coverage) continue;
      const double e = entropy.Entropy(view);
      if (coverage > fallback_coverage) {
        fallback_coverage = coverage;
        fallback = q;
        fallback_entropy = e;
      }
      if (!counts) continue;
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
  if (!best.found && fallback_coverage >= 0.05) {
    best.found = true;
    best.relaxed = true;
    best.pose = fallback;
    best.coverage = fallback_coverage;
    best.entropy = best.entropy_median = fallback_entropy;
  }
  if (!scores.empty()) {
    std::nth_element(scores.begin(), scores.begin() + scores.size() / 2, scores.end());
    best.entropy_median = scores[scores.size() / 2];
  }
  return best;
}

}  // namespace autotour::control
