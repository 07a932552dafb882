#!/usr/bin/env bash
# Compiles, with warnings as errors, the optional-dependency code paths that build/ leaves out, so
# that neither way of any optional dependency can break unseen (docs/reliability.md, "Build
# configurations"). build/ (scripts/build.sh) has the benchmark peers off and OpenCV on, as a
# newcomer's machine after scripts/install_deps.sh; build-variants/ has the opposite: the peers
# looked for (Open3D, nanoflann: compiled in where installed, a warning where not) and OpenCV off
# (flow_crosscheck_tests then skips loudly, which is checked here). Only the targets those switches
# change are built; the libraries they link come from ccache (same flags as build/).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
# shellcheck disable=SC2086
mkdir -p build-variants
cmake -S . -B build-variants -G Ninja -DCMAKE_BUILD_TYPE=Release -DAUTOTOUR_WERROR=ON \
  -DAUTOTOUR_BENCH_PEERS=ON -DAUTOTOUR_WITH_OPENCV=OFF ${AUTOTOUR_CMAKE_ARGS:-} \
  >build-variants/configure.log 2>&1 || { cat build-variants/configure.log >&2; exit 1; }
grep -A2 "CMake Warning" build-variants/configure.log >&2 || true
ninja -C build-variants load_bench radius_bench flow_crosscheck_tests
# Without OpenCV the cross-check must say it skipped, not pass silently.
out=$(build-variants/src/autotour/control/flow_crosscheck_tests 2>&1) || { echo "$out" >&2; exit 1; }
if ! grep -q "SKIPPED LOUDLY" <<<"$out"; then
  echo "autotour: flow_crosscheck_tests without OpenCV did not skip loudly" >&2
  echo "$out" >&2
  exit 1
fi
echo "autotour: build variants (benchmark peers on, OpenCV off) compiled; the flow check skips loudly"
