#include "autotour/io/readers.h"

namespace autotour::io {

// TODO(helper): implement; see readers.h for the contract.
void ReadText(const MappedFile& file, CloudBuilder* builder, std::vector<float>* intensity) {
  throw InputError("text reader not implemented yet", file.path());
}

}  // namespace autotour::io
