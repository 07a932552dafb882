// LAS reader: versions 1.0-1.4, point data record formats (PDRF) 0-10, little endian, by the ASPRS
// specification. Only what autotour needs is decoded: X/Y/Z, RGB where the format has it, and the
// intensity (for the grey fallback) where it does not. Every other field, extra bytes included, is
// skipped by using the header's record length as the stride.
//
// Robustness rules (see /work/shared/data/peer_pdal/EXPECTATIONS.md, LAS section):
//  * nothing is allocated or looped over from a header count before that count is checked
//    against the bytes that are really there (garbage_nVariableLength.las declares ~10^9 VLRs);
//  * the points start at offset_to_points, never at header_size (LAS 1.0 pad bytes, 0xCCDD);
//  * points outside the header bbox are kept: the bbox is computed from the data elsewhere;
//  * LAZ (LASzip-compressed LAS, PDRF bit 7 set) is decoded chunk by chunk (laz/): the chunks'
//    records are rebuilt in the LAS layout and then converted by the same record arithmetic.
//
// The decode itself is one tight loop per thread, writing straight into the pre-sized point
// array (no per-point builder call): the real scans are millions of points.

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <vector>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "autotour/core/memory.h"
#include "autotour/core/parallel.h"
#include "autotour/io/binary.h"
#include "autotour/io/laz/chunk_decoder.h"
#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/readers.h"

