// libFuzzer target: the E57 reader on arbitrary bytes (see reader_fuzz.h for what counts as a
// finding). Seeds: fuzz/seeds/e57/ (tiny files of the test writer, io/e57/e57_writer.h) and the
// small files of ../shared/data/peer_e57/ (scripts/fuzz.sh).
//
// Every 1024-byte page of an E57 file ends with the CRC-32C of its payload, so almost every
// mutation would stop at the first checksum. Unless bit 1 of the input's last byte is set, the
// target therefore rewrites each whole page's checksum (and the header's file length) before
// reading, so that the mutations reach the XML section and the CompressedVector packets; with the
// bit set the bytes are read as they are (the checksum and length checks themselves). Bits 2-3
// of the last byte pick the scan: 0 every scan (posed into one cloud), 1-3 --scan 0-2. The bits
// are read before the checksums are rewritten (the last byte is part of the last checksum).

#include <vector>

#include "autotour/io/e57/e57_pages.h"
#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace e57 = autotour::io::e57;
  autotour::io::ReadOptions options = autotour::fuzz::OptionsFor(data, size);
  const std::uint8_t last = size > 0 ? data[size - 1] : 0;
  options.e57_scan = ((last >> 2) & 3) - 1;
  std::vector<std::uint8_t> bytes(data, data + size);
  if ((last & 2) == 0) {
    for (std::size_t at = 0; at + e57::kPageSize <= bytes.size(); at += e57::kPageSize) {
      if (at == 0 && bytes.size() >= e57::kFileHeaderSize) {
        const std::uint64_t length = bytes.size();  // the header's physicalLength, little-endian
        for (int k = 0; k < 8; ++k) bytes[16 + k] = static_cast<std::uint8_t>(length >> (8 * k));
      }
      std::uint8_t* page = bytes.data() + at;
      const std::uint32_t crc = e57::Crc32c(page, e57::kPagePayload);
      for (int k = 0; k < 4; ++k) {
        page[e57::kPagePayload + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
      }
    }
  }
  return autotour::fuzz::RunReader(autotour::io::ReadE57, "fuzz.e57",
                                   /*nan_is_missing_return=*/false, bytes.data(), bytes.size(),
                                   options);
}
