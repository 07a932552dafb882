#!/usr/bin/env bash
# Builds the whole test suite with AddressSanitizer + UndefinedBehaviorSanitizer in build-san/
# (clang, see scripts/configure_sanitize.sh) and runs it with ctest; then runs every fuzz target of
# the same tree for AUTOTOUR_FUZZ_SECONDS (default 15) seconds each (scripts/fuzz.sh). Any report
# fails the run: -fno-sanitize-recover makes UBSan abort, ASan always does, LeakSanitizer runs at
# exit. Tests labelled `no_asan` (the real-scan tours, see docs/reliability.md) are skipped.
# Extra arguments go to ctest, e.g. scripts/sanitize.sh -R PlyReader (the fuzzers then do not run).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/configure_sanitize.sh
ninja -C build-san
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-san --output-on-failure -j2 --timeout 900 -LE no_asan "$@"
if [[ $# -eq 0 ]]; then
  scripts/fuzz.sh "${AUTOTOUR_FUZZ_SECONDS:-15}"
fi