namespace autotour::io {
namespace {

// Size in bytes of the LAS 1.0-1.2 public header, the smallest a valid file can have.
constexpr std::size_t kMinHeaderSize = 227;
// Size in bytes of the LAS 1.4 public header (with the 64-bit point count and EVLR fields).
constexpr std::size_t kHeader14Size = 375;
// Size in bytes of a VLR's own header (reserved, user id, record id, length, description).
constexpr std::size_t kVlrHeaderSize = 54;
// Below this many points a second thread costs more than it saves.
constexpr std::uint64_t kParallelMinPoints = 1 << 16;
// Threads for the decode: it is memory-bound, so more threads gain little (and the target
// machines have two cores).
constexpr int kMaxReadThreads = 2;

// What a point data record format fixes: its minimum record size in bytes, and the byte offset
// of its 16-bit R, G, B fields (-1 when the format has no colour). Indexed by PDRF 0-10.
struct PdrfLayout {
  std::size_t min_size;
  int rgb_offset;
};
constexpr std::array<PdrfLayout, 11> kPdrfLayouts = {{
    {20, -1},  // 0: core fields
    {28, -1},  // 1: + GPS time
    {26, 20},  // 2: + RGB
    {34, 28},  // 3: + GPS time + RGB
    {57, -1},  // 4: 1 + wave packet
    {63, 28},  // 5: 3 + wave packet
    {30, -1},  // 6: 1.4 core (extended flags, 16-bit scan angle) + GPS time
    {36, 30},  // 7: 6 + RGB
    {38, 30},  // 8: 7 + NIR
    {59, -1},  // 9: 6 + wave packet
    {67, 30},  // 10: 8 + wave packet
}};
// Byte offset of the 16-bit intensity in every PDRF (after the three int32 coordinates).
constexpr std::size_t kIntensityOffset = 12;

// The public-header fields the reader uses, already validated by ParseHeader().
struct Header {
  int version_major = 0;
  int version_minor = 0;
  std::size_t header_size = 0;       // bytes of the public header
  std::size_t offset_to_points = 0;  // byte offset of the first point record
  std::uint32_t vlr_count = 0;       // declared number of VLRs (unchecked until WalkVlrs)
  int pdrf = 0;                      // point data record format, compression bits masked off
  bool compressed = false;           // LAZ: PDRF bit 7 (or LASzip 1.x's bit 6) set
  std::size_t record_length = 0;     // bytes per point record: the stride
  std::uint32_t legacy_count = 0;    // the 32-bit point count of every version
  std::uint64_t count64 = 0;         // the 1.4 64-bit point count (0 before 1.4)
  std::uint64_t point_count = 0;     // the count used: count64 when set (1.4+), else legacy
  std::uint64_t evlr_start = 0;      // 1.4: byte offset of the first extended VLR (0 = none)
  std::uint32_t evlr_count = 0;      // 1.4: number of extended VLRs
  std::array<double, 3> scale{};     // world = integer * scale + offset, per axis
  std::array<double, 3> offset{};
  // Informational only (debug log): never used to clip, points outside it are normal
  // (spurious.las), and the bbox shown to users is computed from the data.
  std::array<double, 3> bbox_min{};
  std::array<double, 3> bbox_max{};
};

Header ParseHeader(const InputBytes& file, CloudBuilder* builder) {
  const std::string& path = file.path();
  const std::uint8_t* d = file.bytes().data();
  const std::size_t size = file.size();
  if (size < 4 || std::memcmp(d, "LASF", 4) != 0) {
    throw InputError("not a LAS file (no LASF signature)", path);
  }
  if (size < kMinHeaderSize) {
    throw InputError(fmt::format("truncated LAS header: the file has {} bytes, a LAS header needs "
                                 "at least {}",
                                 size, kMinHeaderSize),
                     path);
  }
  Header h;
  h.version_major = d[24];
  h.version_minor = d[25];
  if (h.version_major != 1) {
    throw InputError(fmt::format("unsupported LAS version {}.{} (only 1.x exists)", h.version_major,
                                 h.version_minor),
                     path);
  }
  if (h.version_minor > 4) {
    // Later 1.x versions are meant to stay compatible with 1.4's layout.
    builder->Warn(fmt::format("LAS version 1.{} is newer than 1.4: read as 1.4", h.version_minor));
  }
  h.header_size = LoadLE<std::uint16_t>(d + 94);
  h.offset_to_points = LoadLE<std::uint32_t>(d + 96);
  h.vlr_count = LoadLE<std::uint32_t>(d + 100);
  const std::uint8_t raw_pdrf = d[104];
  h.record_length = LoadLE<std::uint16_t>(d + 105);
  h.legacy_count = LoadLE<std::uint32_t>(d + 107);
  for (int a = 0; a < 3; ++a) {
    h.scale[a] = LoadLE<double>(d + 131 + 8 * a);
    h.offset[a] = LoadLE<double>(d + 155 + 8 * a);
    // Stored as max x, min x, max y, min y, max z, min z.
    h.bbox_max[a] = LoadLE<double>(d + 179 + 16 * a);
    h.bbox_min[a] = LoadLE<double>(d + 187 + 16 * a);
  }

  // LASzip marks compressed files by setting bit 7 (and, in early versions, bit 6) of the PDRF.
  h.compressed = (raw_pdrf & 0xC0) != 0;
  h.pdrf = raw_pdrf & 0x3F;
  if (h.pdrf >= static_cast<int>(kPdrfLayouts.size())) {
    throw InputError(
        fmt::format("unsupported LAS point data record format {} (0-10 exist)", h.pdrf), path);
  }
  if (h.header_size < kMinHeaderSize) {
    throw InputError(fmt::format("malformed LAS header: header size {} is below the minimum {}",
                                 h.header_size, kMinHeaderSize),
                     path);
  }
  if (h.header_size > size) {
    throw InputError(fmt::format("truncated LAS header: header size {} exceeds the file's {} bytes",
                                 h.header_size, size),
                     path);
  }
  if (h.version_minor >= 4) {
    if (h.header_size < kHeader14Size) {
      throw InputError(
          fmt::format("malformed LAS 1.{} header: header size {}, at least {} expected",
                      h.version_minor, h.header_size, kHeader14Size),
          path);
    }
    h.evlr_start = LoadLE<std::uint64_t>(d + 235);
    h.evlr_count = LoadLE<std::uint32_t>(d + 243);
    h.count64 = LoadLE<std::uint64_t>(d + 247);
  }
  if (h.offset_to_points < h.header_size) {
    throw InputError(
        fmt::format("malformed LAS header: point data offset {} lies inside the {}-byte "
                    "header",
                    h.offset_to_points, h.header_size),
        path);
  }
  if (h.offset_to_points > size) {
    throw InputError(fmt::format("truncated LAS file: point data offset {} is beyond the file's {} "
                                 "bytes",
                                 h.offset_to_points, size),
                     path);
  }
  const std::size_t min_size = kPdrfLayouts[h.pdrf].min_size;
  if (h.record_length < min_size) {
    throw InputError(fmt::format("malformed LAS header: point record length {} is shorter than "
                                 "the {} bytes of point data record format {}",
                                 h.record_length, min_size, h.pdrf),
                     path);
  }
  static constexpr char kAxis[3] = {'x', 'y', 'z'};
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(h.scale[a]) || h.scale[a] == 0.0) {
      throw InputError(
          fmt::format("malformed LAS header: {} scale factor is {}", kAxis[a], h.scale[a]), path);
    }
    if (!std::isfinite(h.offset[a])) {
      throw InputError(fmt::format("malformed LAS header: {} offset is {}", kAxis[a], h.offset[a]),
                       path);
    }
    // The extreme int32 values times the scale plus the offset bound every coordinate: checking
    // it once here against kMaxCoordinate (cloud_builder.h, the limit of every reader; real data
    // is below 1e8) means the decode loop cannot produce an invalid or float-overflowing value.
    const double bound = std::abs(h.scale[a]) * 2147483648.0 + std::abs(h.offset[a]);
    if (!(bound <= kMaxCoordinate)) {
      throw InputError(fmt::format("malformed LAS header: {} scale {} and offset {} allow "
                                   "coordinates beyond {}",
                                   kAxis[a], h.scale[a], h.offset[a], kMaxCoordinate),
                       path);
    }
  }

