#!/usr/bin/env bash
# The main job on a shipped model: slice a real Inventor part (Prusa Y belt idler) to Marlin
# G-code with arcs and Beziers, then re-check the file against the exact STEP sections.
# Output: out/prusa_y_belt_idler.gcode (+ an SVG preview of layer 20).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
. scripts/ensure_rust.sh
cargo build --release --quiet
B=target/release/nurbslice
M=models/real/prusa_y_belt_idler_inventor2019.stp
mkdir -p out
$B inspect "$M"
$B slice "$M" -o out/prusa_y_belt_idler.gcode
$B verify out/prusa_y_belt_idler.gcode --model "$M" | tail -2
$B preview "$M" --layer 20 -o out/prusa_y_belt_idler_layer20.svg
echo "wrote out/prusa_y_belt_idler.gcode and out/prusa_y_belt_idler_layer20.svg"
