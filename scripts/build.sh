#!/usr/bin/env bash
# Configures and builds autotour in build/: Release, warnings as errors, ccache when present, and
# the configuration a newcomer gets, whatever else this machine has: the benchmarks' optional
# peers (Open3D, nanoflann) are not looked for (scripts/build_variants.sh compiles those paths).
# The quick start and the test command share this one configuration, so running one after the
# other compiles nothing twice. Arguments are ninja targets (none: everything), e.g.
#   scripts/build.sh autotour        # the tool alone (what scripts/quickstart.sh needs)
# Extra configure options: AUTOTOUR_CMAKE_ARGS="-DAUTOTOUR_ARCH=x86-64-v2" scripts/build.sh (the
# default is x86-64-v3; -DAUTOTOUR_NATIVE=ON tunes for this machine's CPU instead).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
# shellcheck disable=SC2086
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DAUTOTOUR_WERROR=ON \
  -DAUTOTOUR_BENCH_PEERS=OFF -DAUTOTOUR_WITH_OPENCV=ON ${AUTOTOUR_CMAKE_ARGS:-} >/dev/null
ninja -C build "$@"
