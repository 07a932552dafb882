#pragma once

// Memory helpers for large point arrays.

#include <cstddef>

namespace autotour {

// Asks the kernel to back [data, data + bytes) with transparent huge pages, before the memory is
// first touched. Freshly allocated memory is faulted in 4 KiB pages, and on this kind of VM the
// faults, not the decoding, dominate reading a scan (measured: ~70 % of the read of the 2.6 M
// point autzen LAS); 2 MiB pages make 512 times fewer faults. Only a hint: without THP nothing
// changes.
void AdviseHugePages(void* data, std::size_t bytes);

}  // namespace autotour
