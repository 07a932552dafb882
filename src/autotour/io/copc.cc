#include "autotour/io/copc.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_set>

#include "autotour/io/binary.h"
#include "autotour/io/cloud_builder.h"

namespace autotour::io {
namespace {

// LAS 1.4 public header (ASPRS LAS 1.4 R15, Table 3): its size and the fields used here.
constexpr std::size_t kHeader14Size = 375;
// Offset of R, G, B in PDRF 7 and 8 (after the 30 bytes of PDRF 6), and of the intensity.
constexpr std::size_t kRgbOffset = 30;
constexpr std::size_t kIntensityOffset = 12;

std::string KeyName(const CopcKey& k) { return fmt::format("{}-{}-{}-{}", k.level, k.x, k.y, k.z); }

// Whether [offset, offset + size) lies inside a file of `file_size` bytes (no overflow).
bool Inside(std::uint64_t offset, std::uint64_t size, std::uint64_t file_size) {
  return offset <= file_size && size <= file_size - offset;
}

void ParseHeader(const InputBytes& file, CopcFile* c) {
  const std::string& path = file.path();
  const std::uint8_t* d = file.bytes().data();
  if (file.size() < kCopcInfoOffset + kCopcInfoSize) {
    throw InputError(fmt::format("truncated COPC file: {} bytes, the LAS 1.4 header and the COPC "
                                 "info VLR need {}",
                                 file.size(), kCopcInfoOffset + kCopcInfoSize),
                     path);
  }
  if (std::memcmp(d, "LASF", 4) != 0) throw InputError("not a LAS file (no LASF signature)", path);
  if (d[24] != 1 || d[25] < 4) {
    throw InputError(fmt::format("COPC needs LAS 1.4, the file is LAS {}.{}", d[24], d[25]), path);
  }
  const std::size_t header_size = LoadLE<std::uint16_t>(d + 94);
  c->offset_to_points = LoadLE<std::uint32_t>(d + 96);
  c->pdrf = d[104] & 0x3F;  // bits 6 and 7 mark LASzip compression
  c->record_length = LoadLE<std::uint16_t>(d + 105);
  c->point_count = LoadLE<std::uint64_t>(d + 247);
  if (header_size < kHeader14Size) {
    throw InputError(fmt::format("malformed LAS 1.4 header: header size {}, at least {} expected",
                                 header_size, kHeader14Size),
                     path);
  }
  if (c->offset_to_points < kCopcInfoOffset + kCopcInfoSize || c->offset_to_points > file.size()) {
    throw InputError(fmt::format("malformed COPC file: point data offset {} is not after the info "
                                 "VLR and inside the file's {} bytes",
                                 c->offset_to_points, file.size()),
                     path);
  }
  if (c->pdrf < 6 || c->pdrf > 8) {
    throw InputError(
        fmt::format("COPC needs point data record format 6, 7 or 8, the file has {}", c->pdrf),
        path);
  }
  const std::size_t min_length = c->pdrf == 6 ? 30 : c->pdrf == 7 ? 36 : 38;
  if (c->record_length < min_length) {
    throw InputError(fmt::format("malformed LAS header: point record length {} is shorter than "
                                 "the {} bytes of point data record format {}",
                                 c->record_length, min_length, c->pdrf),
                     path);
  }
  static constexpr char kAxis[3] = {'x', 'y', 'z'};
  for (int a = 0; a < 3; ++a) {
    c->scale[a] = LoadLE<double>(d + 131 + 8 * a);
    c->offset[a] = LoadLE<double>(d + 155 + 8 * a);
    // The bound of the LAS reader: every int32 times the scale plus the offset stays within
    // kMaxCoordinate, so no decoded point can be invalid.
    const double bound = std::abs(c->scale[a]) * 2147483648.0 + std::abs(c->offset[a]);
    if (!(c->scale[a] != 0.0 && bound <= kMaxCoordinate)) {
      throw InputError(fmt::format("malformed LAS header: {} scale {} and offset {} are not finite "
                                   "or allow coordinates beyond {}",
                                   kAxis[a], c->scale[a], c->offset[a], kMaxCoordinate),
                       path);
    }
  }
}

void ParseInfo(const InputBytes& file, CopcFile* c) {
  const std::string& path = file.path();
  if (!LooksLikeCopc(file.bytes())) {
    throw InputError(
        "not a COPC file: the first VLR is not the COPC info VLR (user \"copc\", "
        "record 1)",
        path);
  }
  const std::uint8_t* d = file.bytes().data();
  const std::size_t length = LoadLE<std::uint16_t>(d + kCopcInfoVlrOffset + 20);
  if (length < kCopcInfoSize) {
    throw InputError(
        fmt::format("malformed COPC info VLR: {} bytes, {} expected", length, kCopcInfoSize), path);
  }
  const std::uint8_t* p = d + kCopcInfoOffset;
  CopcInfo& info = c->info;
  for (int a = 0; a < 3; ++a) info.center[a] = LoadLE<double>(p + 8 * a);
  info.halfsize = LoadLE<double>(p + 24);
  info.spacing = LoadLE<double>(p + 32);
  info.root_page_offset = LoadLE<std::uint64_t>(p + 40);
  info.root_page_size = LoadLE<std::uint64_t>(p + 48);
  info.gpstime_min = LoadLE<double>(p + 56);
  info.gpstime_max = LoadLE<double>(p + 64);
  for (double v : info.center) {
    if (!ValidCoordinate(v)) {
      throw InputError(fmt::format("malformed COPC info VLR: octree center coordinate {}", v),
                       path);
    }
  }
  if (!(info.halfsize > 0 && info.halfsize <= kMaxCoordinate)) {
    throw InputError(fmt::format("malformed COPC info VLR: octree halfsize {}", info.halfsize),
                     path);
  }
  if (!(info.spacing > 0 && info.spacing <= 2 * info.halfsize)) {
    throw InputError(fmt::format("malformed COPC info VLR: root spacing {} (halfsize {})",
                                 info.spacing, info.halfsize),
                     path);
  }
}

// The LASzip VLR (user "laszip encoded", record 22204), found by walking the VLRs between the
// header and the points (each step >= 54 bytes, bounded by them), parsed and checked by the LAZ
// code (io/laz/laszip_vlr.h: the items are those of the point format, summing to the record
// length); COPC requires layered chunks.
void ParseLaszip(const InputBytes& file, CopcFile* c) {
  const std::string& path = file.path();
  const std::uint8_t* d = file.bytes().data();
  const std::uint32_t vlr_count = LoadLE<std::uint32_t>(d + 100);
  std::size_t pos = LoadLE<std::uint16_t>(d + 94);
  const std::size_t end = c->offset_to_points;
  static constexpr char kUser[16] = "laszip encoded";
  for (std::uint32_t v = 0; v < vlr_count && pos <= end && end - pos >= 54; ++v) {
    const std::size_t length = LoadLE<std::uint16_t>(d + pos + 20);
    if (end - pos - 54 < length) break;
    if (std::memcmp(d + pos + 2, kUser, sizeof(kUser)) == 0 &&
        LoadLE<std::uint16_t>(d + pos + 18) == 22204) {
      c->laszip = laz::ParseLaszipVlr(file.bytes().subspan(pos + 54, length), path);
      if (c->laszip.compressor != laz::Compressor::kLayeredChunked) {
        throw InputError(fmt::format("COPC needs LASzip's layered chunks (compressor 3), the file "
                                     "has compressor {}",
                                     static_cast<int>(c->laszip.compressor)),
                         path);
      }
      laz::CheckItems(c->laszip, c->pdrf, c->record_length, path);
      return;
    }
    pos += 54 + length;
  }
  throw InputError("COPC file without a LASzip VLR (user \"laszip encoded\", record 22204)", path);
}

// Reads one page's entries into `nodes`, queueing the child pages it references.
struct PageWalk {
  const InputBytes& file;
  CopcFile* c;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> queue;  // (offset, size) of pages to read
  std::unordered_set<std::uint64_t> seen;                      // page offsets queued
  std::uint64_t entries_read = 0;