  // 1.4 moved the count to 64 bits; writers set the legacy one to 0 for PDRF 6-10 or > 2^32
  // points, so the 64-bit count wins when it is set, and a non-zero legacy count must agree.
  h.point_count = h.legacy_count;
  if (h.version_minor >= 4 && h.count64 != 0) {
    if (h.legacy_count != 0 && h.legacy_count != h.count64) {
      const std::string message =
          fmt::format("LAS header point counts disagree: legacy {}, 64-bit {}; using {}",
                      h.legacy_count, h.count64, h.count64);
      if (builder->options().strict) throw InputError(message, path);
      builder->Warn(message);
    }
    h.point_count = h.count64;
  }
  return h;
}

// Checks that the declared points fit in the file, before anything is allocated for them.
// Extended VLRs (1.4) follow the points, so when their offset is plausible the points must end
// before it; bytes beyond the points (padding, EVLRs, waveforms) are fine.
void CheckPointsFit(const Header& h, const InputBytes& file) {
  std::size_t end = file.size();
  const bool evlrs_bound =
      h.evlr_count > 0 && h.evlr_start >= h.offset_to_points && h.evlr_start <= file.size();
  if (evlrs_bound) end = static_cast<std::size_t>(h.evlr_start);
  // Division, not count * length: a garbage 64-bit count would overflow the product.
  const std::uint64_t holds = (end - h.offset_to_points) / h.record_length;
  if (h.point_count > holds) {
    throw InputError(
        fmt::format("LAS header declares {} points, the file holds {}{}", h.point_count, holds,
                    evlrs_bound
                        ? fmt::format(" (before the extended VLRs at byte {})", h.evlr_start)
                        : std::string()),
        file.path());
  }
}

