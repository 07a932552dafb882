#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ in build-san/ (clang, -fsanitize=fuzzer,address,undefined;
# the tree scripts/sanitize.sh also runs the test suite from) and runs each for a bounded time, one at a time. Fails on the first finding: a crash, a sanitizer
# report, a leak, an input slower than 10 s, or an allocation above 64 MB (inputs are at most a few
# KB, so a bigger allocation means a header count was trusted over the file size).
#
# Usage: scripts/fuzz.sh [seconds-per-target] [target...]     (default 25 s, every target)
#   e.g. scripts/fuzz.sh 600 las     FUZZ_RUNS=10000000 scripts/fuzz.sh 0 ply   (by executions)
# Corpora grow in build-san/corpus/<target>/ (kept between runs), seeded from fuzz/seeds/ and,
# when present, the PDAL test files in ../shared/data/peer_pdal/ and the small E57 files of
# ../shared/data/peer_e57/ (read in place, never copied into the repository). A finding is saved
# to build-san/artifacts/<target>/; reproduce it with build-san/fuzz/<target> <file>, then add it
# as a regression test to the reader's *_test.cc.
# FUZZ_FAST=1: the targets without AddressSanitizer (UndefinedBehaviorSanitizer only, -O2) in
# build-fuzz/, several times the executions per second, for long runs (e.g. 10^6 executions of a
# reader whose inputs decode thousands of points); crashes, UB, hangs and the RSS limit are still
# findings, the 64 MB allocation limit is not (it needs ASan's allocator). Then the ASan runs
# (the default, and CI's scripts/sanitize.sh) replay the grown corpus.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-25}"
shift || true
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  targets=(ply pcd las laz layered_chunk copc e57 text read_scan config)
fi
peer="${AUTOTOUR_SHARED_DATA:-$PWD/../shared/data}/peer_pdal"
peer_e57="${AUTOTOUR_SHARED_DATA:-$PWD/../shared/data}/peer_e57"
# The small files of peer_e57 (the big ones would only be cut to max_len): links in build-san/,
# so that they are read in place.
small_e57="build-san/seeds/e57-peer"
mkdir -p "$small_e57"
if [[ -d "$peer_e57" ]]; then
  find "$peer_e57" -maxdepth 1 -name '*.e57' -size -13k -exec ln -sf {} "$small_e57/" \;
fi

dir=build-san
if [[ "${FUZZ_FAST:-0}" == "1" ]]; then
  dir=build-fuzz
  [[ -f $dir/build.ninja ]] || cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" -DAUTOTOUR_FUZZ=ON \
    -DAUTOTOUR_SANITIZERS=undefined -DAUTOTOUR_BUILD_BENCH=OFF -DAUTOTOUR_BUILD_TESTS=OFF -DAUTOTOUR_PYTHON=OFF -DAUTOTOUR_WERROR=ON >/dev/null
else
  [[ -f $dir/build.ninja ]] || scripts/configure_sanitize.sh
fi
ninja -C "$dir" "${targets[@]/%/_fuzz}"

for t in "${targets[@]}"; do
  dirs=()
  case "$t" in
    ply | pcd | las | text | copc) dirs=(fuzz/seeds/"$t" "$peer/$t") ;;
    laz) dirs=("$peer/laz") ;;
    e57) dirs=(fuzz/seeds/e57 "$small_e57") ;;
    read_scan)
      for d in ply pcd las text; do dirs+=(fuzz/seeds/"$d" "$peer/$d"); done
      dirs+=(fuzz/seeds/e57)
      ;;
    config) dirs=(fuzz/seeds/config) ;;
    layered_chunk) dirs=(fuzz/seeds/layered_chunk) ;;
    *) echo "fuzz.sh: unknown target '$t'" >&2; exit 2 ;;
  esac
  seeds=()
  for d in "${dirs[@]}"; do if [[ -d "$d" ]]; then seeds+=("$d"); fi; done
  # LAS headers and VLRs need room; text-like formats find their bugs in short inputs.
  # LAZ: room for the small PDAL files whole (simple.laz is 18 KB), so mutations reach the chunks;
  # COPC: likewise for the peer 1.2-with-color.copc.laz (33,684 bytes).
  # E57 files are whole 1024-byte pages: a header page, the binary sections, the XML section.
  case "$t" in
    laz) max_len="${FUZZ_MAX_LEN:-32768}" ;;
    copc) max_len=40000 ;;
    e57) max_len=12288 ;;
    las | pcd | read_scan | layered_chunk) max_len=8192 ;;
    *) max_len=4096 ;;
  esac
  corpus="build-san/corpus/$t"  # one corpus for both builds
  artifacts="$dir/artifacts/$t/"
  mkdir -p "$corpus" "$artifacts"
  limit=(-max_total_time="$seconds")
  if [[ -n "${FUZZ_RUNS:-}" ]]; then limit=(-runs="$FUZZ_RUNS"); fi
  echo "fuzz.sh: $t for ${FUZZ_RUNS:+$FUZZ_RUNS runs}${FUZZ_RUNS:-$seconds s} (max_len $max_len)" >&2
  nice -n 10 "$dir/fuzz/${t}_fuzz" "${limit[@]}" -max_len="$max_len" -timeout=10 \
    -rss_limit_mb=1024 -malloc_limit_mb=64 -print_final_stats=1 \
    -artifact_prefix="$artifacts" "$corpus" "${seeds[@]}" 2>"$dir/$t.log" || {
    tail -n 60 "$dir/$t.log" >&2
    echo "fuzz.sh: $t found a problem; the input is in $artifacts" >&2
    exit 1
  }
  grep -E '^stat::number_of_executed_units|^#[0-9]+.*DONE' "$dir/$t.log" | tail -n 2 >&2
done
