#pragma once

// COPC (Cloud Optimized Point Cloud, COPC specification 1.0, https://copc.io): a LAS 1.4 LAZ file
// (point formats 6-8, LASzip layered chunks) whose chunks are the nodes of an octree. Two records
// describe the octree:
//  * the `info` VLR (user "copc", record 1), which must be the first VLR (at byte 375): the root
//    cube (center +- halfsize, world units), the root's point spacing (halved at each level) and
//    where the root hierarchy page is;
//  * the hierarchy EVLR (user "copc", record 1000): pages of 32-byte entries, each a VoxelKey
//    (level d, x, y, z: the cube of side 2 halfsize / 2^d at (x, y, z) in the 2^d grid of the root
//    cube) with the offset and byte size of the node's LAZ chunk and its point count; a point
//    count of -1 makes the entry a reference to a child page, 0 an empty node.
//
// This file parses both (and the LAS header fields needed to decode the chunks) and converts the
// decoded LAS 1.4 point records of a node to our Point. Building an Octree from the hierarchy is
// pipeline/copc_octree.h's job; decoding a chunk is the LAZ decoder's.
//
// Robustness: every offset and size is checked against the file before it is followed; pages are
// visited once (a cycle of references is an error, not a hang); the entries read over all pages
// are bounded by the file size / 32 (as if the pages were disjoint), so overlapping pages cannot
// make the walk quadratic; every key is checked (level <= kMaxCopcLevel, x, y, z inside the
// level's grid, unique, with its parent present); the sum of the node counts must equal the
// header's point count. Each failure is one InputError with the path as `where`.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "autotour/cloud/point_cloud.h"
#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/readers.h"

namespace autotour::io {

// Deepest octree level accepted (the native octree's limit, cloud/octree.h OctreeOptions).
inline constexpr int kMaxCopcLevel = 30;
// Byte offset of the info VLR's header and payload (COPC 1.0, "info VLR": the first VLR, right
// after the 375-byte LAS 1.4 header); the payload is 160 bytes.
inline constexpr std::size_t kCopcInfoVlrOffset = 375;
inline constexpr std::size_t kCopcInfoOffset = kCopcInfoVlrOffset + 54;
inline constexpr std::size_t kCopcInfoSize = 160;
inline constexpr std::size_t kCopcEntrySize = 32;

// The info VLR's payload (COPC 1.0, struct CopcInfo).
struct CopcInfo {
  std::array<double, 3> center{};  // world coordinates of the root cube's centre
  double halfsize = 0;             // half the root cube's side
  double spacing = 0;              // point spacing of the root node; halved at each level
  std::uint64_t root_page_offset = 0, root_page_size = 0;
  double gpstime_min = 0, gpstime_max = 0;
};

struct CopcKey {
  std::int32_t level = 0, x = 0, y = 0, z = 0;
  bool operator==(const CopcKey&) const = default;
  auto operator<=>(const CopcKey&) const = default;
  // The key of child octant c (bit 0: +x, bit 1: +y, bit 2: +z: cloud/octree.h's octant order).
  CopcKey Child(int c) const {
    return {level + 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1)};
  }
  CopcKey Parent() const { return {level - 1, x >> 1, y >> 1, z >> 1}; }
};

// One octree node of the hierarchy (entries with point_count >= 0; page references resolved).
struct CopcNode {
  CopcKey key;
  std::uint64_t offset = 0;       // the node's LAZ chunk in the file (0 when empty)
  std::uint32_t byte_size = 0;    // its compressed size
  std::uint32_t point_count = 0;  // its points
};

struct CopcFile {
  CopcInfo info;
  int pdrf = 0;                             // 6, 7 or 8
  std::size_t record_length = 0;            // bytes of one uncompressed point record
  std::array<double, 3> scale{}, offset{};  // world = integer * scale + offset
  std::uint64_t point_count = 0;            // the header's (64-bit) count = the sum over the nodes
  std::uint64_t offset_to_points = 0;
  laz::LaszipInfo laszip;       // the LASzip VLR: the items of the layered chunks
  std::vector<CopcNode> nodes;  // sorted by key (level, then x, y, z): parents first
  std::size_t pages = 0;        // hierarchy pages read
  int levels = 0;               // deepest level + 1
  bool has_rgb() const { return pdrf == 7 || pdrf == 8; }
};

// Whether the bytes start like a COPC file: "LASF", version 1.4, and a first VLR with user
// "copc", record 1 (COPC 1.0, "Reader Implementation Notes"). Cheap: reads only the first
// 395 bytes. ParseCopc does the checks.
bool LooksLikeCopc(std::span<const std::uint8_t> bytes);

// Parses the header fields, the info VLR, the LASzip VLR (layered chunks, items summing to the
// record length) and the whole hierarchy. Throws InputError.
CopcFile ParseCopc(const InputBytes& file);

// Converts `count` LAS 1.4 point records (PDRF 6-8, copc.record_length bytes each) to points:
// position (integer * scale + offset) - origin as float, the same arithmetic as the LAS reader;
// with RGB, each channel >> color_shift (a value still above 255, which only a shift of 0 chosen
// on other points can leave, saturates and is counted in the return value); without RGB, the
// intensity goes to `intensity` (may be null) and r = g = b = 0. spacing_code = 0.
std::uint64_t CopcRecordsToPoints(const CopcFile& copc, const std::uint8_t* records,
                                  std::uint32_t count, const Eigen::Vector3d& origin,
                                  int color_shift, Point* out, float* intensity);

// The largest R, G or B value of the records (0 without RGB).
unsigned CopcMaxColor(const CopcFile& copc, const std::uint8_t* records, std::uint32_t count);

}  // namespace autotour::io