  void Queue(std::uint64_t offset, std::uint64_t size, const std::string& what) {
    const std::string& path = file.path();
    if (size == 0 || size % kCopcEntrySize != 0 || !Inside(offset, size, file.size()) ||
        offset < c->offset_to_points) {
      throw InputError(fmt::format("malformed COPC hierarchy: {} ({} bytes at byte {}) is not a "
                                   "whole number of 32-byte entries after the points' start and "
                                   "inside the file's {} bytes",
                                   what, size, offset, file.size()),
                       path);
    }
    if (!seen.insert(offset).second) {
      throw InputError(
          fmt::format("malformed COPC hierarchy: the page at byte {} is referenced twice", offset),
          path);
    }
    queue.emplace_back(offset, size);
  }

  void Read(std::uint64_t offset, std::uint64_t size) {
    const std::string& path = file.path();
    const std::uint64_t n = size / kCopcEntrySize;
    // Disjoint pages hold at most file.size() / 32 entries in all: more means overlapping pages,
    // which could otherwise make the walk quadratic in the file size.
    entries_read += n;
    if (entries_read > file.size() / kCopcEntrySize) {
      throw InputError(
          "malformed COPC hierarchy: its pages overlap (more entries than the file "
          "has bytes for)",
          path);
    }
    ++c->pages;
    const std::uint8_t* p = file.bytes().data() + offset;
    for (std::uint64_t i = 0; i < n; ++i, p += kCopcEntrySize) {
      CopcKey key{LoadLE<std::int32_t>(p), LoadLE<std::int32_t>(p + 4), LoadLE<std::int32_t>(p + 8),
                  LoadLE<std::int32_t>(p + 12)};
      const auto data_offset = LoadLE<std::uint64_t>(p + 16);
      const auto byte_size = LoadLE<std::int32_t>(p + 24);
      const auto point_count = LoadLE<std::int32_t>(p + 28);
      if (key.level < 0) continue;  // "a value < 0 indicates an invalid VoxelKey": no node
      if (key.level > kMaxCopcLevel) {
        throw InputError(fmt::format("malformed COPC hierarchy: node {} is deeper than level {}",
                                     KeyName(key), kMaxCopcLevel),
                         path);
      }
      const std::int64_t cells = std::int64_t{1} << key.level;
      if (key.x < 0 || key.y < 0 || key.z < 0 || key.x >= cells || key.y >= cells ||
          key.z >= cells) {
        throw InputError(fmt::format("malformed COPC hierarchy: node {} lies outside the {}^3 grid "
                                     "of its level",
                                     KeyName(key), cells),
                         path);
      }
      if (point_count == -1) {
        Queue(data_offset, static_cast<std::uint64_t>(std::max(byte_size, 0)),
              "the page of node " + KeyName(key));
        continue;
      }
      if (point_count < -1) {
        throw InputError(fmt::format("malformed COPC hierarchy: node {} has point count {}",
                                     KeyName(key), point_count),
                         path);
      }
      CopcNode node;
      node.key = key;
      if (point_count > 0) {
        if (byte_size <= 0 || data_offset < c->offset_to_points ||
            !Inside(data_offset, static_cast<std::uint64_t>(byte_size), file.size())) {
          throw InputError(fmt::format("malformed COPC hierarchy: the chunk of node {} ({} bytes "
                                       "at byte {}) is not inside the point data",
                                       KeyName(key), byte_size, data_offset),
                           path);
        }
        node.offset = data_offset;
        node.byte_size = static_cast<std::uint32_t>(byte_size);
        node.point_count = static_cast<std::uint32_t>(point_count);
      }
      c->nodes.push_back(node);
    }
  }
};

}  // namespace

bool LooksLikeCopc(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kCopcInfoOffset) return false;
  const std::uint8_t* d = bytes.data();
  static constexpr char kUser[16] = {'c', 'o', 'p', 'c'};  // NUL-padded
  return std::memcmp(d, "LASF", 4) == 0 && d[24] == 1 && d[25] >= 4 &&
         std::memcmp(d + kCopcInfoVlrOffset + 2, kUser, sizeof(kUser)) == 0 &&
         LoadLE<std::uint16_t>(d + kCopcInfoVlrOffset + 18) == 1;
}

