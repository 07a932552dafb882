#!/usr/bin/env bash
# Configures build-san/: clang, AddressSanitizer + UndefinedBehaviorSanitizer on every target, the
# tests and the libFuzzer targets in one tree (so CI compiles the project under ASan only once).
# -O1, not the Release -O3: the sanitizers' instrumentation makes -O3 very slow to compile on the
# Eigen-heavy files, and -O1 keeps reports readable. Used by scripts/sanitize.sh and scripts/fuzz.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
cmake -S . -B build-san -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DAUTOTOUR_FUZZ=ON -DAUTOTOUR_BUILD_BENCH=OFF \
  -DAUTOTOUR_WERROR=ON "$@" >/dev/null