// Walks the VLRs to check their count: each one must fit between the header and the point data.
// The loop is bounded by those bytes (each step moves >= 54 bytes), never by the count alone.
// Returns the payload of the LASzip VLR (user "laszip encoded", record 22204; empty if none).
std::span<const std::uint8_t> WalkVlrs(const Header& h, const InputBytes& file,
                                       CloudBuilder* builder) {
  const std::uint8_t* d = file.bytes().data();
  std::size_t pos = h.header_size;
  const std::size_t end = h.offset_to_points;
  std::uint32_t present = 0;
  std::span<const std::uint8_t> laszip;
  static constexpr char kLaszipUser[16] = "laszip encoded";
  while (present < h.vlr_count && end - pos >= kVlrHeaderSize) {
    const std::size_t length = LoadLE<std::uint16_t>(d + pos + 20);  // may be 0: valid
    if (end - pos - kVlrHeaderSize < length) break;
    if (std::memcmp(d + pos + 2, kLaszipUser, sizeof(kLaszipUser)) == 0 &&
        LoadLE<std::uint16_t>(d + pos + 18) == 22204 && laszip.empty()) {
      laszip = file.bytes().subspan(pos + kVlrHeaderSize, length);
    }
    pos += kVlrHeaderSize + length;
    ++present;
  }
  if (present < h.vlr_count) {
    const std::string message =
        fmt::format("header declares {} VLRs, {} present", h.vlr_count, present);
    if (builder->options().strict) {
      throw InputError("LAS " + message + " before the point data", file.path());
    }
    builder->Warn(message);
  }
  return laszip;
}

// Returns the right shift that maps the file's 16-bit colours to 8 bits: 0 when every R, G, B is
// <= 255 (8-bit values stored in 16-bit fields, common in LAS), else 8. A chunk stops scanning at
// the first value above 255, so 16-bit files decide at once; 8-bit ones need the full pass.
int ColorShift(const std::uint8_t* points, std::size_t stride, std::uint64_t n, int rgb_offset,
               int threads) {
  std::array<unsigned, kMaxReadThreads> chunk_max{};
  ParallelChunks(n, threads, [&](std::size_t begin, std::size_t end, int chunk) {
    unsigned m = 0;
    for (std::size_t i = begin; i < end && m <= 255; ++i) {
      const std::uint8_t* c = points + i * stride + rgb_offset;
      m = std::max({m, unsigned{LoadLE<std::uint16_t>(c)}, unsigned{LoadLE<std::uint16_t>(c + 2)},
                    unsigned{LoadLE<std::uint16_t>(c + 4)}});
    }
    chunk_max[chunk] = m;
  });
  return ColorShiftFor16Bit(*std::max_element(chunk_max.begin(), chunk_max.end()));
}

// Converts `n` point records (stride h.record_length) into out[0, n). Positions are
// (integer * scale + offset) in double, minus the origin, then stored as float: the same
// arithmetic as CloudBuilder::Add. With colour, R, G, B are shifted right by `shift`; without
// it, intensity[0, n) receives the intensity field and [*lo, *hi] is widened to its range.
inline void ConvertRecords(const Header& h, const std::uint8_t* points, std::size_t n,
                           const Eigen::Vector3d& origin, int shift, Point* out, float* intensity,
                           std::uint16_t* lo, std::uint16_t* hi) {
  const std::size_t stride = h.record_length;
  const int rgb = kPdrfLayouts[h.pdrf].rgb_offset;
  const double sx = h.scale[0], sy = h.scale[1], sz = h.scale[2];
  const double ox = h.offset[0], oy = h.offset[1], oz = h.offset[2];
  const double cx = origin.x(), cy = origin.y(), cz = origin.z();
  std::uint16_t ilo = *lo, ihi = *hi;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = points + i * stride;
    Point q;
    q.x = static_cast<float>((LoadLE<std::int32_t>(p) * sx + ox) - cx);
    q.y = static_cast<float>((LoadLE<std::int32_t>(p + 4) * sy + oy) - cy);
    q.z = static_cast<float>((LoadLE<std::int32_t>(p + 8) * sz + oz) - cz);
    if (rgb >= 0) {
      // After the shift every value is <= 255: the shift is 8 unless all values are <= 255.
      q.r = static_cast<std::uint8_t>(LoadLE<std::uint16_t>(p + rgb) >> shift);
      q.g = static_cast<std::uint8_t>(LoadLE<std::uint16_t>(p + rgb + 2) >> shift);
      q.b = static_cast<std::uint8_t>(LoadLE<std::uint16_t>(p + rgb + 4) >> shift);
    } else {
      q.r = q.g = q.b = 0;
      const std::uint16_t v = LoadLE<std::uint16_t>(p + kIntensityOffset);
      intensity[i] = v;
      ilo = std::min(ilo, v);
      ihi = std::max(ihi, v);
    }
    q.spacing_code = 0;
    out[i] = q;
  }
  *lo = ilo;
  *hi = ihi;
}