CopcFile ParseCopc(const InputBytes& file) {
  const std::string& path = file.path();
  CopcFile c;
  ParseHeader(file, &c);
  ParseInfo(file, &c);
  ParseLaszip(file, &c);
  PageWalk walk{file, &c, {}, {}, 0};
  walk.Queue(c.info.root_page_offset, c.info.root_page_size, "the root page");
  for (std::size_t i = 0; i < walk.queue.size(); ++i) {
    walk.Read(walk.queue[i].first, walk.queue[i].second);
  }
  std::sort(c.nodes.begin(), c.nodes.end(),
            [](const CopcNode& a, const CopcNode& b) { return a.key < b.key; });
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < c.nodes.size(); ++i) {
    const CopcKey& k = c.nodes[i].key;
    if (i > 0 && c.nodes[i - 1].key == k) {
      throw InputError(fmt::format("malformed COPC hierarchy: node {} is listed twice", KeyName(k)),
                       path);
    }
    if (k.level > 0) {
      const CopcKey parent = k.Parent();
      const auto it = std::lower_bound(
          c.nodes.begin(), c.nodes.begin() + static_cast<std::ptrdiff_t>(i), parent,
          [](const CopcNode& n, const CopcKey& key) { return n.key < key; });
      if (it == c.nodes.begin() + static_cast<std::ptrdiff_t>(i) || !(it->key == parent)) {
        throw InputError(fmt::format("malformed COPC hierarchy: node {} has no parent node {}",
                                     KeyName(k), KeyName(parent)),
                         path);
      }
    }
    total += c.nodes[i].point_count;
    c.levels = std::max(c.levels, k.level + 1);
  }
  if (c.nodes.empty() || !(c.nodes.front().key == CopcKey{})) {
    throw InputError("malformed COPC hierarchy: no root node 0-0-0-0", path);
  }
  if (total != c.point_count) {
    throw InputError(fmt::format("COPC hierarchy holds {} points, the LAS header declares {}",
                                 total, c.point_count),
                     path);
  }
  return c;
}

