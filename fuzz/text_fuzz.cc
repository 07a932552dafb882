// libFuzzer target: the text reader (XYZ, PTS, CSV) on arbitrary bytes (see reader_fuzz.h for
// what counts as a finding). Bits 1-2 of the last byte pick the extension the reader sees. Seeds:
// fuzz/seeds/text/ and ../shared/data/peer_pdal/text/ (scripts/fuzz.sh).

#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kNames[4] = {"fuzz.xyz", "fuzz.pts", "fuzz.csv", "fuzz.txt"};
  const char* name = kNames[size > 0 ? (data[size - 1] >> 1) & 3 : 0];
  return autotour::fuzz::RunReader(autotour::io::ReadText, name,
                                   /*nan_is_missing_return=*/false, data, size,
                                   autotour::fuzz::OptionsFor(data, size));
}
