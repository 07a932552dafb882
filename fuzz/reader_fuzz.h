#pragma once

// What every reader fuzz target does with one input: run one reader on the bytes, as ReadScan
// would (builder, reader, FinishScan), and accept only two outcomes: a scan whose every point is
// finite and whose counts agree, or an InputError. Anything else (a crash, a sanitizer report, a
// leak, another exception, a broken invariant) is a finding.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "autotour/core/logging.h"
#include "autotour/io/cloud_builder.h"
#include "autotour/io/readers.h"

namespace autotour::fuzz {

using Reader = void (*)(const io::InputBytes&, io::CloudBuilder*, io::IntensityVector*);

inline void Require(bool ok) {
  if (!ok) std::abort();  // libFuzzer reports the abort with the input that caused it
}

// Checks what a successful read must satisfy whatever the input.
inline void CheckScan(const io::Scan& scan) {
  Require(!scan.cloud.empty());
  Require(scan.info.points == scan.cloud.size());
  Require(scan.cloud.origin.allFinite());
  for (const Point& p : scan.cloud.points) {
    Require(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  }
}

inline int RunReader(Reader reader, const char* name, bool nan_is_missing_return,
                     const std::uint8_t* data, std::size_t size, const io::ReadOptions& options) {
  io::Scan scan;
  scan.info.path = name;
  const io::InputBytes input(std::span<const std::uint8_t>(data, size), name);
  io::CloudBuilder builder(&scan, options, nan_is_missing_return);
  io::IntensityVector intensity;
  try {
    reader(input, &builder, &intensity);
    io::FinishScan(&builder, intensity);
  } catch (const InputError& e) {
    Require(!e.message().empty());
    return 0;
  }
  CheckScan(scan);
  return 0;
}

// Both option sets are exercised: the low bit of the input's last byte turns on drop_invalid and
// strict (the byte stays part of the input, so seeds need no prefix; text ending in '\n' reads
// with the defaults).
inline io::ReadOptions OptionsFor(const std::uint8_t* data, std::size_t size) {
  io::ReadOptions options;
  if (size > 0 && (data[size - 1] & 1) != 0) {
    options.drop_invalid = true;
    options.strict = true;
  }
  return options;
}

inline void Quiet() { SetLogLevel(LogLevel::kQuiet); }

}  // namespace autotour::fuzz
