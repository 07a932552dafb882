#include "autotour/synth/synthetic_scenes.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace autotour::synth {
namespace {

// Hash-based value noise in [0, 1] on an integer lattice, smoothly interpolated.
float Hash(std::int64_t x, std::int64_t y, std::uint64_t seed) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL ^
                    seed * 0x165667B19E3779F9ULL;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 27;
  return static_cast<float>(h >> 40) / static_cast<float>(1ULL << 24);
}

float ValueNoise(double s, double t, std::uint64_t seed) {
  const double fs = std::floor(s), ft = std::floor(t);
  const auto i = static_cast<std::int64_t>(fs), j = static_cast<std::int64_t>(ft);
  const float u = static_cast<float>(s - fs), v = static_cast<float>(t - ft);
  const float su = u * u * (3 - 2 * u), sv = v * v * (3 - 2 * v);
  const float a = Hash(i, j, seed), b = Hash(i + 1, j, seed), c = Hash(i, j + 1, seed),
              d = Hash(i + 1, j + 1, seed);
  return (a * (1 - su) + b * su) * (1 - sv) + (c * (1 - su) + d * su) * sv;
}

float Fractal(double s, double t, std::uint64_t seed, int octaves) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise(s, t, seed + o);
    norm += amp;
    s *= 2;
    t *= 2;
    amp *= 0.5f;
  }
  return sum / norm;
}

Rgb Hsv(float h, float s, float v) {
  h = h - std::floor(h);
  const float c = v * s, x = c * (1 - std::abs(std::fmod(h * 6, 2.0f) - 1)), m = v - c;
  Rgb rgb;
  switch (static_cast<int>(h * 6) % 6) {
    case 0: rgb = {c, x, 0}; break;
    case 1: rgb = {x, c, 0}; break;
    case 2: rgb = {0, c, x}; break;
    case 3: rgb = {0, x, c}; break;
    case 4: rgb = {x, 0, c}; break;
    default: rgb = {c, 0, x}; break;
  }
  return rgb + Rgb::Constant(m);
}

std::uint8_t ToByte(float v) {
  return static_cast<std::uint8_t>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
}

void Append(const Eigen::Vector3d& p, const Rgb& c, PointCloud* cloud) {
  cloud->points.push_back(Point{static_cast<float>(p.x()), static_cast<float>(p.y()),
                                static_cast<float>(p.z()), ToByte(c.x()), ToByte(c.y()),
                                ToByte(c.z()), 0});
}

}  // namespace

void AddRectangle(const Eigen::Vector3d& corner, const Eigen::Vector3d& axis_s, double len_s,
                  const Eigen::Vector3d& axis_t, double len_t, double spacing,
                  const Texture& texture, std::uint64_t seed, PointCloud* cloud,
                  const std::function<bool(double, double)>& skip) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int ns = std::max(1, static_cast<int>(std::ceil(len_s / spacing)));
  const int nt = std::max(1, static_cast<int>(std::ceil(len_t / spacing)));
  const double ds = len_s / ns, dt = len_t / nt;
  for (int j = 0; j < nt; ++j) {
    for (int i = 0; i < ns; ++i) {
      const double s = (i + u(rng)) * ds, t = (j + u(rng)) * dt;
      if (skip && skip(s, t)) continue;
      Append(corner + s * axis_s + t * axis_t, texture(s, t), cloud);
    }
  }
}

void AddCylinder(const Eigen::Vector3d& base_center, double radius, double height, double spacing,
                 const Texture& texture, std::uint64_t seed, PointCloud* cloud) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double circumference = 2 * M_PI * radius;
  const int na = std::max(8, static_cast<int>(std::ceil(circumference / spacing)));
  const int nz = std::max(1, static_cast<int>(std::ceil(height / spacing)));
  for (int j = 0; j < nz; ++j) {
    for (int i = 0; i < na; ++i) {
      const double a = (i + u(rng)) / na * 2 * M_PI, z = (j + u(rng)) * height / nz;
      const Eigen::Vector3d p =
          base_center + Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), z);
      Append(p, texture(a * radius, z), cloud);
    }
  }
}

void AddBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double spacing,
            const Texture& texture, std::uint64_t seed, PointCloud* cloud) {
  const Eigen::Vector3d e = max - min;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  AddRectangle(min, X, e.x(), Y, e.y(), spacing, texture, seed + 1, cloud);
  AddRectangle(min + e.z() * Z, X, e.x(), Y, e.y(), spacing, texture, seed + 2, cloud);
  AddRectangle(min, X, e.x(), Z, e.z(), spacing, texture, seed + 3, cloud);
  AddRectangle(min + e.y() * Y, X, e.x(), Z, e.z(), spacing, texture, seed + 4, cloud);
  AddRectangle(min, Y, e.y(), Z, e.z(), spacing, texture, seed + 5, cloud);
  AddRectangle(min + e.x() * X, Y, e.y(), Z, e.z(), spacing, texture, seed + 6, cloud);
}

Texture Solid(const Rgb& colour) {
  return [colour](double, double) { return colour; };
}

Texture PlasterTexture(const Rgb& base, std::uint64_t seed) {
  return [base, seed](double s, double t) {
    const float n = Fractal(s * 3, t * 3, seed, 3) - 0.5f;
    return Rgb(base + Rgb::Constant(0.025f * n));
  };
}

Texture NoiseTexture(const Rgb& base, float stddev, double frequency, std::uint64_t seed) {
  return [=](double s, double t) {
    // Three octaves of Fractal have a standard deviation of 0.142 about 0.5 (measured over 2500
    // cells).
    const float n = (Fractal(s * frequency, t * frequency, seed, 3) - 0.5f) / 0.142f;
    return Rgb((base + Rgb::Constant(stddev * n)).cwiseMax(0.0f).cwiseMin(1.0f));
  };
}

Texture WoodPlanks(std::uint64_t seed) {
  return [seed](double s, double t) {
    const double plank_w = 0.18;
    const auto row = static_cast<std::int64_t>(std::floor(t / plank_w));
    const double offset = Hash(row, 7, seed) * 1.5;  // staggered plank ends
    const auto col = static_cast<std::int64_t>(std::floor((s + offset) / 1.2));
    const float tone = 0.75f + 0.25f * Hash(row, col, seed + 1);
    const float grain =
        0.5f + 0.5f * static_cast<float>(std::sin((t - row * plank_w) * 90.0 +
                                                  8.0 * Fractal(s * 2, t * 8, seed + 2, 2)));
    // No dark seams: at a 2.5 cm sampling they would alias into speckle; planks differ by tone.
    return Rgb(Rgb(0.55f, 0.36f, 0.20f) * tone * (0.85f + 0.15f * grain));
  };
}

Texture CheckerTexture(double square, const Rgb& a, const Rgb& b) {
  return [=](double s, double t) {
    const auto i = static_cast<std::int64_t>(std::floor(s / square)) +
                   static_cast<std::int64_t>(std::floor(t / square));
    return (i & 1) ? a : b;
  };
}

