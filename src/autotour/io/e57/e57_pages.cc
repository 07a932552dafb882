#include "autotour/io/e57/e57_pages.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstring>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "autotour/core/error.h"
#include "autotour/io/binary.h"

namespace autotour::io::e57 {
namespace {

constexpr std::uint32_t kCrc32cPolyReflected = 0x82F63B78u;

// Slicing-by-8 (Kounavis & Berry, "A Systematic Approach to Building High Performance
// Software-based CRC Generators", 2005): table k maps a byte to its CRC contribution k bytes
// further on, so that eight input bytes are folded per step with eight independent lookups.
struct Crc32cTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  Crc32cTables() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kCrc32cPolyReflected : c >> 1;
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i) {
      for (int k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFF];
    }
  }
};

const Crc32cTables& Tables() {
  static const Crc32cTables tables;
  return tables;
}

// The hardware path runs three CRCs at once over three lanes of kLane bytes (the CRC32
// instruction has a latency of 3 cycles and a throughput of 1), then joins them. The CRC register
// is linear over GF(2): the state after data D from state s is Z(s) ^ crc(D from 0), where Z feeds
// len(D) zero bytes. So crc(A B C) = Z(Z(a) ^ b) ^ c with a = crc(A from s), b and c from 0. Z for
// kLane bytes is linear in s, hence four 256-entry tables, one per byte of s (as slicing-by-N).
constexpr std::size_t kLane = 336;  // 3 lanes = 1008 bytes, a page's payload is 1020
struct ZeroShiftTables {
  std::array<std::array<std::uint32_t, 256>, 4> t{};
  ZeroShiftTables() {
    const auto& t0 = Tables().t[0];
    for (int k = 0; k < 4; ++k) {
      for (std::uint32_t v = 0; v < 256; ++v) {
        std::uint32_t c = v << (8 * k);
        for (std::size_t i = 0; i < kLane; ++i) c = (c >> 8) ^ t0[c & 0xFF];  // one zero byte
        t[k][v] = c;
      }
    }
  }
  std::uint32_t Shift(std::uint32_t c) const {
    return t[0][c & 0xFF] ^ t[1][(c >> 8) & 0xFF] ^ t[2][(c >> 16) & 0xFF] ^ t[3][c >> 24];
  }
};

[[maybe_unused]] const ZeroShiftTables& ZeroShift() {
  static const ZeroShiftTables tables;
  return tables;
}

}  // namespace

std::uint32_t Crc32cTable(const std::uint8_t* data, std::size_t n) {
  const auto& t = Tables().t;
  std::uint32_t crc = 0xFFFFFFFFu;
  while (n >= 8) {
    const std::uint32_t lo = LoadLE<std::uint32_t>(data) ^ crc;
    const std::uint32_t hi = LoadLE<std::uint32_t>(data + 4);
    crc = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFF] ^ t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
    data += 8;
    n -= 8;
  }
  while (n-- > 0) crc = (crc >> 8) ^ t[0][(crc ^ *data++) & 0xFF];
  return crc ^ 0xFFFFFFFFu;
}

#if defined(__x86_64__)
bool HasHardwareCrc32c() {
  static const bool has = __builtin_cpu_supports("sse4.2");
  return has;
}

// The SSE4.2 CRC32 instruction computes exactly CRC-32C (Intel SDM, "CRC32"), 8 bytes at a time.
__attribute__((target("sse4.2"))) std::uint32_t Crc32cHardware(const std::uint8_t* data,
                                                               std::size_t n) {
  std::uint64_t crc = 0xFFFFFFFFu;
  if (n >= 3 * kLane) {
    const ZeroShiftTables& z = ZeroShift();
    while (n >= 3 * kLane) {
      std::uint64_t a = crc, b = 0, c = 0;
      for (std::size_t i = 0; i < kLane; i += 8) {
        a = _mm_crc32_u64(a, LoadLE<std::uint64_t>(data + i));
        b = _mm_crc32_u64(b, LoadLE<std::uint64_t>(data + kLane + i));
        c = _mm_crc32_u64(c, LoadLE<std::uint64_t>(data + 2 * kLane + i));
      }
      const std::uint32_t ab =
          z.Shift(static_cast<std::uint32_t>(a)) ^ static_cast<std::uint32_t>(b);
      crc = z.Shift(ab) ^ static_cast<std::uint32_t>(c);
      data += 3 * kLane;
      n -= 3 * kLane;
    }
  }
  while (n >= 8) {
    crc = _mm_crc32_u64(crc, LoadLE<std::uint64_t>(data));
    data += 8;
    n -= 8;
  }
  std::uint32_t c = static_cast<std::uint32_t>(crc);
  while (n-- > 0) c = _mm_crc32_u8(c, *data++);
  return c ^ 0xFFFFFFFFu;
}
#else
bool HasHardwareCrc32c() { return false; }
std::uint32_t Crc32cHardware(const std::uint8_t* data, std::size_t n) {
  return Crc32cTable(data, n);
}
#endif

