#!/usr/bin/env bash
# Builds the whole test suite with AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/
# (g++, the same -march=native code paths as build/) and runs it with ctest. Any report fails the
# run: -fno-sanitize-recover makes UBSan abort, ASan always does, LeakSanitizer runs at exit.
# Tests labelled `no_asan` (the few slowest real-scan tests, see docs/reliability.md) are skipped.
# Extra arguments go to ctest, e.g. scripts/sanitize.sh -R PlyReader
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
# GCC leaves float-cast-overflow out of -fsanitize=undefined; readers cast file values to integers.
flags="-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer -g1"
# -O1, not the Release -O3: with ASan, -O3 spent over 10 min on one Eigen-heavy test file.
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
  -DAUTOTOUR_WERROR=ON -DAUTOTOUR_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
ninja -C build-asan
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-asan --output-on-failure -j2 --timeout 900 -LE no_asan "$@"
