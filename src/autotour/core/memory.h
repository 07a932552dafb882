#pragma once

// Memory helpers for large point arrays.

#include <cstddef>
#include <cstdint>
#include <string>

namespace autotour {

// Asks the kernel to back [data, data + bytes) with transparent huge pages, before the memory is
// first touched. Freshly allocated memory is faulted in 4 KiB pages, and on this kind of VM the
// faults, not the decoding, dominate reading a scan (measured: ~70 % of the read of the 2.6 M
// point autzen LAS); 2 MiB pages make 512 times fewer faults. Only a hint: without THP nothing
// changes.
void AdviseHugePages(void* data, std::size_t bytes);

// Bytes of private memory (heap, anonymous mappings) this process can still allocate without
// being refused or killed: the smallest of
//  * MemAvailable + SwapFree (/proc/meminfo): beyond it the kernel's out-of-memory killer ends the
//    process (memory is overcommitted: a too-large allocation succeeds, the kill comes when its
//    pages are touched),
//  * the address-space limit (RLIMIT_AS, `ulimit -v`) minus the address space in use (VmSize), and
//  * the data limit (RLIMIT_DATA, `ulimit -d`: private writable mappings and the heap) minus the
//    private writable memory in use (VmData).
// UINT64_MAX when none is known.
std::uint64_t AllocatableBytes();

// Bytes of address space left under RLIMIT_AS (the only limit that file-backed shared mappings,
// core/file_arena.h, count against), UINT64_MAX without a limit.
std::uint64_t AddressSpaceLeft();

// Throws InputError("<what> needs N MiB of memory, only M MiB are available (...)", where) when
// `bytes` of private memory exceed AllocatableBytes(), or when they and `mapped_bytes` of
// file-backed shared mappings exceed AddressSpaceLeft(): a clear error before an allocation that
// would fail or bring the out-of-memory killer.
void CheckMemory(std::uint64_t bytes, const std::string& what, const std::string& where,
                 std::uint64_t mapped_bytes = 0);

}  // namespace autotour