// Decodes all points into `out` (pre-sized to n), split over `threads`; `intensity` (pre-sized
// to n without colour, else null) as in ConvertRecords. Returns whether the intensities vary
// (false without them).
bool DecodePoints(const Header& h, const std::uint8_t* points, std::uint64_t n,
                  const Eigen::Vector3d& origin, int shift, int threads, Point* out,
                  float* intensity) {
  const std::size_t stride = h.record_length;
  const int rgb = kPdrfLayouts[h.pdrf].rgb_offset;
  std::array<std::uint16_t, kMaxReadThreads> lo{}, hi{};
  lo.fill(std::numeric_limits<std::uint16_t>::max());
  ParallelChunks(n, threads, [&](std::size_t begin, std::size_t end, int chunk) {
    ConvertRecords(h, points + begin * stride, end - begin, origin, shift, out + begin,
                   intensity != nullptr ? intensity + begin : nullptr, &lo[chunk], &hi[chunk]);
  });
  if (rgb >= 0) return false;
  return *std::max_element(hi.begin(), hi.end()) > *std::min_element(lo.begin(), lo.end());
}

// The LAZ side of a LAS header: the LASzip VLR parsed and checked against the PDRF, and where
// the chunks are. `points_end` bounds the point data (the extended VLRs follow it in 1.4).
struct LazLayout {
  laz::LaszipInfo info;
  laz::ChunkTable table;
};

LazLayout ReadLazLayout(const Header& h, const InputBytes& file,
                        std::span<const std::uint8_t> laszip_vlr) {
  const std::string& path = file.path();
  if (laszip_vlr.data() == nullptr) {
    throw InputError(
        "LAZ file without a LASzip VLR (\"laszip encoded\", record 22204): cannot "
        "tell how its points are compressed",
        path);
  }
  LazLayout laz;
  laz.info = laz::ParseLaszipVlr(laszip_vlr, path);
  laz::CheckItems(laz.info, h.pdrf, h.record_length, path);
  std::size_t end = file.size();
  if (h.evlr_count > 0 && h.evlr_start >= h.offset_to_points && h.evlr_start <= file.size()) {
    end = static_cast<std::size_t>(h.evlr_start);
  }
  laz.table =
      laz::ReadChunkTable(laz.info, file.bytes(), h.offset_to_points, end, h.point_count, path);
  return laz;
}

// Points to allocate before the first LAZ chunks are decoded: what the compressed bytes could
// plausibly hold (real LAZ takes 1-10 bytes per point, so 16 points per byte is generous). Past
// it the point array grows as chunks really decode (laz::DecodeChunks), so a header claiming
// billions of points in a few bytes cannot make the reader allocate for them.
constexpr std::uint64_t kLazPointsPerByte = 16;

