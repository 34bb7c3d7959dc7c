#!/usr/bin/env bash
# Every shipped model against OCCT at another layer height: OCCT reference sections made by
# scripts/reference_sections.py on the grid of that height (every layer, or N spread ones), and
# nurbslice's sections checked against them exactly like the stored references (loops, two-sided
# distance, areas) by the ignored kernel test `stress_references`.
# Usage: scripts/kernel_layers.sh [--layer-height H] [--grid N] [MODEL.step ...]
#        (default 0.3 mm, every layer (N = 0), every model under models/)
# Writes out/layers/<H>/; exit 1 when any layer of any model mismatches.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
H=0.3 GRID=0
while [ $# -gt 0 ]; do
  case "$1" in
    --layer-height) H="$2"; shift 2 ;;
    --grid) GRID="$2"; shift 2 ;;
    -*) echo "usage: $0 [--layer-height H] [--grid N] [MODEL.step ...]" >&2; exit 2 ;;
    *) break ;;
  esac
done
. "$HERE/ensure_rust.sh"
PY="$("$HERE/setup_python.sh")"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT="$ROOT/out/layers/$H"
rm -rf "$OUT"
"$PY" "$HERE/reference_sections.py" --out "$OUT" --layer-height "$H" --grid "$GRID" "$@"
cd "$ROOT"
KERNEL_REFERENCE_DIR="$OUT" cargo test --release --test kernel stress_references -- --ignored --nocapture
