#!/usr/bin/env bash
# Regenerate fixtures + OCCT reference sections in a temp dir and compare with the stored ones.
# Makes the Python venv first (scripts/setup_python.sh). Exit 0: identical within tolerance; 1: difference.
# Usage: scripts/check_reference.sh [--fixtures-only] [--only STEM,...] [--keep]
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PY="$("$HERE/setup_python.sh")"
# one thread: OCCT's own parallel loops stay off, numeric libraries too
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
exec "$PY" "$HERE/check_reference.py" "$@"