// Decodes a LAZ file's points into the builder: chunks decoded on `threads` threads into
// per-thread record batches, each batch converted at its final index by ConvertRecords.
void ReadLazPoints(const Header& h, const InputBytes& file, const LazLayout& laz,
                   CloudBuilder* builder, IntensityVector* intensity) {
  const std::uint64_t n = h.point_count;
  const int rgb = kPdrfLayouts[h.pdrf].rgb_offset;
  ScanInfo& info = builder->scan().info;
  if (!laz.table.warning.empty()) {
    if (builder->options().strict) throw InputError("LAZ " + laz.table.warning, file.path());
    builder->Warn("LAZ " + laz.table.warning + ": decoding the chunks in order");
  }
  // The first point of the first chunk is stored raw: the origin comes from it, as for LAS.
  const std::uint8_t* first = file.bytes().data() + laz.table.chunks.front().offset;
  builder->set_origin(OriginFor(LoadLE<std::int32_t>(first) * h.scale[0] + h.offset[0],
                                LoadLE<std::int32_t>(first + 4) * h.scale[1] + h.offset[1],
                                LoadLE<std::int32_t>(first + 8) * h.scale[2] + h.offset[2]));
  builder->CheckMemoryFor(n);
  const Eigen::Vector3d origin = builder->scan().cloud.origin;
  PointVector& out = builder->scan().cloud.points;
  const int threads = n >= kParallelMinPoints ? std::min(DefaultThreadCount(), kMaxReadThreads) : 1;

  // Colour: ReadLas picks one 8-bit shift from the maximum of all colours, which a LAZ file only
  // knows once decoded. Each batch is converted with its own shift (0 when its maximum is
  // <= 255) and remembered; if the file's maximum turns out > 255 (shift 8), the batches stored
  // with shift 0 are fixed up by zeroing their colours: all their values are <= 255, so v >> 8
  // is 0 for each. Both cases give exactly what ReadLas gives on the uncompressed twin.
  struct Batch {
    std::uint64_t first;
    std::uint32_t count;
  };
  std::array<std::vector<Batch>, kMaxReadThreads> unshifted;
  std::array<unsigned, kMaxReadThreads> color_max{};
  std::array<std::uint16_t, kMaxReadThreads> lo{}, hi{};
  lo.fill(std::numeric_limits<std::uint16_t>::max());
  const std::uint64_t first_wave =
      std::max<std::uint64_t>(kParallelMinPoints, kLazPointsPerByte * file.size());
  laz::DecodeChunks(
      laz.info, laz.table, file.bytes(), threads, first_wave,
      [&](std::uint64_t points) {
        if (points <= out.size()) return;
        if (out.empty()) {
          out.reserve(points);
          AdviseHugePages(out.data(), points * sizeof(Point));
        }
        out.resize(points);
        if (rgb < 0) intensity->resize(points);
      },
      [&](int t, std::uint64_t first_point, const std::uint8_t* records, std::uint32_t count) {
        int shift = 0;
        if (rgb >= 0) {
          unsigned m = 0;
          for (std::uint32_t i = 0; i < count; ++i) {
            const std::uint8_t* c = records + i * h.record_length + rgb;
            m = std::max({m, unsigned{LoadLE<std::uint16_t>(c)},
                          unsigned{LoadLE<std::uint16_t>(c + 2)},
                          unsigned{LoadLE<std::uint16_t>(c + 4)}});
          }
          shift = ColorShiftFor16Bit(m);
          color_max[t] = std::max(color_max[t], m);
          if (shift == 0) unshifted[t].push_back({first_point, count});
        }
        ConvertRecords(h, records, count, origin, shift, out.data() + first_point,
                       rgb < 0 ? intensity->data() + first_point : nullptr, &lo[t], &hi[t]);
      },
      // ConvertRecords reads x, y, z, intensity and RGB only: a layered (LAS 1.4) chunk skips the
      // layers of the other fields (classification, flags, angles, GPS time...).
      file.path(), laz::kLayersForCloud);
  AT_CHECK(out.size() == n);
  if (rgb >= 0) {
    const int shift = ColorShiftFor16Bit(*std::max_element(color_max.begin(), color_max.end()));
    if (shift != 0) {
      for (const auto& batches : unshifted) {
        for (const Batch& b : batches) {
          for (std::uint64_t i = b.first; i < b.first + b.count; ++i)
            out[i].r = out[i].g = out[i].b = 0;
        }
      }
    }
    info.has_color = true;
    info.color_bits = 16;
    info.color_source = shift == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
  } else if (*std::max_element(hi.begin(), hi.end()) <= *std::min_element(lo.begin(), lo.end())) {
    intensity->clear();  // constant intensity: the height ramp instead (as for LAS)
  }
}

}  // namespace

