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
[ -f $D/kitchen_1m.ply ]   || $B/bench/make_big_scan $K $D/kitchen_1m.ply --points 1000000
[ -f $D/kitchen_10m.ply ]  || $B/bench/make_big_scan $K $D/kitchen_10m.ply --points 10000000 --tiles 2,2 --densify 2
[ -f $D/kitchen_100m.ply ] || $B/bench/make_big_scan $K $D/kitchen_100m.ply --points 100000000 --tiles 4,4 --densify 4

echo "== LOD build (read, spacing, build into the cache, reload)"
for s in 1m 10m 100m; do $B/bench/lod_bench build $D/kitchen_$s.ply --cache $D/cache --threads 2; done

echo "== quality: LOD vs every point, 50 poses"
$B/bench/lod_bench quality $K --up $UP --poses 50 --threads 2 | tail -1
$B/bench/lod_bench quality $D/kitchen_100m.ply --up $UP --poses 50 --threads 2 | tail -1

echo "== control steps at 320x240, 2 threads"
for s in 1m 10m 100m; do $B/bench/lod_bench steps $D/kitchen_$s.ply --up $UP --start $START --steps 300 --threads 2; done
$B/bench/lod_bench steps $D/kitchen_1m.ply --up $UP --start $START --steps 300 --threads 2 --no-lod

echo "== explore: first start (builds the cache), second start (maps it)"
rm -f $D/cache/kitchen_100m.ply-*.atlod
for run in first second; do
  rm -rf /tmp/autotour_lod_explore
  /usr/bin/time -f "$run start: %e s wall, peak RSS %M KiB" $B/autotour explore $D/kitchen_100m.ply --up $UP \
    --start $START --steps 1 --out /tmp/autotour_lod_explore --cache $D/cache 2>&1 | grep -E "loaded|start:|LOD"
done
