// libFuzzer target: ReadScanFromBytes, i.e. format detection by magic and extension followed by
// whichever reader it picks. Bits 1-3 of the last byte pick the name (hence the extension) the
// input is read under. Seeds: every reader's seeds (scripts/fuzz.sh).

#include "autotour/io/read_scan.h"
#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kNames[8] = {"fuzz.ply", "fuzz.pcd", "fuzz.las", "fuzz.xyz",
                                        "fuzz.pts", "fuzz.csv", "fuzz.laz", "fuzz.bin"};
  const char* name = kNames[size > 0 ? (data[size - 1] >> 1) & 7 : 0];
  try {
    const autotour::io::Scan scan = autotour::io::ReadScanFromBytes(
        std::span<const std::uint8_t>(data, size), name, autotour::fuzz::OptionsFor(data, size));
    autotour::fuzz::CheckScan(scan);
  } catch (const autotour::InputError&) {
  }
  return 0;
}
