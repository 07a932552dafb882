// libFuzzer target: a COPC file read through its own octree (pipeline/copc_octree.h) from arbitrary
// bytes: the header, the info and LASzip VLRs, the hierarchy pages, the node table and every
// node's layered LAZ chunk. The only acceptable outcomes are an InputError or an octree whose
// invariants hold (node spans tile the points in pre-order, counts agree, every point finite);
// a crash, a sanitizer report, another exception or a hang is a finding. Seeds: fuzz/seeds/copc/
// and ../shared/data/peer_pdal/copc/ (scripts/fuzz.sh).
//
// A hierarchy may declare far more points than the chunks hold (the arithmetic coder's best case
// is a small fraction of a bit per point, so no ratio of bytes to points proves a count false);
// the reader refuses only what does not fit in memory (core/memory.h). Such inputs are parsed
// here but not decoded when they claim more than kMaxPointsPerByte points per input byte, so the
// fuzzer's 64 MB allocation limit flags real over-allocations, not declared ones.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/io/copc.h"
#include "autotour/pipeline/copc_octree.h"

namespace {

constexpr std::uint64_t kMaxPointsPerByte = 8;

void Require(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::SetLogLevel(autotour::LogLevel::kQuiet);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace autotour;
  const std::span<const std::uint8_t> bytes(data, size);
  try {
    const io::CopcFile c = io::ParseCopc(io::InputBytes(bytes, "fuzz.copc.laz"));
    Require(!c.nodes.empty() && c.levels >= 1);
    if (c.point_count > kMaxPointsPerByte * size) return 0;
    SpacingOptions spacing;
    spacing.queries = 50;  // the estimate is not what is fuzzed
    const pipeline::CopcOctree o =
        pipeline::ReadCopcOctreeFromBytes(bytes, "fuzz.copc.laz", {}, spacing, /*threads=*/1);
    const Octree& t = o.octree;
    Require(t.size() == c.point_count && o.info.points == c.point_count);
    Require(t.nodes().size() == c.nodes.size());
    Require(t.SubtreeCount(0) == t.size());
    for (const OctreeNode& n : t.nodes()) Require(n.first + n.count <= t.size());
    for (const Point& p : t.points()) {
      Require(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    }
  } catch (const InputError& e) {
    Require(!e.message().empty());
  }
  return 0;
}
