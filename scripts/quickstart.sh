#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs autotour on the sample scene that the
# project ships (data/sample/room.ply), writing its outputs into out/quickstart/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
out=out/quickstart
mkdir -p "$out"
./build/autotour info data/sample/room.ply | tee "$out/info.txt"
echo "autotour: quick start outputs are in $out/"
