// libFuzzer target: the LAS reader on LAZ (LASzip-compressed) bytes: the LASzip VLR, the chunk
// table and the arithmetic-coded chunks (see reader_fuzz.h for what counts as a finding).
// Seeds: ../shared/data/peer_pdal/laz/ (scripts/fuzz.sh), whole for the small files, cut at
// max_len for the big ones. Inputs shorter than a LAS header are mostly rejected at once, so
// the mutations work on real LAZ structure.

#include "fuzz/reader_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  autotour::fuzz::Quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return autotour::fuzz::RunReader(autotour::io::ReadLas, "fuzz.laz",
                                   /*nan_is_missing_return=*/false, data, size,
                                   autotour::fuzz::OptionsFor(data, size));
}
