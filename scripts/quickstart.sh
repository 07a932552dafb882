#!/usr/bin/env bash
# The main job: installs what is missing, builds, and explores the sample scene that the project
# ships (data/sample/room.ply), writing everything into out/quickstart/:
#   tour/               the exploration: trajectory.tum, metrics.csv, summary.json, frames/,
#                       tour.mp4 (video) and report.html (open it in a browser)
#   info.txt            what the scan holds (autotour info)
#   view_start.png/.pfm the start view and its depth; around.png the 360-degree view there
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
scripts/build.sh autotour   # the tool only; scripts/test.sh builds the rest in the same tree
t_build=$((SECONDS - t0))
out=out/quickstart
mkdir -p "$out"
scene=data/sample/room.ply
start=1.0,2.5,1.6,0,0
./build/autotour info "$scene" | tee "$out/info.txt"
./build/autotour render "$scene" --pose "$start" -o "$out/view_start.png" --depth "$out/view_start.pfm"
./build/autotour render "$scene" --pose "$start" --projection equirect --size 720x360 -o "$out/around.png"
# --force: out/quickstart/tour is this script's own output; re-running replaces it.
t1=$SECONDS
./build/autotour explore "$scene" --start "$start" --steps 600 --mode alternate --out "$out/tour" \
  --frames --video --report --force
t_tour=$((SECONDS - t1))
echo "autotour: quick start times: install and build ${t_build} s, the tour with its frames, video and report ${t_tour} s"
echo "autotour: quick start outputs are in $out/ (open $out/tour/report.html, play $out/tour/tour.mp4)"
