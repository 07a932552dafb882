#!/usr/bin/env bash
# Configures and builds autotour in build/ (Release, ccache when present). Extra arguments go to
# cmake's configure step, e.g. scripts/build.sh -DAUTOTOUR_WERROR=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
ninja -C build
