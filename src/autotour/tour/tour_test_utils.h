#pragma once

// Synthetic steps and frames for the tour module's tests: a camera circling the origin, looking
// around, switching phases every 8 steps, in a frame whose up vector is given.

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "autotour/camera/pose5.h"
#include "autotour/control/explorer.h"
#include "autotour/render/frame.h"

namespace autotour::tour::testing {

// The record of step k: eye on a circle of radius 2 in the plane orthogonal to up, pan turning,
// tilt oscillating, phase max for 8 steps then min for 8.
inline control::StepRecord SyntheticRecord(int k, const CameraFrame& frame = {}) {
  control::StepRecord r;
  r.step = k;
  r.phase = (k / 8) % 2 == 0 ? control::Phase::kMax : control::Phase::kMin;
  const double a = 0.15 * k;
  r.pose.eye = 2.0 * (std::cos(a) * frame.f0 + std::sin(a) * frame.l0) + 1.5 * frame.up;
  r.pose.pan = a + std::numbers::pi / 2 + 0.2 * std::sin(0.3 * k);
  r.pose.tilt = 0.3 * std::sin(0.21 * k);
  r.cam_from_world = CamFromWorld(r.pose, frame);
  r.entropy = 4.0 + std::sin(0.2 * k) + (r.phase == control::Phase::kMin ? -0.5 : 0.0);
  r.obstacle_cost = 0.1 * (k % 5);
  r.obstacles = 100 * (k % 7);
  r.nearest_obstacle = 0.5 + 0.05 * (k % 3);
  r.flow_mean = 3.0 + 0.3 * std::sin(0.5 * k);
  r.step_length = 0.3;
  r.diagnostics.damped = k % 4 == 0;
  r.diagnostics.gradient_fallback = k % 9 == 0;
  r.diagnostics.lambda = 0.01 * k;
  r.diagnostics.scale = 0.5;
  return r;
}

// A small frame whose colours depend on k (a gradient and a moving bar), background at the top.
inline render::Frame SyntheticFrame(int k, int width = 64, int height = 48) {
  render::Frame f;
  f.Resize(width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      const bool background = y < height / 6;
      const bool bar = (x + 3 * k) % width < width / 8;
      const std::uint8_t r = background ? 255 : static_cast<std::uint8_t>(bar ? 20 : (4 * x) % 256);
      const std::uint8_t g = background ? 255 : static_cast<std::uint8_t>(bar ? 20 : (5 * y) % 256);
      const std::uint8_t b = background ? 255 : static_cast<std::uint8_t>((10 * k) % 256);
      f.rgb[3 * i] = r;
      f.rgb[3 * i + 1] = g;
      f.rgb[3 * i + 2] = b;
      f.source[i] = background ? render::PixelSource::kBackground : render::PixelSource::kPoint;
      f.depth[i] = background ? std::numeric_limits<float>::infinity() : 2.0f;
    }
  }
  return f;
}

}  // namespace autotour::tour::testing
