// libFuzzer target: the PLY reader on arbitrary bytes (see reader_fuzz.h for what counts as a
// finding). Seeds: fuzz/seeds/ply/ and ../shared/data/peer_pdal/ply/ (scripts/fuzz.sh).

#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return autotour::fuzz::RunReader(autotour::io::ReadPly, "fuzz.ply",
                                   /*nan_is_missing_return=*/false, data, size,
                                   autotour::fuzz::OptionsFor(data, size));
}
