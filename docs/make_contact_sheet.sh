#!/usr/bin/env bash
# Renders the real scans of ../shared/data (and the sample room) from a few poses, close range
# included, with `autotour render` defaults, and tiles them into docs/render_contact_sheet.png
# (needs ImageMagick's montage). Usage: docs/make_contact_sheet.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}/autotour
data=../shared/data
out=$(mktemp -d)
i=0
views=(
  "room: start|data/sample/room.ply --pose 0.8,2.5,1.6,0,0"
  "room: poster at 1 m|data/sample/room.ply --pose 2.2,4.0,1.55,90,0"
  "cathedral: nave|$data/cathedral_sibenik/sibenik.ply --pose -17,0,1.6,0,5"
  "cathedral: pillar at 1.2 m|$data/cathedral_sibenik/sibenik.ply --pose -7.35,2.85,1.6,135,0"
  "cathedral: plain wall at 2 m|$data/cathedral_sibenik/sibenik.ply --pose -10.3,-5.35,1.6,-90,0"
  "lion: 3 m|$data/statue_lion_takanawa/lion_takanawa.ply --pose -2.9,0.0,0.0,90,-5"
  "lion: 1.5 m|$data/statue_lion_takanawa/lion_takanawa.ply --pose -2.9,1.6,-0.3,90,-10"
  "kitchen (7-Scenes)|$data/indoor_kitchen_7scenes/redkitchen_fused_1cm.ply --up 0.025,-0.881,-0.473 --pose 0,0,0,89,-28"
  "office1.pcd, capture pose|$data/indoor_office_kinect/office1.pcd --up 0,-1,0 --pose 0,0,0,90,0 --size 640x480 --intrinsics 525,525,320,240"
  "autzen stadium (aerial, ft)|$data/urban_autzen_stadium/autzen_stadium_crop.las --pose 636900,851300,800,45,-35"
  "autzen trim: footbridge|$data/urban_autzen_trim/autzen_trim.las --pose 636500,849000,600,45,-30"
  "sorvilier village (aerial)|$data/village_sorvilier_aerial/sorvilier_vol_total.las --pose 589800,231250,850,90,-35"
)
labels=()
for v in "${views[@]}"; do
  label=${v%%|*}
  args=${v#*|}
  f=$(printf "%s/%02d.png" "$out" "$i")
  # shellcheck disable=SC2086
  if "$bin" -q render $args -o "$f" 2>/dev/null; then
    labels+=(-label "$label" "$f")
  else
    echo "skipped: $label" >&2
  fi
  i=$((i + 1))
done
montage "${labels[@]}" -geometry 320x240+4+4 -tile 4x -pointsize 14 docs/render_contact_sheet.png
echo "wrote docs/render_contact_sheet.png"
