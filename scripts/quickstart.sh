#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs autotour on the sample scene that the
# project ships (data/sample/room.ply), writing its outputs into out/quickstart/:
#   info.txt            what the scan holds (autotour info)
#   view_*.png, *.pfm   renders from a few poses, with depth (autotour render)
#   around.png          the 360-degree equirectangular view around the first pose
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
out=out/quickstart
mkdir -p "$out"
scene=data/sample/room.ply
./build/autotour info "$scene" | tee "$out/info.txt"
./build/autotour render "$scene" --pose 0.8,2.5,1.6,0,0 -o "$out/view_door_wall.png" --depth "$out/view_door_wall.pfm"
./build/autotour render "$scene" --pose 6.0,4.2,1.7,-140,-10 --size 640x480 -o "$out/view_corner.png"
./build/autotour render "$scene" --pose 2.2,4.0,1.55,90,0 -o "$out/view_poster.png"
./build/autotour render "$scene" --pose 0.8,2.5,1.6,0,0 --projection equirect --size 720x360 -o "$out/around.png"
echo "autotour: quick start outputs are in $out/"
