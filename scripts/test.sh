#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors and runs every test (ctest). The shared
# real scans in ../shared/data are used when present; tests that need them are skipped loudly
# otherwise.
# AUTOTOUR_SANITIZE=1 also runs the suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (scripts/sanitize.sh, build-asan/) and every fuzz target for AUTOTOUR_FUZZ_SECONDS (default 20)
# each (scripts/fuzz.sh, build-fuzz/). Off by default until their cold build time on 2 cores fits
# the CI budget (docs/reliability.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DAUTOTOUR_WERROR=ON
(cd build && ctest --output-on-failure -j2 --timeout 600)
if [[ "${AUTOTOUR_SANITIZE:-0}" == "1" ]]; then
  scripts/sanitize.sh
  scripts/fuzz.sh "${AUTOTOUR_FUZZ_SECONDS:-20}"
fi
