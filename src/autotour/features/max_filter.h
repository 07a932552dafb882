#pragma once

// A separable maximum filter over float images (EntropyEvaluator uses it to give each pixel the
// nearest depth, i.e. the largest 1/Z, within the occluder radius: entropy.h).

#include <vector>

namespace autotour::features {

// Replaces every pixel of the row-major width x height image *data by the maximum over the
// (2r + 1)^2 window around it, clamped at the image edges (r <= 0: unchanged). *tmp is scratch
// (resized to data's size). Two passes of 1-D maxima, offset by offset over whole runs, so that
// the loops vectorise.
void MaxFilter(int width, int height, int r, std::vector<float>* data, std::vector<float>* tmp);

}  // namespace autotour::features
