// libFuzzer target: the PCD reader on arbitrary bytes (see reader_fuzz.h for what counts as a
// finding). Seeds: fuzz/seeds/pcd/ and ../shared/data/peer_pdal/pcd/ (scripts/fuzz.sh).

#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return autotour::fuzz::RunReader(autotour::io::ReadPcd, "fuzz.pcd",
                                   /*nan_is_missing_return=*/true, data, size,
                                   autotour::fuzz::OptionsFor(data, size));
}
