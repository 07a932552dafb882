#include "autotour/pipeline/copc_octree.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>

#include "autotour/core/error.h"
#include "autotour/core/mapped_file.h"
#include "autotour/core/parallel.h"
#include "autotour/io/binary.h"
#include "autotour/io/cloud_builder.h"
#include "autotour/io/laz/layered_chunk.h"

namespace autotour::pipeline {
namespace {

// Decoding is memory- and entropy-coder-bound; the target machines have two cores.
constexpr int kMaxDecodeThreads = 2;

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Index of `key` in the sorted nodes, or -1.
std::int64_t Find(const std::vector<io::CopcNode>& nodes, const io::CopcKey& key) {
  const auto it =
      std::lower_bound(nodes.begin(), nodes.end(), key,
                       [](const io::CopcNode& n, const io::CopcKey& k) { return n.key < k; });
  return it != nodes.end() && it->key == key ? it - nodes.begin() : -1;
}

// The LAZ 1.4 layered-chunk decoder (io/laz/layered_chunk.h), decoding only the layers our
// points use (positions, intensity, colour).
CopcChunkDecoder LazDecoder(const io::CopcFile& copc) {
  return [info = copc.laszip](std::span<const std::uint8_t> chunk, std::uint32_t count,
                              std::uint8_t* records, const std::string& where) {
    io::laz::DecodeLayeredChunk(info, chunk, count, records, where, io::laz::kLayersForCloud);
  };
}

}  // namespace

std::vector<OctreeNode> CopcNodeTable(const io::CopcFile& copc, const Eigen::Vector3d& origin,
                                      std::vector<std::size_t>* copc_index) {
  const std::vector<io::CopcNode>& entries = copc.nodes;
  AT_CHECK(!entries.empty() && entries.front().key == io::CopcKey{});  // ParseCopc's guarantee
  std::vector<OctreeNode> table;
  std::vector<std::size_t>& index = *copc_index;
  index.clear();
  table.reserve(entries.size());
  index.reserve(entries.size());
  const io::CopcInfo& info = copc.info;
  auto make = [&](std::size_t e) {
    const io::CopcKey& k = entries[e].key;
    const double side = 2.0 * info.halfsize / std::ldexp(1.0, k.level);
    OctreeNode n{};
    const double lo[3] = {info.center[0] - info.halfsize + side * k.x,
                          info.center[1] - info.halfsize + side * k.y,
                          info.center[2] - info.halfsize + side * k.z};
    for (int a = 0; a < 3; ++a) {
      n.lo[a] = static_cast<float>(lo[a] - origin[a]);
      n.box_min[a] = n.lo[a];
      n.box_max[a] = static_cast<float>(lo[a] + side - origin[a]);
    }
    n.side = static_cast<float>(side);
    n.count = entries[e].point_count;
    n.level = static_cast<std::uint8_t>(k.level);
    n.spacing = static_cast<float>(info.spacing / std::ldexp(1.0, k.level));
    table.push_back(n);
    index.push_back(e);
  };
  // Breadth-first: the children of table node i, in octant order, are appended when i is visited.
  make(0);
  for (std::size_t i = 0; i < table.size(); ++i) {
    const io::CopcKey key = entries[index[i]].key;
    std::uint8_t mask = 0;
    const auto first_child = static_cast<std::uint32_t>(table.size());
    if (key.level < io::kMaxCopcLevel) {
      for (int c = 0; c < 8; ++c) {
        const std::int64_t e = Find(entries, key.Child(c));
        if (e < 0) continue;
        mask |= static_cast<std::uint8_t>(1u << c);
        make(static_cast<std::size_t>(e));
      }
    }
    table[i].child_mask = mask;
    table[i].first_child = mask != 0 ? first_child : 0;
  }
  // ParseCopc checked that every node's parent exists, so the walk from the root met them all.
  AT_CHECK(table.size() == entries.size());
  // Pre-order spans: subtree sizes bottom-up (children follow parents in the table), then each
  // node's own points first and its children's subtrees after them in octant order.
  std::vector<std::uint64_t> subtree(table.size(), 0);
  for (std::size_t i = table.size(); i-- > 0;) {
    std::uint64_t s = table[i].count;
    for (int k = 0; k < table[i].child_count(); ++k) s += subtree[table[i].first_child + k];
    subtree[i] = s;
  }
  table[0].first = 0;
  for (std::size_t i = 0; i < table.size(); ++i) {
    std::uint64_t at = table[i].first + table[i].count;
    for (int k = 0; k < table[i].child_count(); ++k) {
      OctreeNode& c = table[table[i].first_child + static_cast<std::size_t>(k)];
      c.first = at;
      at += subtree[table[i].first_child + static_cast<std::size_t>(k)];
    }
  }
  return table;
}

bool IsCopcFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> head(io::kCopcInfoOffset);
  if (!in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size())))
    return false;
  return io::LooksLikeCopc(head);
}

CopcOctree ReadCopcOctree(const std::string& path, const io::ReadOptions& options,
                          const SpacingOptions& spacing_options, int threads,
                          const CopcChunkDecoder& decoder) {
  const auto start = std::chrono::steady_clock::now();
  const MappedFile file(path);
  CopcOctree out =
      ReadCopcOctreeFromBytes(file.bytes(), path, options, spacing_options, threads, decoder);
  out.info.load_seconds = Since(start);
  return out;
}

