#!/usr/bin/env bash
# Create <repo>/.venv with the pinned OCCT/cadquery stack used by the reference scripts.
# Idempotent: quiet and fast when the venv already has the pinned versions.
# Usage: scripts/setup_python.sh            (prints the venv python path on success)
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
PY="$VENV/bin/python"
# Pinned versions: cadquery 2.8.0 on cadquery-ocp 7.9.3.1.1 (OCCT 7.9.3). The reference data in
# kernel-tests/reference was made with exactly these (the full freeze is written to .venv/freeze.txt).
CADQUERY_VERSION="2.8.0"
OCP_VERSION="7.9.3.1.1"

have_pins() {
  [ -x "$PY" ] && "$PY" - "$CADQUERY_VERSION" "$OCP_VERSION" <<'PYEOF' >/dev/null 2>&1
import sys
from importlib.metadata import version
assert version("cadquery") == sys.argv[1]
assert version("cadquery-ocp") == sys.argv[2]
import OCP  # noqa: F401
PYEOF
}

if have_pins; then
  echo "$PY"
  exit 0
fi

HOST_PY="${PYTHON:-python3}"
if [ ! -x "$PY" ]; then
  "$HOST_PY" -m venv "$VENV" >&2
fi
"$PY" -m pip install --quiet --disable-pip-version-check "cadquery==$CADQUERY_VERSION" "cadquery-ocp==$OCP_VERSION" >&2
have_pins || { echo "setup_python.sh: cadquery $CADQUERY_VERSION / cadquery-ocp $OCP_VERSION not importable in $VENV" >&2; exit 1; }
"$PY" -m pip freeze --disable-pip-version-check > "$VENV/freeze.txt"
echo "$PY"
