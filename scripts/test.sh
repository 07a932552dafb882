#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors and runs every test (ctest). The shared
# real scans in ../shared/data are used when present; tests that need them are skipped loudly
# otherwise.
# Then the same suite under AddressSanitizer + UndefinedBehaviorSanitizer and every fuzz target for
# AUTOTOUR_FUZZ_SECONDS (default 10) seconds each (scripts/sanitize.sh, build-san/, clang).
# AUTOTOUR_SANITIZE=0 skips that second part (for a quick local run; CI always runs it).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DAUTOTOUR_WERROR=ON
(cd build && ctest --output-on-failure -j2 --timeout 600)
if [[ "${AUTOTOUR_SANITIZE:-1}" != "0" ]]; then
  AUTOTOUR_FUZZ_SECONDS="${AUTOTOUR_FUZZ_SECONDS:-10}" scripts/sanitize.sh
fi
