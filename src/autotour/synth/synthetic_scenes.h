#pragma once

// Synthetic coloured point clouds, sampled from simple textured geometry: the project's own
// sample scene (a furnished room with posters, freely licensed because we generate it) and the
// scenes that tests need (a textured plane, the paper's lab room of white walls and posters).
//
// Sampling: every surface is covered by a jittered grid (one uniform random point per
// spacing x spacing cell), colours come from procedural textures. Deterministic for a seed.

#include <cstdint>
#include <functional>

#include "autotour/cloud/point_cloud.h"

namespace autotour::synth {

// An RGB colour, components in [0, 1].
using Rgb = Eigen::Vector3f;
// A texture: colour at surface coordinates (s, t) in metres from the patch's corner.
using Texture = std::function<Rgb(double s, double t)>;

// Appends a rectangle corner + s*axis_s + t*axis_t, s in [0, len_s], t in [0, len_t]
// (axes unit length, world coordinates), sampled with the given spacing.
// `skip(s, t)`, when given, leaves out the samples it returns true for (the wall behind a poster:
// a scanner sees the poster, not the wall under it).
void AddRectangle(const Eigen::Vector3d& corner, const Eigen::Vector3d& axis_s, double len_s,
                  const Eigen::Vector3d& axis_t, double len_t, double spacing,
                  const Texture& texture, std::uint64_t seed, PointCloud* cloud,
                  const std::function<bool(double, double)>& skip = {});

// Appends the side of a vertical cylinder (axis +Z) of `radius` from z0 to z1.
void AddCylinder(const Eigen::Vector3d& base_center, double radius, double height, double spacing,
                 const Texture& texture, std::uint64_t seed, PointCloud* cloud);

// Appends an axis-aligned box's six faces.
void AddBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double spacing,
            const Texture& texture, std::uint64_t seed, PointCloud* cloud);

// Procedural textures (all deterministic).
Texture Solid(const Rgb& colour);
Texture PlasterTexture(const Rgb& base, std::uint64_t seed);  // near-uniform wall, faint noise
// Stucco: smooth fractal noise (3 octaves, the coarsest 1/frequency metres across) added to
// `base` with standard deviation `stddev` (grey, before clamping to [0, 1]): texture everywhere,
// for the tests that measure optical flow on the images (Farneback needs texture where it
// measures).
Texture NoiseTexture(const Rgb& base, float stddev, double frequency, std::uint64_t seed);
Texture WoodPlanks(std::uint64_t seed);  // floor planks along s
Texture PosterTexture(int kind, double width, double height, std::uint64_t seed);  // kind 0..5
Texture CheckerTexture(double square, const Rgb& a, const Rgb& b);

struct RoomOptions {
  double length = 7.0;     // x extent, metres
  double width = 5.0;      // y extent, metres
  double height = 2.8;     // z extent, metres (+Z up, floor at z = 0)
  double spacing = 0.025;  // sampling step, metres
  bool furniture = true;   // table, pillars, bookshelf, rug (false: the paper's bare lab room)
  int posters = 6;         // posters on the walls (0..8)
  std::uint64_t seed = 7;
};

// A closed room, floor at z = 0, x in [0, length], y in [0, width]: off-white plaster walls,
// wooden floor, white ceiling, posters, a door and a window, and (optionally) a table, two
// pillars, a bookshelf with coloured books and a patterned rug.
PointCloud MakeRoom(const RoomOptions& options);

}  // namespace autotour::synth