Texture PosterTexture(int kind, double width, double height, std::uint64_t seed) {
  const double border = 0.03;
  auto framed = [=](Texture inner) -> Texture {
    return [=](double s, double t) {
      if (s < border || t < border || s > width - border || t > height - border)
        return Rgb(0.1f, 0.1f, 0.1f);
      return inner(s - border, t - border);
    };
  };
  const double w = width - 2 * border, h = height - 2 * border;
  switch (((kind % 6) + 6) % 6) {
    case 0:  // concentric colour rings
      return framed([=](double s, double t) {
        const double r = std::hypot(s - w / 2, t - h / 2);
        return Hsv(static_cast<float>(r * 2.2), 0.8f, 0.95f);
      });
    case 1:  // Mondrian-like blocks with black lines
      return framed([=](double s, double t) {
        const double bx = std::floor(s / (w / 5)), by = std::floor(t / (h / 4));
        const double lx = std::fmod(s, w / 5), ly = std::fmod(t, h / 4);
        if (lx < 0.015 || ly < 0.015) return Rgb(0.05f, 0.05f, 0.05f);
        const float k = Hash(static_cast<std::int64_t>(bx), static_cast<std::int64_t>(by), seed);
        if (k < 0.2f) return Rgb(0.85f, 0.1f, 0.1f);
        if (k < 0.35f) return Rgb(0.1f, 0.2f, 0.75f);
        if (k < 0.5f) return Rgb(0.95f, 0.85f, 0.1f);
        return Rgb(0.95f, 0.95f, 0.92f);
      });
    case 2:  // landscape: sky gradient, sun, green hills
      return framed([=](double s, double t) {
        const double hill = h * (0.35 + 0.12 * std::sin(s * 6 + 1) + 0.05 * std::sin(s * 17));
        if (t < hill) {
          const float n = Fractal(s * 10, t * 10, seed, 3);
          return Rgb(0.15f + 0.2f * n, 0.45f + 0.3f * n, 0.12f);
        }
        if (std::hypot(s - 0.7 * w, t - 0.75 * h) < 0.08) return Rgb(1.0f, 0.85f, 0.3f);
        const float g = static_cast<float>((t - hill) / (h - hill));
        return Rgb(0.55f + 0.3f * g, 0.7f + 0.2f * g, 0.95f);
      });
    case 3:  // text-like lines of dark glyphs on paper
      return framed([=](double s, double t) {
        const double line_h = 0.045;
        const auto line = static_cast<std::int64_t>(std::floor(t / line_h));
        const double in_line = std::fmod(t, line_h);
        const auto glyph = static_cast<std::int64_t>(std::floor(s / 0.022));
        const bool ink = in_line > 0.012 && in_line < 0.034 && Hash(glyph, line, seed) > 0.3f &&
                         Hash(glyph / 6, line, seed + 9) > 0.15f &&
                         ValueNoise(s * 160, t * 160, seed + 3) > 0.45f;
        if (line % 7 == 0) return ink ? Rgb(0.6f, 0.1f, 0.1f) : Rgb(0.96f, 0.94f, 0.88f);
        return ink ? Rgb(0.12f, 0.12f, 0.14f) : Rgb(0.96f, 0.94f, 0.88f);
      });
    case 4:  // abstract painting: fractal noise in a colour map
      return framed([=](double s, double t) {
        const float n = Fractal(s * 5, t * 5, seed, 5);
        return Hsv(0.6f + 0.8f * n, 0.7f, 0.35f + 0.65f * n);
      });
    default:  // checkerboard with colour gradient
      return framed([=](double s, double t) {
        const bool odd = (static_cast<std::int64_t>(std::floor(s / 0.06)) +
                          static_cast<std::int64_t>(std::floor(t / 0.06))) &
                         1;
        const Rgb c = Hsv(static_cast<float>(s / w), 0.75f, 0.9f);
        return odd ? c : Rgb(c * 0.25f);
      });
  }
}

