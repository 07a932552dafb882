#include "autotour/pipeline/copc_octree.h"

#include <fmt/format.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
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

// Every node's chunk declares its own point count (a u32 after its raw first record, layered
// chunks, io/laz/layered_chunk.h): checked against the hierarchy's before anything is allocated
// for the points, so a hierarchy that lies about a count is refused at once (a chunk lying the
// same way is found by its decode).
void CheckChunkCounts(const io::CopcFile& copc, std::span<const std::uint8_t> bytes,
                      const std::string& path) {
  const std::size_t record = copc.record_length;
  for (const io::CopcNode& e : copc.nodes) {
    if (e.point_count == 0 || (e.point_count == 1 && e.byte_size == record)) continue;
    const std::string where =
        fmt::format("{}, node {}-{}-{}-{}", path, e.key.level, e.key.x, e.key.y, e.key.z);
    if (e.byte_size < record + 4) {
      throw InputError(fmt::format("truncated LAZ chunk: {} bytes, its first point and point "
                                   "count need {}",
                                   e.byte_size, record + 4),
                       where);
    }
    const auto stored = io::LoadLE<std::uint32_t>(bytes.data() + e.offset + record);
    if (stored != e.point_count) {
      throw InputError(fmt::format("the node's chunk holds {} points, the COPC hierarchy says {}",
                                   stored, e.point_count),
                       where);
    }
  }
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

std::uint64_t CopcPointCount(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::uint8_t head[255] = {};
  if (!in.read(reinterpret_cast<char*>(head), sizeof(head))) return 0;
  return io::LoadLE<std::uint64_t>(head + 247);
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
  if (!decoder_in) CheckChunkCounts(copc, bytes, path);  // LAZ chunks (not the tests' raw ones)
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

// ---- Nodes on demand ------------------------------------------------------------------------

CopcNodeCache::~CopcNodeCache() {
  if (points_ != nullptr) ::munmap(points_, mapped_bytes_);
}

bool CopcNodeCache::resident(std::uint32_t node) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_.at(node).resident;
}

CopcNodeCache::Stats CopcNodeCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Stats s = stats_;
  s.resident_nodes = 0;
  for (const State& st : state_) s.resident_nodes += st.resident;
  return s;
}

bool CopcNodeCache::Acquire(std::uint32_t node, bool force) {
  std::lock_guard<std::mutex> lock(mutex_);
  State& s = state_.at(node);
  s.last_use = ++clock_;
  if (s.resident) {
    ++s.pins;
    return true;
  }
  const std::uint64_t need = std::uint64_t{(*table_)[node].count} * sizeof(Point);
  // Room: the least recently used unpinned nodes go first (ties: the lower index), never the root.
  while (stats_.resident_bytes + need > stats_.bound_bytes) {
    std::int64_t victim = -1;
    for (std::size_t i = 1; i < state_.size(); ++i) {
      const State& v = state_[i];
      if (v.resident && v.pins == 0 && (*table_)[i].count > 0 &&
          (victim < 0 || v.last_use < state_[static_cast<std::size_t>(victim)].last_use)) {
        victim = static_cast<std::int64_t>(i);
      }
    }
    if (victim < 0) break;
    Evict(static_cast<std::uint32_t>(victim));
  }
  if (stats_.resident_bytes + need > stats_.bound_bytes && !force) {
    ++stats_.refusals;
    return false;
  }
  Decode(node);
  s.resident = true;
  ++s.pins;
  stats_.resident_bytes += need;
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.resident_bytes);
  return true;
}

void CopcNodeCache::Release(std::uint32_t node) {
  std::lock_guard<std::mutex> lock(mutex_);
  State& s = state_.at(node);
  AT_CHECK(s.pins > 0);
  --s.pins;
}

