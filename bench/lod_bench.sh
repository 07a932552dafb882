#!/bin/sh
# The LOD figures of bench/RESULTS.md, side by side in one run (issue 6). Needs a Release build in
# build/ (ninja -C build lod_bench make_big_scan autotour) and ../shared/data. Writes the 1 M /
# 10 M / 100 M point scans into bench/data/ (git-ignored, ~1.7 GB) unless they exist, and the LOD
# caches into bench/data/cache/.
set -eu
cd "$(dirname "$0")/.."
B=build
K=../shared/data/indoor_kitchen_7scenes/redkitchen_fused_1cm.ply
UP=0.025,-0.881,-0.473
START=0.5,-0.4,2.4,0,0
D=bench/data
mkdir -p $D/cache

# Runs a command, sampling its /proc status every 0.1 s: wall time, peak RssAnon (anonymous
# memory: heap and private mappings) and peak RSS (VmHWM, which counts the page cache of mapped
# files too: the scan's mapping, the LOD cache and the points' file arena).
peak_anon() {
  t0=$(date +%s.%N)
  "$@" >"${PEAK_OUT:-/dev/null}" &
  pid=$!
  peak=0
  hwm=0
  while kill -0 $pid 2>/dev/null; do
    a=$(awk '/^RssAnon:/ {print $2}' /proc/$pid/status 2>/dev/null || true)
    h=$(awk '/^VmHWM:/ {print $2}' /proc/$pid/status 2>/dev/null || true)
    if [ -n "$a" ] && [ "$a" -gt "$peak" ]; then peak=$a; fi
    if [ -n "$h" ]; then hwm=$h; fi
    sleep 0.1
  done
  wait $pid || echo "exit status $?"
  echo "$(awk "BEGIN {printf \"%.1f\", $(date +%s.%N) - $t0}") s wall; peak RssAnon $((peak / 1024)) MiB; peak RSS $((hwm / 1024)) MiB"
}
[ -f $D/kitchen_1m.ply ]   || $B/bench/make_big_scan $K $D/kitchen_1m.ply --points 1000000
[ -f $D/kitchen_10m.ply ]  || $B/bench/make_big_scan $K $D/kitchen_10m.ply --points 10000000 --tiles 2,2 --densify 2
[ -f $D/kitchen_100m.ply ] || $B/bench/make_big_scan $K $D/kitchen_100m.ply --points 100000000 --tiles 4,4 --densify 4
# The 100 M scan's scene (16 tiles) at 1 M points: the step-cost ratio on one scene.
[ -f $D/kitchen16_1m.ply ] || $B/bench/make_big_scan $K $D/kitchen16_1m.ply --points 1000000 --tiles 4,4 --densify 1

echo "== LOD build (read, spacing, build into the cache, reload)"
for s in 1m 10m 100m; do $B/bench/lod_bench build $D/kitchen_$s.ply --cache $D/cache --threads 2; done
$B/bench/lod_bench build $D/kitchen_100m.ply --cache $D/cache --threads 2 --heap

echo "== memory of a first start (autotour info: read, spacing, LOD build); OLD=path/to/an/older/autotour adds it"
for bin in ${OLD:-} $B/autotour; do
  rm -f $D/cache/kitchen_100m.ply-*.atlod
  echo "$bin:"
  peak_anon nice -n 10 $bin info --json $D/kitchen_100m.ply --cache $D/cache
done
echo "under ulimit -d 1 GiB (the point array alone is 1.5 GiB):"
rm -f $D/cache/kitchen_100m.ply-*.atlod
(ulimit -d 1048576; peak_anon $B/autotour info $D/kitchen_100m.ply --cache $D/cache)

echo "== quality: LOD vs every point, 50 poses"
$B/bench/lod_bench quality $K --up $UP --poses 50 --threads 2 | tail -1
$B/bench/lod_bench quality $D/kitchen_100m.ply --up $UP --poses 50 --threads 2 | tail -1

echo "== control steps at 320x240, 2 threads"
for f in kitchen_1m kitchen_10m kitchen_100m kitchen16_1m; do
  $B/bench/lod_bench steps $D/$f.ply --up $UP --start $START --steps 300 --threads 2
done
$B/bench/lod_bench steps $D/kitchen_1m.ply --up $UP --start $START --steps 300 --threads 2 --no-lod

# The step-cost ratio 100 M / 1 M, side by side: this VM's speed drifts by +-20 % within minutes,
# so the two scans alternate for ROUNDS rounds (default 9) and each round gives a ratio of the
# per-step medians; the median round is the figure.
echo "== step-cost ratio, alternating rounds"
median_ms() { sed -n 's/.*step median \([0-9.]*\) ms.*/\1/p'; }
ratios=""
for r in $(seq "${ROUNDS:-9}"); do
  big=$($B/bench/lod_bench steps $D/kitchen_100m.ply --up $UP --start $START --steps 300 --threads 2 --cache $D/cache 2>&1 | median_ms)
  small=$($B/bench/lod_bench steps $D/kitchen_1m.ply --up $UP --start $START --steps 300 --threads 2 --cache $D/cache 2>&1 | median_ms)
  ratio=$(awk "BEGIN {printf \"%.2f\", $big / $small}")
  echo "round $r: 100 M $big ms, 1 M $small ms per step: $ratio"
  ratios="$ratios $ratio"
done
echo "$ratios" | tr ' ' '\n' | sed '/^$/d' | sort -n | awk '{a[NR] = $1} END {print "median ratio " a[int((NR + 1) / 2)] " (" a[1] " - " a[NR] ")"}'

# The same ratio with both tours in one process, in turns (lod_bench ratio): each turn's steps
# are timed next to the other tour's, so the drift cancels; the first steps of a turn, which pay
# for the other tour's use of the caches, are not timed. The bench tour (300 steps) and a longer
# one (600 steps), RUNS runs each (default 5).
echo "== step-cost ratio, tours in turns"
for r in $(seq "${RUNS:-5}"); do
  $B/bench/lod_bench ratio $D/kitchen_100m.ply --against $D/kitchen_1m.ply --up $UP --start $START --steps 300 --threads 2 \
    --cache $D/cache --block 50 --warm 20 2>&1 | grep "ratio"
  $B/bench/lod_bench ratio $D/kitchen_100m.ply --against $D/kitchen_1m.ply --up $UP --start $START --steps 600 --threads 2 \
    --cache $D/cache --block 100 --warm 30 2>&1 | grep "ratio"
done

echo "== explore: first start (builds the cache), second start (maps it)"
rm -f $D/cache/kitchen_100m.ply-*.atlod
for run in first second; do
  rm -rf /tmp/autotour_lod_explore
  /usr/bin/time -f "$run start: %e s wall, peak RSS %M KiB" $B/autotour explore $D/kitchen_100m.ply --up $UP \
    --start $START --steps 1 --out /tmp/autotour_lod_explore --cache $D/cache 2>&1 | grep -E "loaded|start:|LOD"
done
