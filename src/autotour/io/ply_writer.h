#pragma once

// Writes a PointCloud as binary little-endian PLY: double x y z (world coordinates, origin added
// back) when the origin is non-zero, else float x y z; uchar red green blue. The file is written
// to "<path>.tmp" and renamed, so a reader never sees a partial file.

#include <string>

#include "autotour/cloud/point_cloud.h"

namespace autotour::io {

void WritePly(const PointCloud& cloud, const std::string& path, const std::string& comment = {});

}  // namespace autotour::io
