#!/usr/bin/env bash
# The test command (what CI runs). Installs what is missing, checks the formatting of the C++ files
# (scripts/check_format.sh, the committed .clang-format), builds build/ with warnings as errors
# in the configuration a newcomer gets (scripts/build.sh: optional benchmark peers off, even where
# installed) and runs every test (ctest). The shared real scans in ../shared/data are used when
# present; tests that need them are skipped loudly otherwise.
# Then scripts/build_variants.sh compiles the optional code paths the other way (peers on where
# installed, OpenCV off), and the same suite runs under AddressSanitizer + UndefinedBehaviorSanitizer
# with every fuzz target for AUTOTOUR_FUZZ_SECONDS (default 10) seconds each (scripts/sanitize.sh,
# build-san/, clang). AUTOTOUR_SANITIZE=0 skips the sanitizers (a quick local run; CI runs them).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh --tests
scripts/check_format.sh
scripts/build.sh
(cd build && ctest --output-on-failure -j2 --timeout 600)
scripts/build_variants.sh
if [[ "${AUTOTOUR_SANITIZE:-1}" != "0" ]]; then
  AUTOTOUR_FUZZ_SECONDS="${AUTOTOUR_FUZZ_SECONDS:-10}" scripts/sanitize.sh
fi