std::uint32_t Crc32c(const std::uint8_t* data, std::size_t n) {
  return HasHardwareCrc32c() ? Crc32cHardware(data, n) : Crc32cTable(data, n);
}

PagedFile::PagedFile(const InputBytes& file) : file_(file) {
  const std::string& path = file.path();
  const std::uint8_t* d = file.bytes().data();
  if (file.size() < 8 || std::memcmp(d, "ASTM-E57", 8) != 0) {
    throw InputError("not an E57 file (no ASTM-E57 signature)", path);
  }
  if (file.size() < kPageSize) {
    throw InputError(fmt::format("truncated E57 file: {} bytes, less than its first {}-byte page",
                                 file.size(), kPageSize),
                     path);
  }
  pages_ = file.size() / kPageSize;
  checked_.assign(pages_, 0);
  CheckPage(0);  // before any header field is trusted
  FileHeader& h = header_;
  h.version_major = LoadLE<std::uint32_t>(d + 8);
  h.version_minor = LoadLE<std::uint32_t>(d + 12);
  h.physical_length = LoadLE<std::uint64_t>(d + 16);
  h.xml_physical_offset = LoadLE<std::uint64_t>(d + 24);
  h.xml_logical_length = LoadLE<std::uint64_t>(d + 32);
  h.page_size = LoadLE<std::uint64_t>(d + 40);
  if (h.version_major != 1) {
    throw InputError(fmt::format("unsupported E57 version {}.{} (only 1.x exists)", h.version_major,
                                 h.version_minor),
                     path);
  }
  if (h.page_size != kPageSize) {
    throw InputError(fmt::format("malformed E57 header: page size {}, the standard fixes {}",
                                 h.page_size, kPageSize),
                     path);
  }
  if (h.physical_length != file.size()) {
    throw InputError(fmt::format("{} E57 file: its header says {} bytes, the file has {}",
                                 h.physical_length > file.size() ? "truncated" : "malformed",
                                 h.physical_length, file.size()),
                     path);
  }
  if (file.size() % kPageSize != 0) {
    throw InputError(fmt::format("malformed E57 file: {} bytes is not a whole number of {}-byte "
                                 "pages",
                                 file.size(), kPageSize),
                     path);
  }
  const std::uint64_t xml_at = LogicalFromPhysical(h.xml_physical_offset, "the XML section");
  if (h.xml_logical_length == 0 || h.xml_logical_length > logical_size() - xml_at) {
    throw InputError(fmt::format("malformed E57 header: an XML section of {} bytes at byte {} "
                                 "does not fit in the file",
                                 h.xml_logical_length, h.xml_physical_offset),
                     path);
  }
}

std::uint64_t PagedFile::LogicalFromPhysical(std::uint64_t physical,
                                             const std::string& what) const {
  if (physical >= file_.size() || physical % kPageSize >= kPagePayload) {
    throw InputError(fmt::format("malformed E57 file: {} starts at byte {}, {}", what, physical,
                                 physical >= file_.size() ? "beyond the end of the file"
                                                          : "inside a page checksum"),
                     file_.path());
  }
  return physical / kPageSize * kPagePayload + physical % kPageSize;
}

void PagedFile::CheckPage(std::uint64_t page) const {
  if (checked_[page]) return;
  const std::uint8_t* p = file_.bytes().data() + page * kPageSize;
  const std::uint32_t stored = LoadBE<std::uint32_t>(p + kPagePayload);
  const std::uint32_t computed = Crc32c(p, kPagePayload);
  if (stored != computed) {
    throw InputError(
        fmt::format("corrupt E57 file: page {} (bytes {}-{}) fails its CRC-32C "
                    "checksum (stored {:08x}, computed {:08x})",
                    page, page * kPageSize, page * kPageSize + kPageSize - 1, stored, computed),
        file_.path());
  }
  checked_[page] = 1;
}

void PagedFile::Read(std::uint64_t at, std::size_t n, std::uint8_t* dst,
                     const std::string& what) const {
  if (at > logical_size() || n > logical_size() - at) {
    throw InputError(fmt::format("truncated E57 file: {} ({} bytes at logical byte {}) runs past "
                                 "the last page",
                                 what, n, at),
                     file_.path());
  }
  const std::uint8_t* d = file_.bytes().data();
  while (n > 0) {
    const std::uint64_t page = at / kPagePayload, in_page = at % kPagePayload;
    CheckPage(page);
    const std::size_t run = std::min<std::size_t>(n, kPagePayload - in_page);
    std::memcpy(dst, d + page * kPageSize + in_page, run);
    dst += run;
    at += run;
    n -= run;
  }
}

}  // namespace autotour::io::e57