void CopcNodeCache::Decode(std::uint32_t node) {
  const OctreeNode& n = (*table_)[node];
  if (n.count == 0) return;
  const io::CopcNode& e = copc_.nodes[copc_index_[node]];
  records_.resize(static_cast<std::size_t>(n.count) * copc_.record_length);
  decoder_(
      file_->bytes().subspan(e.offset, e.byte_size), n.count, records_.data(),
      fmt::format("{}, node {}-{}-{}-{}", file_->path(), e.key.level, e.key.x, e.key.y, e.key.z));
  Point* p = points_ + n.first;
  intensity_.resize(copc_.has_rgb() ? 0 : n.count);
  const std::uint64_t saturated =
      io::CopcRecordsToPoints(copc_, records_.data(), n.count, origin_, color_shift_, p,
                              copc_.has_rgb() ? nullptr : intensity_.data());
  if (saturated > 0 && !warned_saturation_) {
    warned_saturation_ = true;
    spdlog::warn("{}: node {}-{}-{}-{} has 16-bit colours after an 8-bit root: they saturate",
                 file_->path(), e.key.level, e.key.x, e.key.y, e.key.z);
  }
  if (!copc_.has_rgb()) {
    for (std::uint32_t k = 0; k < n.count; ++k) {
      if (grey_) {
        p[k].r = p[k].g = p[k].b = io::IntensityGrey(intensity_[k], grey_lo_, grey_hi_);
      } else {
        io::HeightRampColor(p[k].z, ramp_lo_, ramp_hi_, &p[k]);
      }
    }
  }
  // The node's Morton order (the same sort as the full decode: the node alone, as a leaf).
  std::vector<OctreeNode> one = {n};
  one[0].child_mask = 0;
  one[0].first_child = 0;
  Octree::SortAndBoundNodes(std::span<Point>(points_, copc_.point_count), &one, 1);
  ++stats_.decodes;
}

void CopcNodeCache::Evict(std::uint32_t node) {
  const OctreeNode& n = (*table_)[node];
  // The whole pages inside the node's span go back to the kernel (the pages it shares with its
  // neighbours stay: they may be resident).
  const auto page = static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
  const std::uint64_t begin = n.first * sizeof(Point), end = (n.first + n.count) * sizeof(Point);
  const std::uint64_t lo = (begin + page - 1) / page * page, hi = end / page * page;
  if (hi > lo) {
    ::madvise(reinterpret_cast<std::uint8_t*>(points_) + lo, hi - lo, MADV_DONTNEED);
  }
  state_[node].resident = false;
  stats_.resident_bytes -= std::uint64_t{n.count} * sizeof(Point);
  ++stats_.evictions;
}

