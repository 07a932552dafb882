#include "autotour/cloud/point_cloud.h"

#include <algorithm>

namespace autotour {

const char* ToString(ColorSource source) { return NameOf(kColorSourceNames, source, "unknown"); }

BoundingBox ComputeBoundingBox(const PointCloud& cloud) {
  BoundingBox box;
  if (cloud.empty()) return box;
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Array3f hi = -lo;
  for (const Point& p : cloud.points) {
    const Eigen::Array3f q(p.x, p.y, p.z);
    lo = lo.min(q);
    hi = hi.max(q);
  }
  box.min = cloud.origin + lo.cast<double>().matrix();
  box.max = cloud.origin + hi.cast<double>().matrix();
  return box;
}

}  // namespace autotour