CopcOctree ReadCopcOctreeFromBytes(std::span<const std::uint8_t> bytes, const std::string& path,
                                   const io::ReadOptions& options,
                                   const SpacingOptions& spacing_options, int threads,
                                   const CopcChunkDecoder& decoder_in) {
  const auto start = std::chrono::steady_clock::now();
  const io::InputBytes input(bytes, path);
  CopcOctree out;
  out.copc = io::ParseCopc(input);
  const io::CopcFile& copc = out.copc;
  const CopcChunkDecoder decoder = decoder_in ? decoder_in : LazDecoder(copc);
  threads = std::clamp(threads > 0 ? threads : DefaultThreadCount(), 1, kMaxDecodeThreads);

  io::Scan scan;
  scan.info.path = path;
  scan.info.format = fmt::format("copc (las 1.4 pdrf {})", copc.pdrf);
  scan.info.declared_points = copc.point_count;
  io::IntensityVector intensity{FileArenaAllocator<float>(options.point_storage)};
  io::CloudBuilder builder(&scan, options, /*nan_is_missing_return=*/false, &intensity);
  const std::uint64_t n = copc.point_count;
  // ParseCopc guarantees that the node counts sum to n; the memory for n points (and their
  // intensities) is checked before anything is allocated for them.
  builder.CheckMemoryFor(n);
  std::uint32_t largest = 0;
  for (const io::CopcNode& e : copc.nodes) largest = std::max(largest, e.point_count);
  CheckMemory(static_cast<std::uint64_t>(largest) * copc.record_length * threads,
              "decoding the COPC nodes", path);

  auto chunk_of = [&](const io::CopcNode& e) { return bytes.subspan(e.offset, e.byte_size); };
  auto where = [&](const io::CopcNode& e) {
    return fmt::format("{}, node {}-{}-{}-{}", path, e.key.level, e.key.x, e.key.y, e.key.z);
  };
  // The origin from the octree's centre (the policy of cloud_builder.h, rounded to a multiple of
  // 1024 units): known before any point is decoded, as decoding nodes on demand needs. The root is
  // decoded first: its colours choose the shift.
  builder.set_origin(io::OriginFor(copc.info.center[0], copc.info.center[1], copc.info.center[2]));
  std::vector<std::uint8_t> root_records(static_cast<std::size_t>(copc.nodes[0].point_count) *
                                         copc.record_length);
  if (copc.nodes[0].point_count > 0) {
    decoder(chunk_of(copc.nodes[0]), copc.nodes[0].point_count, root_records.data(),
            where(copc.nodes[0]));
  }
  const Eigen::Vector3d origin = scan.cloud.origin;
  std::vector<std::size_t> copc_index;
  std::vector<OctreeNode> table = CopcNodeTable(copc, origin, &copc_index);

  PointVector& points = scan.cloud.points;
  points.resize(n);
  if (!copc.has_rgb()) intensity.resize(n);
  int shift = io::ColorShiftFor16Bit(
      io::CopcMaxColor(copc, root_records.data(), copc.nodes[0].point_count));
  // Largest nodes first, taken dynamically by the threads.
  std::vector<std::size_t> order(table.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return table[a].count != table[b].count ? table[a].count > table[b].count : a < b;
  });
  auto decode_all = [&]() {
    std::atomic<std::size_t> next{0};
    std::atomic<std::uint64_t> saturated{0};
    ParallelChunks(static_cast<std::size_t>(threads), threads, [&](std::size_t, std::size_t, int) {
      std::vector<std::uint8_t> records;
      for (std::size_t k = next++; k < order.size(); k = next++) {
        const OctreeNode& node = table[order[k]];
        const io::CopcNode& e = copc.nodes[copc_index[order[k]]];
        if (node.count == 0) continue;
        const std::uint8_t* rec = root_records.data();
        if (order[k] != 0) {
          records.resize(static_cast<std::size_t>(node.count) * copc.record_length);
          decoder(chunk_of(e), node.count, records.data(), where(e));
          rec = records.data();
        }
        saturated += io::CopcRecordsToPoints(
            copc, rec, node.count, origin, shift, points.data() + node.first,
            copc.has_rgb() ? nullptr : intensity.data() + node.first);
      }
    });
    return saturated.load();
  };
  if (decode_all() > 0) {
    shift = 8;  // a node beyond the root has 16-bit values: the whole scan is 16-bit
    decode_all();
  }
  if (copc.has_rgb()) {
    scan.info.has_color = true;
    scan.info.color_bits = 16;
    scan.info.color_source = shift == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
  } else if (n > 0) {
    // A constant intensity (often 0: not recorded) gives the height ramp, as in the LAS reader.
    const auto [lo, hi] = std::minmax_element(intensity.begin(), intensity.end());
    if (*lo == *hi) intensity.clear();
  }
  io::FinishScan(&builder, intensity);  // "no points", and the colour fallback without RGB
  intensity = io::IntensityVector();
  scan.info.load_seconds = Since(start);

  Octree::SortAndBoundNodes(points, &table, threads);
  SpacingOptions so = spacing_options;
  if (so.threads == 0) so.threads = threads;
  out.spacing = EstimateSpacing(points, so);
  out.info = scan.info;
  out.octree = Octree::FromParts(std::move(points), std::move(table), origin, out.spacing.median);
  return out;
}

}  // namespace autotour::pipeline
