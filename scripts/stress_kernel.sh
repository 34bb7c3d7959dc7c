#!/usr/bin/env bash
# Kernel stress run: random cadquery solids, their OCCT reference sections, and nurbslice's sections
# checked against them exactly like the shipped models (loops, two-sided distance, areas).
# Usage: scripts/stress_kernel.sh [--count N] [--seed S]      (default 40 models, seed 1)
# Writes out/stress/<seed>/{models,reference}; exit 1 when any layer of any model mismatches.
# A failing model is rebuilt from its name (stress_<seed>_<k>), see scripts/stress_models.py.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
COUNT=40 SEED=1
while [ $# -gt 0 ]; do
  case "$1" in
    --count) COUNT="$2"; shift 2 ;;
    --seed) SEED="$2"; shift 2 ;;
    *) echo "usage: $0 [--count N] [--seed S]" >&2; exit 2 ;;
  esac
done
. "$HERE/ensure_rust.sh"
PY="$("$HERE/setup_python.sh")"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT="$ROOT/out/stress/$SEED"
rm -rf "$OUT"
"$PY" "$HERE/stress_models.py" "$OUT/models" --count "$COUNT" --seed "$SEED"
"$PY" "$HERE/reference_sections.py" --out "$OUT/reference" "$OUT"/models/*.step
cd "$ROOT"
KERNEL_REFERENCE_DIR="$OUT/reference" cargo test --release --test kernel stress_references -- --ignored --nocapture
