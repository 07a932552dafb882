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
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/octree.h"
#include "autotour/cloud/spacing.h"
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

struct CopcOctree {
  Octree octree;
  io::ScanInfo info;
  SpacingEstimate spacing;
  io::CopcFile copc;  // the parsed hierarchy (for `info` and tests)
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

// Whether the file at `path` is COPC (io::LooksLikeCopc on its first bytes); false when it cannot
// be read (the reader then reports why).
bool IsCopcFile(const std::string& path);

}  // namespace autotour::pipeline
