#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors and runs every test (ctest).
# The shared real scans in ../shared/data are used when present; tests that need them are
# skipped loudly otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DAUTOTOUR_WERROR=ON
cd build
ctest --output-on-failure -j2 --timeout 600