CopcOctree OpenCopcOnDemand(const std::string& path, std::uint64_t cache_bytes,
                            const SpacingOptions& spacing_options,
                            const CopcChunkDecoder& decoder_in) {
  const auto start = std::chrono::steady_clock::now();
  auto file = std::make_shared<const MappedFile>(path);
  CopcOctree out;
  out.copc = io::ParseCopc(io::InputBytes(file->bytes(), path));
  const io::CopcFile& copc = out.copc;
  if (!decoder_in) CheckChunkCounts(copc, file->bytes(), path);
  auto cache = std::shared_ptr<CopcNodeCache>(new CopcNodeCache());
  cache->file_ = file;
  cache->copc_ = copc;
  cache->decoder_ = decoder_in ? decoder_in : LazDecoder(copc);
  cache->origin_ = io::OriginFor(copc.info.center[0], copc.info.center[1], copc.info.center[2]);
  const Eigen::Vector3d origin = cache->origin_;
  auto table =
      std::make_shared<std::vector<OctreeNode>>(CopcNodeTable(copc, origin, &cache->copc_index_));
  cache->table_ = table;
  cache->state_.resize(table->size());
  const std::uint64_t n = copc.point_count;
  if (n == 0) throw InputError("the scan has no points", path);
  // Address space for every point, committed only where nodes are decoded.
  cache->mapped_bytes_ = static_cast<std::size_t>(n * sizeof(Point));
  void* mem = ::mmap(nullptr, cache->mapped_bytes_, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (mem == MAP_FAILED) {
    throw InputError(fmt::format("cannot reserve address space for {} points", n), path);
  }
  cache->points_ = static_cast<Point*>(mem);
  std::uint32_t largest = 0;
  for (const io::CopcNode& e : copc.nodes) largest = std::max(largest, e.point_count);
  CheckMemory(static_cast<std::uint64_t>(largest) * copc.record_length, "decoding the COPC nodes",
              path);
  cache->stats_.bound_bytes =
      std::max<std::uint64_t>(cache_bytes, std::uint64_t{(*table)[0].count} * sizeof(Point));

  // The root's records choose the colour policy (a subsample of the whole scan).
  const OctreeNode& root = (*table)[0];
  const io::CopcNode& root_entry = copc.nodes[cache->copc_index_[0]];
  std::vector<std::uint8_t> records(static_cast<std::size_t>(root.count) * copc.record_length);
  if (root.count > 0) {
    cache->decoder_(file->bytes().subspan(root_entry.offset, root_entry.byte_size), root.count,
                    records.data(), path + ", node 0-0-0-0");
  }
  io::ScanInfo& info = out.info;
  info.path = path;
  info.format = fmt::format("copc (las 1.4 pdrf {})", copc.pdrf);
  info.declared_points = n;
  info.points = n;
  if (copc.has_rgb()) {
    cache->color_shift_ =
        io::ColorShiftFor16Bit(io::CopcMaxColor(copc, records.data(), root.count));
    info.has_color = true;
    info.color_bits = 16;
    info.color_source = cache->color_shift_ == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
  } else {
    std::vector<Point> tmp(root.count);
    std::vector<float> intensity(root.count);
    io::CopcRecordsToPoints(copc, records.data(), root.count, origin, 0, tmp.data(),
                            intensity.data());
    const auto [lo, hi] = io::IntensityRange(intensity);
    const auto [mn, mx] = std::minmax_element(intensity.begin(), intensity.end());
    cache->grey_ = root.count > 0 && *mn != *mx;
    cache->grey_lo_ = lo;
    cache->grey_hi_ = hi;
    // The height ramp over the header's z range (LAS 1.4 header: max z at 211, min z at 219).
    const std::uint8_t* d = file->bytes().data();
    cache->ramp_lo_ = static_cast<float>(io::LoadLE<double>(d + 219) - origin.z());
    cache->ramp_hi_ = static_cast<float>(io::LoadLE<double>(d + 211) - origin.z());
    info.color_source = cache->grey_ ? ColorSource::kIntensity : ColorSource::kHeightRamp;
    info.warnings.push_back(cache->grey_
                                ? "no colour in the file: intensity used as grey (the range of "
                                  "the root node's)"
                                : "no colour in the file: height ramp");
  }
  // The root stays resident (pinned for good); the largest leaf gives the spacing estimate (a
  // leaf holds every remaining point of its cube).
  // (the largest that fits in the bound beside the root; the root itself if none does).
  cache->Acquire(0, /*force=*/true);
  std::uint32_t leaf = 0;
  const std::uint64_t room = cache->stats_.bound_bytes - cache->stats_.resident_bytes;
  for (std::uint32_t i = 0; i < table->size(); ++i) {
    const OctreeNode& l = (*table)[i];
    if (l.is_leaf() && std::uint64_t{l.count} * sizeof(Point) <= room &&
        l.count > (*table)[leaf].count) {
      leaf = i;
    }
  }
  {
    NodePins pin;
    pin.Acquire(cache.get(), leaf, /*force=*/true);
    const OctreeNode& l = (*table)[leaf];
    SpacingOptions so = spacing_options;
    if (so.threads == 0) so.threads = 1;
    out.spacing = EstimateSpacing(std::span<const Point>(cache->points_ + l.first, l.count), so);
  }
  // The bounding box: the header's (checked finite, else the root cube).
  BoundingBox box;
  {
    const std::uint8_t* d = file->bytes().data();
    bool ok = true;
    for (int a = 0; a < 3; ++a) {
      const double mx = io::LoadLE<double>(d + 179 + 16 * a),
                   mn = io::LoadLE<double>(d + 187 + 16 * a);
      ok = ok && std::isfinite(mn) && std::isfinite(mx) && mn <= mx;
      box.min[a] = mn;
      box.max[a] = mx;
    }
    if (!ok) {
      for (int a = 0; a < 3; ++a) {
        box.min[a] = copc.info.center[a] - copc.info.halfsize;
        box.max[a] = copc.info.center[a] + copc.info.halfsize;
      }
    }
  }
  struct Keep {
    std::shared_ptr<CopcNodeCache> cache;  // owns the reserved points
    std::shared_ptr<std::vector<OctreeNode>> table;
  };
  auto keep = std::make_shared<Keep>(Keep{cache, table});
  out.octree = Octree::FromStorage(std::span<const Point>(cache->points_, n), *table, origin,
                                   out.spacing.median, box, keep);
  out.octree.set_residency(cache);
  out.cache = cache;
  info.load_seconds = Since(start);
  return out;
}

}  // namespace autotour::pipeline
