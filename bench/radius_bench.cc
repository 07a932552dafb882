// Radius-search benchmark (spatial index of the obstacle cost, paper Eq. 3). Compares, side by
// side in one run, on the 6 M-point cathedral (../shared/data/cathedral_sibenik/sibenik.ply) or,
// when it is absent, a synthetic room of ~5 M points:
//   * autotour::SpatialGrid (cloud/spatial_grid.h): build, RadiusSearch (indices), CountInRadius,
//     ForEachInRadius (index + squared distance), Nearest, at several cell sizes;
//   * nanoflann's KDTreeSingleIndexAdaptor (leaf 10, unsorted radius search, float L2; its dataset
//     adaptor reads our points, no copy), when libnanoflann-dev is installed;
//   * Open3D's KDTreeFlann::SearchRadius (on an open3d::geometry::PointCloud copy), when Open3D
//     is found at configure time;
//   * brute force over all points on a few queries;
//   * autotour::features::ObstacleField: build and Evaluate at the same positions.
// Queries: uniform random eye positions inside the nave (x in [-15, 15], y in [-3, 3],
// z in [0.5, 3]), radius 1 m, fixed seed; every method answers the same queries, single-threaded.
// The machine is shared (2 vCPUs), so the query passes of all methods are interleaved, round after
// round, and each method keeps its best round: ratios compare figures taken side by side. Builds
// are interleaved the same way (best of --build-reps rounds). Prints markdown tables with ratios.
//
// Usage: radius_bench [--scan PATH] [--queries N] [--radius R] [--brute N] [--rounds R]
//                     [--build-reps B]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/cloud/spatial_grid.h"
#include "autotour/features/obstacle.h"
#include "autotour/io/read_scan.h"
#include "autotour/synth/synthetic_scenes.h"
#ifdef AUTOTOUR_HAVE_NANOFLANN
#include <nanoflann.hpp>
#endif
#ifdef AUTOTOUR_HAVE_OPEN3D
#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>
#endif

namespace {

using Clock = std::chrono::steady_clock;
using autotour::PointCloud;

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Best (minimum) over `reps` runs of fn(), seconds per run.
template <typename Fn>
double TimeBest(int reps, Fn&& fn) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    fn();
    best = std::min(best, Seconds(t0));
  }
  return best;
}

