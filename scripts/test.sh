#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors and runs every test (ctest); then the
# same tests under AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize.sh, build-asan/)
# and every fuzz target for a bounded time (scripts/fuzz.sh, build-fuzz/; AUTOTOUR_FUZZ_SECONDS
# per target, default 20). The shared real scans in ../shared/data are used when present; tests
# that need them are skipped loudly otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DAUTOTOUR_WERROR=ON
(cd build && ctest --output-on-failure -j2 --timeout 600)
scripts/sanitize.sh
scripts/fuzz.sh "${AUTOTOUR_FUZZ_SECONDS:-20}"
