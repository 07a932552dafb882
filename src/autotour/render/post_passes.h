#pragma once

// The passes SplatRenderer runs on a resolved frame (the pipeline: splat_renderer.h);
// post_passes_test.cc checks them against their plain per-pixel references.

#include "autotour/render/frame.h"

namespace autotour::render {

// Clears pixels that look through a gap of a nearer surface (RenderOptions::see_through_band).
void RemoveSeeThrough(int radius, double band, Frame* frame, int threads = 1);

// Fills the sampling gaps of a frame in place (depth-aware pull-push over `levels` levels);
// pixels reached only above that level stay background. Exposed for tests.
void FillHoles(int levels, Frame* frame, int threads = 1);

// Recomputes luminance from rgb (Y = 0.299 R + 0.587 G + 0.114 B).
void ComputeLuminance(Frame* frame);

}  // namespace autotour::render
