#pragma once

// A COPC file (io/copc.h) explored through its own octree: the hierarchy written by PDAL or
// Untwine becomes our node table as it is (no LOD rebuilt, no cache file), and the node chunks
// are decoded straight into their spans of the point array.
//
// The mapping (docs/lod.md, "COPC"):
//  * node cube from the VoxelKey: side_d = 2 halfsize / 2^d, low corner center - halfsize +
//    side_d (x, y, z), relative to the scan's origin;
//  * level spacing = info.spacing / 2^d (COPC 1.0: the root's spacing, halved at each level; the
//    writers' grid is 128 cells a side, as ours, so it equals side_d / kGridCells);
//  * child_mask from the children present, the table breadth-first with children in octant order,
//    `first` in pre-order (a subtree is one contiguous span), count = the entry's pointCount;
//  * COPC leaves hold every remaining point of their cube, like ours: they render with the scan's
//    nearest-neighbour spacing (render/lod_traversal.cc), inner nodes with their level spacing;
//  * after the decode, the points of each node are put in Morton order and the tight boxes are
//    computed (Octree::SortAndBoundNodes), exactly as for a native tree, so every consumer of
//    node spans (rendering, obstacle queries, coverage) works unchanged.
//
// Colour: the LAS reader's policy. RGB (PDRF 7, 8) is 16-bit; it is shifted by 8 unless every
// value is <= 255. The shift is chosen from the root node (a subsample of the whole scan) and
// checked on every other node: if a node then has a value above 255, all nodes are converted
// again with the shift of 8, so the result equals the LAS reader's. Without RGB (PDRF 6) the
// intensity becomes grey (or the height ramp), by the same functions as every reader (FinishScan).

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/octree.h"
#include "autotour/cloud/spacing.h"
#include "autotour/core/mapped_file.h"
#include "autotour/io/copc.h"
#include "autotour/io/read_scan.h"

namespace autotour::pipeline {

// Decodes one node's chunk (its bytes in the file) into `count` uncompressed LAS 1.4 point records
// of copc.record_length bytes each. Throws InputError (with `where`) on a corrupt chunk.
using CopcChunkDecoder =
    std::function<void(std::span<const std::uint8_t> chunk, std::uint32_t count,
                       std::uint8_t* records, const std::string& where)>;

// The node table of the hierarchy in our layout (see the top of the file), cubes relative to
// `origin`; boxes are the cubes until the points are decoded. copc_index[i] is the entry of
// copc.nodes that table node i came from. Decodes nothing.
std::vector<OctreeNode> CopcNodeTable(const io::CopcFile& copc, const Eigen::Vector3d& origin,
                                      std::vector<std::size_t>* copc_index);

struct CopcOctree;

// Nodes decoded on demand into a bounded cache (docs/lod.md, "Nodes on demand"): the octree's
// point array is reserved address space (anonymous, MAP_NORESERVE) in which a node's span holds
// its points only while it is resident. Acquire decodes an absent node synchronously (its chunk,
// its Morton sort), evicting the least recently used unpinned nodes (madvise(MADV_DONTNEED) of the
// whole pages inside their spans) to stay within the bound; the root stays resident. Colour: the
// shift of the root's RGB (a node with a 16-bit value after an 8-bit root saturates, with a
// warning); without RGB the grey of the root's intensity percentiles (or, for a constant
// intensity, the height ramp over the header's z range). Node boxes are the cubes (a node's tight
// box is known only once decoded). Thread-safe (one mutex; decoding is serialised).
class CopcNodeCache final : public NodeResidency {
 public:
  struct Stats {
    std::uint64_t bound_bytes = 0, resident_bytes = 0, peak_bytes = 0;
    std::uint64_t decodes = 0, evictions = 0, refusals = 0;
    std::size_t resident_nodes = 0;
  };
  ~CopcNodeCache() override;
  bool Acquire(std::uint32_t node, bool force) override;
  void Release(std::uint32_t node) override;
  Stats stats() const;
  bool resident(std::uint32_t node) const;

 private:
  friend CopcOctree OpenCopcOnDemand(const std::string& path, std::uint64_t cache_bytes,
                                     const SpacingOptions& spacing_options,
                                     const CopcChunkDecoder& decoder);
  CopcNodeCache() = default;
  void Decode(std::uint32_t node);
  void Evict(std::uint32_t node);
  struct State {
    bool resident = false;
    std::uint32_t pins = 0;
    std::uint64_t last_use = 0;
  };
  mutable std::mutex mutex_;
  std::shared_ptr<const MappedFile> file_;
  io::CopcFile copc_;
  std::shared_ptr<const std::vector<OctreeNode>> table_;
  std::vector<std::size_t> copc_index_;
  CopcChunkDecoder decoder_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Point* points_ = nullptr;
  std::size_t mapped_bytes_ = 0;
  int color_shift_ = 0;
  bool grey_ = false;  // PDRF 6 with a varying intensity
  double grey_lo_ = 0, grey_hi_ = 0;
  float ramp_lo_ = 0, ramp_hi_ = 0;  // PDRF 6 with a constant intensity: height ramp (cloud z)
  bool warned_saturation_ = false;
  std::vector<State> state_;
  std::vector<std::uint8_t> records_;
  std::vector<float> intensity_;
  std::uint64_t clock_ = 0;
  Stats stats_;
};

struct CopcOctree {
  Octree octree;
  io::ScanInfo info;
  SpacingEstimate spacing;
  io::CopcFile copc;  // the parsed hierarchy (for `info` and tests)
  // Set when the nodes are decoded on demand (the octree's residency); null when every node was
  // decoded at open.
  std::shared_ptr<CopcNodeCache> cache;
};

// Reads the COPC file at `path` through its hierarchy: every node decoded (on `threads` threads,
// 0 = up to 2) into one point array in node order (in options.point_storage when set). `decoder`
// null: the LAZ layered-chunk decoder. Throws InputError.
CopcOctree ReadCopcOctree(const std::string& path, const io::ReadOptions& options,
                          const SpacingOptions& spacing_options, int threads = 0,
                          const CopcChunkDecoder& decoder = nullptr);

// The same on the file's bytes (`path` names it in messages): the fuzz target's entry.
CopcOctree ReadCopcOctreeFromBytes(std::span<const std::uint8_t> bytes, const std::string& path,
                                   const io::ReadOptions& options,
                                   const SpacingOptions& spacing_options, int threads = 0,
                                   const CopcChunkDecoder& decoder = nullptr);

// Opens the COPC file at `path` with its nodes decoded on demand, within `cache_bytes` of resident
// points (16 bytes each). Decodes the root (and the largest leaf, whose points give the spacing
// estimate) at once. Throws InputError.
CopcOctree OpenCopcOnDemand(const std::string& path, std::uint64_t cache_bytes,
                            const SpacingOptions& spacing_options,
                            const CopcChunkDecoder& decoder = nullptr);

// The point count a COPC file's header declares (ParseCopc checks it against the hierarchy).
std::uint64_t CopcPointCount(const std::string& path);

// Whether the file at `path` is COPC (io::LooksLikeCopc on its first bytes); false when it cannot
// be read (the reader then reports why).
bool IsCopcFile(const std::string& path);

}  // namespace autotour::pipeline
