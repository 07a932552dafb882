#pragma once

// The physical layer of an E57 file (ASTM E2807-11, section 7: "Binary file structure"): a
// 48-byte file header, then the whole file cut into pages of 1024 bytes, each holding 1020 bytes
// of payload followed by the CRC-32C (Castagnoli) checksum of those 1020 bytes, stored big-endian.
// Everything above this layer (the XML section, the CompressedVector binary sections) lives in
// the "logical" byte stream, the concatenation of the pages' payloads; the file's offsets are
// physical (bytes from the start of the file), so they are converted here.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "autotour/io/readers.h"

namespace autotour::io::e57 {

inline constexpr std::size_t kPageSize = 1024;  // physical bytes per page (the standard fixes it)
inline constexpr std::size_t kPagePayload = 1020;  // logical bytes per page, before the checksum
inline constexpr std::size_t kFileHeaderSize = 48;

// CRC-32C (polynomial 0x1EDC6F41, reflected 0x82F63B78, initial value and final xor 0xFFFFFFFF):
// the checksum of E2807 section 7.3. Crc32c picks the SSE4.2 instruction when the CPU has it.
std::uint32_t Crc32c(const std::uint8_t* data, std::size_t n);
// The portable version (slicing-by-8 tables), and the SSE4.2 one (x86-64 only; call it only where
// HasHardwareCrc32c()); exposed so that tests can check they agree.
std::uint32_t Crc32cTable(const std::uint8_t* data, std::size_t n);
bool HasHardwareCrc32c();
std::uint32_t Crc32cHardware(const std::uint8_t* data, std::size_t n);

// The file header (E2807 table 7), already checked against the file.
struct FileHeader {
  std::uint32_t version_major = 0;
  std::uint32_t version_minor = 0;
  std::uint64_t physical_length = 0;  // bytes of the file
  std::uint64_t xml_physical_offset = 0;
  std::uint64_t xml_logical_length = 0;
  std::uint64_t page_size = 0;
};

// A mapped E57 file read through its pages: every page is checked against its checksum the first
// time any of its bytes is read (a wrong one is an InputError naming the page). Not thread-safe.
class PagedFile {
 public:
  // Checks the signature, page 0's checksum and the header. Throws InputError.
  explicit PagedFile(const InputBytes& file);

  const FileHeader& header() const { return header_; }
  const std::string& path() const { return file_.path(); }
  // Bytes of payload in the file's pages (pages * 1020).
  std::uint64_t logical_size() const { return pages_ * kPagePayload; }
  // The logical offset of a physical one; `what` names the offset in the error when it points
  // into a checksum or beyond the file.
  std::uint64_t LogicalFromPhysical(std::uint64_t physical, const std::string& what) const;
  // Copies n logical bytes starting at logical offset `at` into dst, one page run at a time;
  // throws when they run past the last page (`what` names them) or a page fails its checksum.
  void Read(std::uint64_t at, std::size_t n, std::uint8_t* dst, const std::string& what) const;

 private:
  void CheckPage(std::uint64_t page) const;

  const InputBytes& file_;
  std::uint64_t pages_ = 0;
  FileHeader header_;
  mutable std::vector<std::uint8_t> checked_;  // 1 once page i passed its checksum
};

}  // namespace autotour::io::e57
