#!/usr/bin/env bash
# Section time per layer, nurbslice (1 and 2 threads) vs OCCT BRepAlgoAPI_Section on the same planes.
# Usage: scripts/bench_sections.sh [MODEL.step ...]   (default: models/fixtures + models/real)
# Env: LAYER_HEIGHT (0.15), RUNS (3). Writes docs/bench_sections.md and out/bench_sections.json.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
PY="$(scripts/setup_python.sh)"
cargo build --release --quiet
exec "$PY" scripts/bench_sections.py --bin target/release/nurbslice \
  --layer-height "${LAYER_HEIGHT:-0.15}" --runs "${RUNS:-3}" "$@"
