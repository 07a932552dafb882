#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ in build-fuzz/ (clang, -fsanitize=fuzzer,address,undefined)
# and runs each for a bounded time, one at a time. Fails on the first finding: a crash, a sanitizer
# report, a leak, an input slower than 10 s, or an allocation above 64 MB (inputs are at most a few
# KB, so a bigger allocation means a header count was trusted over the file size).
#
# Usage: scripts/fuzz.sh [seconds-per-target] [target...]     (default 25 s, every target)
#   e.g. scripts/fuzz.sh 600 las     FUZZ_RUNS=10000000 scripts/fuzz.sh 0 ply   (by executions)
# Corpora grow in build-fuzz/corpus/<target>/ (kept between runs), seeded from fuzz/seeds/ and,
# when present, the PDAL test files in ../shared/data/peer_pdal/ (read in place, never copied into
# the repository). A finding is saved to build-fuzz/artifacts/<target>/; reproduce it with
# build-fuzz/fuzz/<target> <file>, then add it as a regression test to the reader's *_test.cc.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-25}"
shift || true
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then targets=(ply pcd las text read_scan config); fi
peer="${AUTOTOUR_SHARED_DATA:-$PWD/../shared/data}/peer_pdal"

scripts/install_deps.sh
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DAUTOTOUR_FUZZ=ON -DAUTOTOUR_NATIVE=OFF -DAUTOTOUR_BUILD_TESTS=OFF -DAUTOTOUR_BUILD_BENCH=OFF \
  >/dev/null
ninja -C build-fuzz "${targets[@]/%/_fuzz}"

for t in "${targets[@]}"; do
  seeds=()
  case "$t" in
    ply | pcd | las | text) seeds=(fuzz/seeds/"$t"); [[ -d "$peer/$t" ]] && seeds+=("$peer/$t") ;;
    read_scan) for d in ply pcd las text; do
                 seeds+=(fuzz/seeds/"$d"); [[ -d "$peer/$d" ]] && seeds+=("$peer/$d")
               done ;;
    config) seeds=(fuzz/seeds/config) ;;
    *) echo "fuzz.sh: unknown target '$t'" >&2; exit 2 ;;
  esac
  # LAS headers and VLRs need room; text-like formats find their bugs in short inputs.
  case "$t" in las | pcd | read_scan) max_len=8192 ;; *) max_len=4096 ;; esac
  corpus="build-fuzz/corpus/$t"
  artifacts="build-fuzz/artifacts/$t/"
  mkdir -p "$corpus" "$artifacts"
  limit=(-max_total_time="$seconds")
  if [[ -n "${FUZZ_RUNS:-}" ]]; then limit=(-runs="$FUZZ_RUNS"); fi
  echo "fuzz.sh: $t for ${FUZZ_RUNS:+$FUZZ_RUNS runs}${FUZZ_RUNS:-$seconds s} (max_len $max_len)" >&2
  nice -n 10 "build-fuzz/fuzz/${t}_fuzz" "${limit[@]}" -max_len="$max_len" -timeout=10 \
    -rss_limit_mb=1024 -malloc_limit_mb=64 -print_final_stats=1 \
    -artifact_prefix="$artifacts" "$corpus" "${seeds[@]}" 2>"build-fuzz/$t.log" || {
    tail -n 60 "build-fuzz/$t.log" >&2
    echo "fuzz.sh: $t found a problem; the input is in $artifacts" >&2
    exit 1
  }
  grep -E '^stat::number_of_executed_units|^#[0-9]+.*DONE' "build-fuzz/$t.log" | tail -n 2 >&2
done