std::uint64_t CopcRecordsToPoints(const CopcFile& copc, const std::uint8_t* records,
                                  std::uint32_t count, const Eigen::Vector3d& origin,
                                  int color_shift, Point* out, float* intensity) {
  const std::size_t stride = copc.record_length;
  const double sx = copc.scale[0], sy = copc.scale[1], sz = copc.scale[2];
  const double ox = copc.offset[0], oy = copc.offset[1], oz = copc.offset[2];
  const bool rgb = copc.has_rgb();
  std::uint64_t saturated = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint8_t* p = records + i * stride;
    Point q;
    // The LAS reader's arithmetic (las_reader.cc DecodePoints): the same floats for the same file.
    q.x = static_cast<float>((LoadLE<std::int32_t>(p) * sx + ox) - origin.x());
    q.y = static_cast<float>((LoadLE<std::int32_t>(p + 4) * sy + oy) - origin.y());
    q.z = static_cast<float>((LoadLE<std::int32_t>(p + 8) * sz + oz) - origin.z());
    if (rgb) {
      std::uint8_t* channel[3] = {&q.r, &q.g, &q.b};
      for (int k = 0; k < 3; ++k) {
        const unsigned v = LoadLE<std::uint16_t>(p + kRgbOffset + 2 * k) >> color_shift;
        saturated += v > 255;
        *channel[k] = static_cast<std::uint8_t>(std::min(v, 255u));
      }
    } else {
      q.r = q.g = q.b = 0;
      if (intensity != nullptr) intensity[i] = LoadLE<std::uint16_t>(p + kIntensityOffset);
    }
    q.spacing_code = 0;
    out[i] = q;
  }
  return saturated;
}

unsigned CopcMaxColor(const CopcFile& copc, const std::uint8_t* records, std::uint32_t count) {
  if (!copc.has_rgb()) return 0;
  unsigned m = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint8_t* c = records + i * copc.record_length + kRgbOffset;
    m = std::max({m, unsigned{LoadLE<std::uint16_t>(c)}, unsigned{LoadLE<std::uint16_t>(c + 2)},
                  unsigned{LoadLE<std::uint16_t>(c + 4)}});
  }
  return m;
}

}  // namespace autotour::io