#ifdef AUTOTOUR_HAVE_NANOFLANN
// nanoflann's dataset adaptor over our points (no copy, like the grid).
struct CloudAdaptor {
  const PointCloud* cloud;
  std::size_t kdtree_get_point_count() const { return cloud->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const {
    const autotour::Point& p = cloud->points[i];
    return dim == 0 ? p.x : dim == 1 ? p.y : p.z;
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using NanoTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>,
                                        CloudAdaptor, 3, std::uint32_t>;
#endif

// One query pass over all the queries; `result` is the mean count it found (for the table).
struct Pass {
  std::string name;
  std::function<double()> run;  // returns the mean number of points found per query
  double best_s = std::numeric_limits<double>::infinity();
  double found = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  std::string scan_path = AUTOTOUR_DEFAULT_SCAN;
  int n_queries = 2000, n_brute = 20, rounds = 5, build_reps = 3;
  double radius = 1.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--scan"))
      scan_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--queries"))
      n_queries = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--radius"))
      radius = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--brute"))
      n_brute = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--rounds"))
      rounds = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--build-reps"))
      build_reps = std::atoi(argv[i + 1]);
  }

  // The scene and the query box.
  PointCloud cloud;
  Eigen::Vector3d qmin(-15, -3, 0.5), qmax(15, 3, 3);
  std::string scene;
  if (std::filesystem::exists(scan_path)) {
    const auto t0 = Clock::now();
    cloud = autotour::io::ReadScan(scan_path).cloud;
    scene = scan_path;
    std::fprintf(stderr, "loaded %zu points in %.2f s\n", cloud.size(), Seconds(t0));
  } else {
    autotour::synth::RoomOptions room;
    room.spacing = 0.005;
    cloud = autotour::synth::MakeRoom(room);
    qmin = Eigen::Vector3d(0.5, 0.5, 0.5);
    qmax = Eigen::Vector3d(room.length - 0.5, room.width - 0.5, 2.3);
    scene = "synthetic room (spacing 5 mm; " + scan_path + " is absent)";
  }
  std::mt19937_64 rng(20261213);
  std::vector<Eigen::Vector3d> queries(static_cast<std::size_t>(n_queries));
  for (auto& q : queries) {
    for (int a = 0; a < 3; ++a)
      q[a] = std::uniform_real_distribution<double>(qmin[a], qmax[a])(rng);
  }
  std::uniform_real_distribution<double> pan(-3.14159, 3.14159);
  std::vector<autotour::Rigid3> poses;
  for (const auto& q : queries) {
    poses.push_back(autotour::CamFromWorld(autotour::Pose5{q, pan(rng), 0.1}, {}));
  }
  const double nq = static_cast<double>(queries.size());
  std::vector<Pass> passes;
  double sink = 0.0;  // keeps results alive

  // ---- SpatialGrid at several cell sizes ----
  const std::vector<double> cells_per_radius = {1, 2, 3, 4, 5, 6, 8};
  auto default_grid_index = [](double c) { return c == 4.0; };  // r/4, the default
  std::vector<std::unique_ptr<autotour::SpatialGrid>> grids;
  std::vector<double> grid_build;
  for (const double c : cells_per_radius) {
    autotour::SpatialGridOptions o;
    o.radius = radius;
    o.cell_size = radius / c;
    std::unique_ptr<autotour::SpatialGrid> grid;
    grid_build.push_back(TimeBest(default_grid_index(c) ? 1 : build_reps, [&] {
      grid.reset();
      grid = std::make_unique<autotour::SpatialGrid>(cloud, o);
    }));
    grids.push_back(std::move(grid));
  }
  std::vector<std::vector<std::uint32_t>> buffers(grids.size());
  for (std::size_t g = 0; g < grids.size(); ++g) {
    const autotour::SpatialGrid* grid = grids[g].get();
    std::vector<std::uint32_t>* found = &buffers[g];
    const std::string tag = "r/" + std::to_string(static_cast<int>(cells_per_radius[g]));
    passes.push_back({"grid " + tag + " RadiusSearch", [&, grid, found] {
                        std::size_t n = 0;
                        for (const auto& q : queries) n += grid->RadiusSearch(q, radius, found);
                        return static_cast<double>(n) / nq;
                      }});
    passes.push_back({"grid " + tag + " CountInRadius", [&, grid] {
                        std::size_t n = 0;
                        for (const auto& q : queries) n += grid->CountInRadius(q, radius);
                        return static_cast<double>(n) / nq;
                      }});
    passes.push_back({"grid " + tag + " ForEachInRadius", [&, grid] {
                        std::size_t n = 0;
                        for (const auto& q : queries) {
                          grid->ForEachInRadius(q, radius, [&](std::uint32_t, double d2) {
                            sink += d2;
                            ++n;
                          });
                        }
                        return static_cast<double>(n) / nq;
                      }});
    passes.push_back({"grid " + tag + " Nearest", [&, grid] {
                        for (const auto& q : queries) sink += grid->Nearest(q)->distance;
                        return 1.0;
                      }});
    passes.push_back({"grid " + tag + " Nearest within r", [&, grid] {
                        double n = 0;
                        for (const auto& q : queries) {
                          const auto nn = grid->Nearest(q, radius);
                          n += nn ? 1.0 : 0.0;
                        }
                        return n / nq;
                      }});
  }
  const std::size_t default_grid = 3;  // r/4, the default
  // Reference counts (default grid) for the agreement checks.
  std::vector<std::size_t> reference(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    reference[i] = grids[default_grid]->CountInRadius(queries[i], radius);
  }

  // ---- nanoflann ----
#ifdef AUTOTOUR_HAVE_NANOFLANN
  double nano_build = -1.0;
  std::size_t nano_differ = 0;
  const CloudAdaptor adaptor{&cloud};
  std::unique_ptr<NanoTree> nano;
  nano_build = TimeBest(1, [&] {
    nano.reset();
    nano = std::make_unique<NanoTree>(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  });
  std::vector<std::pair<std::uint32_t, float>> matches;
  passes.push_back({"nanoflann radiusSearch", [&] {
                      std::size_t n = 0;
                      const float r2 = static_cast<float>(radius * radius);
                      for (const auto& qw : queries) {
                        const Eigen::Vector3f q = (qw - cloud.origin).cast<float>();
                        n += nano->radiusSearch(q.data(), r2, matches,
                                                nanoflann::SearchParams(32, 0, false));
                      }
                      return static_cast<double>(n) / nq;
                    }});
  passes.push_back({"nanoflann knnSearch k=1", [&] {
                      std::uint32_t idx = 0;
                      float d2 = 0;
                      for (const auto& qw : queries) {
                        const Eigen::Vector3f q = (qw - cloud.origin).cast<float>();
                        nano->knnSearch(q.data(), 1, &idx, &d2);
                        sink += d2;
                      }
                      return 1.0;
                    }});
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Eigen::Vector3f q = (queries[i] - cloud.origin).cast<float>();
    const std::size_t n = nano->radiusSearch(q.data(), static_cast<float>(radius * radius), matches,
                                             nanoflann::SearchParams(32, 0, false));
    nano_differ += n != reference[i];
  }
#endif

  // ---- Open3D ----
#ifdef AUTOTOUR_HAVE_OPEN3D
  double o3d_build = -1.0;
  std::size_t o3d_differ = 0;
  open3d::geometry::PointCloud pc;
  pc.points_.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) pc.points_[i] = cloud.WorldPosition(i);
  open3d::geometry::KDTreeFlann o3d_tree;
  o3d_build = TimeBest(1, [&] { o3d_tree.SetGeometry(pc); });
  std::vector<int> o3d_idx;
  std::vector<double> o3d_d2;
  passes.push_back({"Open3D SearchRadius", [&] {
                      std::size_t n = 0;
                      for (const auto& q : queries) {
                        n += static_cast<std::size_t>(
                            o3d_tree.SearchRadius(q, radius, o3d_idx, o3d_d2));
                      }
                      return static_cast<double>(n) / nq;
                    }});
  for (std::size_t i = 0; i < queries.size(); ++i) {
    o3d_differ += static_cast<std::size_t>(
                      o3d_tree.SearchRadius(queries[i], radius, o3d_idx, o3d_d2)) != reference[i];
  }
#endif

  // ---- ObstacleField ----
  std::vector<std::unique_ptr<autotour::features::ObstacleField>> fields;
  std::vector<double> field_build;
  for (const double voxel : {0.05, 0.0}) {
    autotour::features::ObstacleOptions o;
    o.radius = radius;
    o.voxel = voxel;
    std::unique_ptr<autotour::features::ObstacleField> field;
    field_build.push_back(TimeBest(1, [&] {
      field.reset();
      field = std::make_unique<autotour::features::ObstacleField>(cloud, o);
    }));
    fields.push_back(std::move(field));
  }
  double field_voxels[2] = {0, 0};
  for (std::size_t f = 0; f < fields.size(); ++f) {
    const autotour::features::ObstacleField* field = fields[f].get();
    double* voxels = &field_voxels[f];
    passes.push_back(
        {f == 0 ? "ObstacleField::Evaluate voxel 5 cm" : "ObstacleField::Evaluate voxel 0",
         [&, field, voxels] {
           double n = 0;
           *voxels = 0;
           for (const auto& pose : poses) {
             const auto c = field->Evaluate(pose);
             sink += c.cost;
             n += static_cast<double>(c.points);
             *voxels += static_cast<double>(c.voxels);
           }
           *voxels /= nq;
           return n / nq;
         }});
  }

  // ---- builds, interleaved: each closure rebuilds one structure and returns its build time ----
  autotour::SpatialGridOptions default_options;
  default_options.radius = radius;
  std::unique_ptr<autotour::SpatialGrid> scratch_grid;
  std::vector<std::pair<double*, std::function<double()>>> builds;
  builds.push_back({&grid_build[default_grid], [&] {
                      scratch_grid.reset();
                      const auto t0 = Clock::now();
                      scratch_grid =
                          std::make_unique<autotour::SpatialGrid>(cloud, default_options);
                      return Seconds(t0);
                    }});
#ifdef AUTOTOUR_HAVE_NANOFLANN
  builds.push_back({&nano_build, [&] {
                      nano.reset();
                      const auto t0 = Clock::now();
                      nano = std::make_unique<NanoTree>(
                          3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
                      return Seconds(t0);
                    }});
#endif
#ifdef AUTOTOUR_HAVE_OPEN3D
  builds.push_back({&o3d_build, [&] {
                      const auto t0 = Clock::now();
                      o3d_tree.SetGeometry(pc);
                      return Seconds(t0);
                    }});
#endif
  for (std::size_t f = 0; f < fields.size(); ++f) {
    builds.push_back({&field_build[f], [&, f] {
                        const auto options = fields[f]->options();
                        fields[f].reset();
                        const auto t0 = Clock::now();
                        fields[f] =
                            std::make_unique<autotour::features::ObstacleField>(cloud, options);
                        return Seconds(t0);
                      }});
  }
  for (int r = 0; r < build_reps; ++r) {
    for (auto& [best, run] : builds) *best = std::min(*best, run());
  }
  scratch_grid.reset();

  // ---- interleaved rounds ----
  for (int round = 0; round < rounds; ++round) {
    for (Pass& p : passes) {
      const auto t0 = Clock::now();
      p.found = p.run();
      p.best_s = std::min(p.best_s, Seconds(t0));
    }
  }
  auto us = [&](const std::string& name) {
    for (const Pass& p : passes) {
      if (p.name == name) return 1e6 * p.best_s / nq;
    }
    return 0.0;
  };
  auto found = [&](const std::string& name) {
    for (const Pass& p : passes) {
      if (p.name == name) return p.found;
    }
    return 0.0;
  };

  // ---- brute force (a few queries, after the rounds) ----
  const std::size_t nb = std::min<std::size_t>(static_cast<std::size_t>(n_brute), queries.size());
  std::size_t brute_total = 0, brute_differ = 0;
  const double brute_s =
      TimeBest(1,
               [&] {
                 for (std::size_t i = 0; i < nb; ++i) {
                   const Eigen::Vector3d q = queries[i] - cloud.origin;
                   std::size_t n = 0;
                   for (const autotour::Point& p : cloud.points) {
                     n += autotour::SquaredDistance(p, q) <= radius * radius ? 1 : 0;
                   }
                   brute_total += n;
                   brute_differ += n != reference[i];
                 }
               }) /
      static_cast<double>(nb);

  // ---- tables ----
  std::printf(
      "## Radius search r = %.2f m: %zu points, %d queries, best of %d interleaved rounds\n\n"
      "scene: %s\n\n",
      radius, cloud.size(), n_queries, rounds, scene.c_str());
  std::printf(
      "### SpatialGrid by cell size (us per query)\n\n| cell | build s | occupied cells | "
      "index MB | RadiusSearch | CountInRadius | ForEachInRadius | Nearest | Nearest within r |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t g = 0; g < grids.size(); ++g) {
    const std::string tag = "r/" + std::to_string(static_cast<int>(cells_per_radius[g]));
    std::printf("| %s = %.3f%s | %.3f | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n",
                tag.c_str(), grids[g]->cell_size(), g == default_grid ? " (default)" : "",
                grid_build[g], grids[g]->occupied_cells(), grids[g]->memory_bytes() / 1e6,
                us("grid " + tag + " RadiusSearch"), us("grid " + tag + " CountInRadius"),
                us("grid " + tag + " ForEachInRadius"), us("grid " + tag + " Nearest"),
                us("grid " + tag + " Nearest within r"));
  }
  const double ours_us = us("grid r/4 RadiusSearch");
  const double ours_build = grid_build[default_grid];
  const double neighbours = found("grid r/4 RadiusSearch");
  std::printf(
      "\n### Side by side (r = %.2f m, mean %.0f neighbours)\n\n| method | build s | us / query | "
      "query time / SpatialGrid RadiusSearch | build time / SpatialGrid | note |\n"
      "|---|---|---|---|---|---|\n",
      radius, neighbours);
  auto row = [&](const char* name, double build, double t, const std::string& note) {
    char b[32] = "-", br[32] = "-";
    if (build >= 0) {
      std::snprintf(b, sizeof b, "%.3f", build);
      std::snprintf(br, sizeof br, "%.1fx", build / ours_build);
    }
    std::printf("| %s | %s | %.1f | %.2fx | %s | %s |\n", name, b, t, t / ours_us, br,
                note.c_str());
  };
  row("autotour SpatialGrid RadiusSearch (cell r/4)", ours_build, ours_us,
      "indices, unsorted, exact (double)");
  row("autotour SpatialGrid CountInRadius", -1, us("grid r/4 CountInRadius"), "count only");
  row("autotour SpatialGrid ForEachInRadius", -1, us("grid r/4 ForEachInRadius"),
      "index + squared distance");
#ifdef AUTOTOUR_HAVE_NANOFLANN
  row("nanoflann 1.4.3 radiusSearch (leaf 10)", nano_build, us("nanoflann radiusSearch"),
      "unsorted, float L2; " + std::to_string(nano_differ) + " of " + std::to_string(n_queries) +
          " queries differ by boundary points");
#else
  std::printf("| nanoflann | - | - | - | - | not installed (apt-get install libnanoflann-dev) |\n");
#endif
#ifdef AUTOTOUR_HAVE_OPEN3D
  row("Open3D 0.16 KDTreeFlann::SearchRadius", o3d_build, us("Open3D SearchRadius"),
      "sorted, on a double copy of the points; " + std::to_string(o3d_differ) + " queries differ");
#else
  std::printf("| Open3D | - | - | - | - | not found at configure time |\n");
#endif
  row("brute force (double)", -1, 1e6 * brute_s,
      std::to_string(nb) + " queries, " + std::to_string(brute_differ) + " differ from the grid");
  std::printf("\n### Nearest point\n\n| method | us / query | ratio |\n|---|---|---|\n");
  std::printf("| SpatialGrid Nearest (unbounded) | %.1f | 1.00x |\n", us("grid r/4 Nearest"));
  std::printf("| SpatialGrid Nearest within r | %.1f | %.2fx |\n", us("grid r/4 Nearest within r"),
              us("grid r/4 Nearest within r") / us("grid r/4 Nearest"));
#ifdef AUTOTOUR_HAVE_NANOFLANN
  std::printf("| nanoflann knnSearch k = 1 | %.1f | %.2fx |\n", us("nanoflann knnSearch k=1"),
              us("nanoflann knnSearch k=1") / us("grid r/4 Nearest"));
#endif
  std::printf(
      "\n### ObstacleField (O, gradient, counts, nearest) at the same eye positions\n\n"
      "| voxel | build s | us / Evaluate | obstacles summed | points counted | Evaluate / "
      "RadiusSearch |\n"
      "|---|---|---|---|---|---|\n");
  const char* names[2] = {"ObstacleField::Evaluate voxel 5 cm", "ObstacleField::Evaluate voxel 0"};
  const char* labels[2] = {"5 cm (default)", "0 (raw, paper)"};
  for (int f = 0; f < 2; ++f) {
    std::printf("| %s | %.3f | %.1f | %.0f | %.0f | %.2fx |\n", labels[f], field_build[f],
                us(names[f]), field_voxels[f], found(names[f]), us(names[f]) / ours_us);
  }
  if (sink == 42.0) std::printf("\n");
  return 0;
}
