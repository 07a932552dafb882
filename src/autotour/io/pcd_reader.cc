#include "autotour/io/readers.h"

namespace autotour::io {

// TODO(helper): implement; see readers.h for the contract.
void ReadPcd(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity) {
  throw InputError("pcd reader not implemented yet", file.path());
}

}  // namespace autotour::io