void ReadLas(const InputBytes& file, CloudBuilder* builder, IntensityVector* intensity) {
  const Header h = ParseHeader(file, builder);
  if (!h.compressed) CheckPointsFit(h, file);
  const std::span<const std::uint8_t> laszip_vlr = WalkVlrs(h, file, builder);
  spdlog::debug(
      "LAS {}.{} pdrf {}{}: {} points of {} bytes at {}, {} VLRs, header bbox "
      "[{}, {}, {}]..[{}, {}, {}] ({})",
      h.version_major, h.version_minor, h.pdrf, h.compressed ? " (LAZ)" : "", h.point_count,
      h.record_length, h.offset_to_points, h.vlr_count, h.bbox_min[0], h.bbox_min[1], h.bbox_min[2],
      h.bbox_max[0], h.bbox_max[1], h.bbox_max[2], file.path());

  ScanInfo& info = builder->scan().info;
  info.format = fmt::format("las {}.{} pdrf {}", h.version_major, h.version_minor, h.pdrf);
  info.declared_points = h.point_count;
  if (h.compressed) {
    const LazLayout laz = ReadLazLayout(h, file, laszip_vlr);
    info.format = fmt::format("laz {}.{} pdrf {} ({})", h.version_major, h.version_minor, h.pdrf,
                              laz.info.Describe());
    if (h.point_count == 0) return;  // FinishScan reports "no points"
    ReadLazPoints(h, file, laz, builder, intensity);
    return;
  }
  const std::uint64_t n = h.point_count;
  if (n == 0) return;  // FinishScan reports "no points"

  const std::uint8_t* points = file.bytes().data() + h.offset_to_points;
  const int threads = n >= kParallelMinPoints ? std::min(DefaultThreadCount(), kMaxReadThreads) : 1;
  const int rgb = kPdrfLayouts[h.pdrf].rgb_offset;
  int shift = 0;
  if (rgb >= 0) {
    shift = ColorShift(points, h.record_length, n, rgb, threads);
    info.has_color = true;
    info.color_bits = 16;  // LAS colour fields are always 16-bit, whatever values they hold
    info.color_source = shift == 0 ? ColorSource::kRgb8 : ColorSource::kRgb16;
  }

  // Origin from the first point (same policy as CloudBuilder::Add): LAS coordinates are integers
  // times a checked finite scale, so every point is finite and point 0 is the first finite one.
  builder->set_origin(OriginFor(LoadLE<std::int32_t>(points) * h.scale[0] + h.offset[0],
                                LoadLE<std::int32_t>(points + 4) * h.scale[1] + h.offset[1],
                                LoadLE<std::int32_t>(points + 8) * h.scale[2] + h.offset[2]));
  builder->CheckMemoryFor(n);
  PointVector& out = builder->scan().cloud.points;
  out.resize(n);
  AdviseHugePages(out.data(), n * sizeof(Point));
  if (rgb < 0) {
    intensity->reserve(n);  // allocate untouched, advise, then zero-fill into huge pages
    AdviseHugePages(intensity->data(), n * sizeof(float));
    intensity->resize(n);
  }
  const bool intensity_varies =
      DecodePoints(h, points, n, builder->scan().cloud.origin, shift, threads, out.data(),
                   rgb < 0 ? intensity->data() : nullptr);
  // A constant intensity (often all 0: not recorded) would make a flat grey cloud with nothing
  // for the entropy to see; the height ramp is the more useful fallback then.
  if (rgb < 0 && !intensity_varies) intensity->clear();
}

std::vector<std::uint8_t> DecodeLazRecords(const InputBytes& file) {
  ReadOptions options;
  Scan scan;
  CloudBuilder builder(&scan, options);
  const Header h = ParseHeader(file, &builder);
  if (!h.compressed) throw InputError("not a LAZ file (PDRF compression bits clear)", file.path());
  const LazLayout laz = ReadLazLayout(h, file, WalkVlrs(h, file, &builder));
  std::vector<std::uint8_t> records;
  const int threads = std::min(DefaultThreadCount(), kMaxReadThreads);
  laz::DecodeChunks(
      laz.info, laz.table, file.bytes(), threads, kLazPointsPerByte * file.size(),
      [&](std::uint64_t points) { records.resize(points * h.record_length); },
      [&](int, std::uint64_t first_point, const std::uint8_t* batch, std::uint32_t count) {
        std::memcpy(records.data() + first_point * h.record_length, batch,
                    std::size_t{count} * h.record_length);
      },
      file.path());
  return records;
}

}  // namespace autotour::io
