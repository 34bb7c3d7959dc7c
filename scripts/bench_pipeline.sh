#!/usr/bin/env bash
# Per model: slicing, toolpath planning and G-code writing time per layer, side by side, from
# `nurbslice slice --json` (default profile, 0.15 mm layers; --threads as given, default 1).
# Usage: scripts/bench_pipeline.sh [--threads N] [MODEL.step ...]   (default: every model in models/)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
. scripts/ensure_rust.sh
cargo build --release --quiet
THREADS=1
if [ "${1:-}" = "--threads" ]; then THREADS=$2; shift 2; fi
if [ $# -eq 0 ]; then set -- models/fixtures/*.step models/real/*.[sS][tT][eEpP]*; fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
echo "| model | layers | slice ms/layer | plan ms/layer | write ms/layer | plan / slice |"
echo "|---|---:|---:|---:|---:|---:|"
for m in "$@"; do
  n=$(basename "$m"); n=${n%.*}
  if target/release/nurbslice --threads "$THREADS" slice "$m" -o "$OUT/x.gcode" --quiet --json \
      --set bed_shape=0x0,1000x0,1000x1000,0x1000 --set max_print_height=1000 > "$OUT/s.json" 2> "$OUT/err"; then
    python3 - "$n" "$OUT/s.json" <<'P'
import json, sys
d = json.load(open(sys.argv[2])); t = d["seconds"]; n = max(d["layers"], 1)
r = t["plan"] / t["slice"] if t["slice"] > 0 else float("inf")
print(f"| {sys.argv[1]} | {d['layers']} | {1000*t['slice']/n:.3f} | {1000*t['plan']/n:.3f} | {1000*t['write']/n:.3f} | {r:.2f} |")
P
  else
    echo "| $n | failed: $(tail -c 150 "$OUT/err" | tr '\n|' '  ') | | | | |"
  fi
done