PointCloud MakeRoom(const RoomOptions& o) {
  PointCloud cloud;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  const double L = o.length, W = o.width, H = o.height, sp = o.spacing;
  std::uint64_t seed = o.seed * 1000;
  const Rgb plaster(0.91f, 0.90f, 0.87f);
  // Decorations, each a rectangle in its wall's (s, t) coordinates (s along the wall from its
  // corner, t up). Walls: 0 is y = 0 (s = x), 1 is y = W (s = x), 2 is x = 0 (s = y), 3 is x = L
  // (s = y). The wall is not sampled under a decoration, as a scanner would not see it.
  struct Decoration {
    int wall;
    double s0, t0, w, h;
    Texture texture;
    double spacing;
  };
  std::vector<Decoration> decorations;
  struct Slot {
    int wall;
    double along, w, h;
  };
  const Slot slots[8] = {{0, 1.0, 1.0, 0.7}, {0, 4.2, 0.8, 1.1},  {1, 1.6, 1.2, 0.8},
                         {1, 4.8, 0.7, 0.9}, {3, 1.2, 1.0, 0.75}, {2, 3.1, 0.9, 0.9},
                         {0, 2.7, 0.5, 0.5}, {3, 3.6, 0.6, 0.8}};
  for (int k = 0; k < std::clamp(o.posters, 0, 8); ++k) {
    const Slot& sl = slots[k];
    const double along = std::min(sl.along, (sl.wall < 2 ? L : W) - sl.w - 0.1);
    decorations.push_back({sl.wall, along, 1.55 - sl.h / 2, sl.w, sl.h,
                           PosterTexture(k, sl.w, sl.h, seed + 100 + k), sp * 0.6});
  }
  if (o.furniture) {
    decorations.push_back({2, 0.6, 0.0, 0.9, 2.05,
                           [](double s, double t) {
                             const bool panel = std::fmod(t, 0.5) < 0.02 || s < 0.05 || s > 0.85;
                             return panel ? Rgb(0.35f, 0.2f, 0.1f) : Rgb(0.5f, 0.3f, 0.15f);
                           },
                           sp});
    decorations.push_back({1, 3.0, 1.0, 1.4, 1.1,
                           [](double s, double t) {
                             if (s < 0.05 || t < 0.05 || s > 1.35 || t > 1.05 ||
                                 std::abs(s - 0.7) < 0.025)
                               return Rgb(0.95f, 0.95f, 0.95f);
                             return Rgb(0.45f + 0.3f * static_cast<float>(t),
                                        0.65f + 0.25f * static_cast<float>(t), 0.95f);
                           },
                           sp});
  }
  auto covered = [&decorations](int wall) {
    return [&decorations, wall](double s, double t) {
      for (const Decoration& d : decorations) {
        if (d.wall == wall && s >= d.s0 && s < d.s0 + d.w && t >= d.t0 && t < d.t0 + d.h)
          return true;
      }
      return false;
    };
  };
  const Eigen::Vector3d wall_corner[4] = {{0, 0, 0}, {0, W, 0}, {0, 0, 0}, {L, 0, 0}};
  const Eigen::Vector3d wall_axis[4] = {X, X, Y, Y};
  const double wall_len[4] = {L, L, W, W};
  for (int w = 0; w < 4; ++w) {
    AddRectangle(wall_corner[w], wall_axis[w], wall_len[w], Z, H, sp,
                 PlasterTexture(plaster, seed + 5 + 2 * w), seed + 6 + 2 * w, &cloud, covered(w));
  }
  for (std::size_t k = 0; k < decorations.size(); ++k) {
    const Decoration& d = decorations[k];
    // Walls 1 and 2 face the other way: their posters are sampled mirrored so that they read
    // correctly from inside the room.
    const bool mirrored = d.wall == 1 || d.wall == 2;
    const Eigen::Vector3d corner =
        wall_corner[d.wall] + (mirrored ? d.s0 + d.w : d.s0) * wall_axis[d.wall] + d.t0 * Z;
    AddRectangle(corner, mirrored ? Eigen::Vector3d(-wall_axis[d.wall]) : wall_axis[d.wall], d.w, Z,
                 d.h, d.spacing, d.texture, seed + 200 + k, &cloud);
  }
  // Floor (not under the rug) and ceiling.
  const double rug_x = 2.2, rug_y = 1.5, rug_l = 2.6, rug_w = 2.0;
  const auto under_rug = [&](double s, double t) {
    return o.furniture && s >= rug_x && s < rug_x + rug_l && t >= rug_y && t < rug_y + rug_w;
  };
  AddRectangle({0, 0, 0}, X, L, Y, W, sp,
               o.furniture ? WoodPlanks(seed + 1) : PlasterTexture(Rgb(0.7f, 0.7f, 0.7f), seed + 1),
               seed + 2, &cloud, under_rug);
  AddRectangle({0, 0, H}, X, L, Y, W, sp, PlasterTexture(Rgb(0.96f, 0.96f, 0.95f), seed + 3),
               seed + 4, &cloud);
  if (!o.furniture) return cloud;
  // Rug, table (top + 4 legs), two pillars, a bookshelf with coloured books.
  AddRectangle(
      {rug_x, rug_y, 0.0}, X, rug_l, Y, rug_w, sp,
      [seed](double s, double t) {
        const double r = std::max(std::abs(s - 1.3), std::abs(t - 1.0));
        const int band = static_cast<int>(r / 0.12);
        const Rgb c = band % 3 == 0   ? Rgb(0.6f, 0.1f, 0.12f)
                      : band % 3 == 1 ? Rgb(0.85f, 0.7f, 0.4f)
                                      : Rgb(0.1f, 0.2f, 0.4f);
        return Rgb(c * (0.85f + 0.15f * Fractal(s * 20, t * 20, seed + 5, 2)));
      },
      seed + 302, &cloud);
  const Texture wood = [](double s, double t) -> Rgb {
    return Rgb(0.45f, 0.28f, 0.14f) * (0.9f + 0.1f * static_cast<float>(std::sin(s * 40)));
  };
  AddBox({2.9, 2.1, 0.72}, {4.1, 2.9, 0.76}, sp, wood, seed + 310, &cloud);
  for (const auto& leg : {Eigen::Vector2d(2.95, 2.15), Eigen::Vector2d(4.0, 2.15),
                          Eigen::Vector2d(2.95, 2.8), Eigen::Vector2d(4.0, 2.8)}) {
    AddBox({leg.x(), leg.y(), 0}, {leg.x() + 0.05, leg.y() + 0.05, 0.72}, sp * 0.5, wood,
           seed + 320, &cloud);
  }
  AddBox({3.2, 2.3, 0.76}, {3.5, 2.5, 0.80}, sp * 0.4,
         CheckerTexture(0.03, Rgb(0.9f, 0.9f, 0.2f), Rgb(0.1f, 0.1f, 0.1f)), seed + 330, &cloud);
  AddCylinder({1.6, 3.4, 0}, 0.2, H, sp,
              CheckerTexture(0.1, Rgb(0.8f, 0.78f, 0.74f), Rgb(0.6f, 0.58f, 0.55f)), seed + 340,
              &cloud);
  AddCylinder({5.4, 1.6, 0}, 0.2, H, sp,
              CheckerTexture(0.1, Rgb(0.8f, 0.78f, 0.74f), Rgb(0.6f, 0.58f, 0.55f)), seed + 341,
              &cloud);
  // Bookshelf against the x = L wall: a frame and rows of books.
  const double bx = L - 0.35, by0 = W - 2.2;
  AddBox({bx, by0, 0}, {L - 0.02, by0 + 1.6, 0.03}, sp, wood, seed + 350, &cloud);
  for (int shelf = 0; shelf < 4; ++shelf) {
    const double z = 0.05 + shelf * 0.45;
    AddBox({bx, by0, z}, {L - 0.02, by0 + 1.6, z + 0.02}, sp, wood, seed + 360 + shelf, &cloud);
    double y = by0 + 0.02;
    int book = 0;
    while (y < by0 + 1.55) {
      const double thick = 0.025 + 0.03 * Hash(shelf, book, seed + 7);
      const double tall = 0.25 + 0.12 * Hash(book, shelf, seed + 8);
      const Rgb c =
          Hsv(Hash(shelf * 31 + book, 3, seed + 9), 0.65f, 0.45f + 0.45f * Hash(book, 5, seed));
      AddRectangle({bx, y, z + 0.02}, Y, std::min(thick, by0 + 1.58 - y), Z, tall, sp * 0.4,
                   Solid(c), seed + 400 + shelf * 100 + book, &cloud);
      y += thick + 0.002;
      ++book;
    }
  }
  return cloud;
}

}  // namespace autotour::synth
