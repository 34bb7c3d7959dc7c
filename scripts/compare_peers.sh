#!/usr/bin/env bash
# nurbslice vs PrusaSlicer / CuraEngine / Slic3r: install the peers (Debian packages, idempotent), build,
# mesh, slice, measure, verify; writes docs/comparison.md + .png + .svg and out/peers/results.json.
# Usage: scripts/compare_peers.sh [MODEL.step ...] [--runs N] [--skip Slic3r,...]
#   (default: every models/fixtures/*.step, 3 runs). Needs root (or sudo) for apt the first time.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"

need=()
command -v prusa-slicer >/dev/null || need+=(prusa-slicer)
command -v CuraEngine   >/dev/null || need+=(cura-engine)
command -v slic3r       >/dev/null || need+=(slic3r)
[ -x /usr/bin/time ]               || need+=(time)
if [ ${#need[@]} -gt 0 ]; then
  echo "installing ${need[*]}" >&2
  $SUDO apt-get update -q >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${need[@]}" >&2
fi
# CuraEngine's machine definitions ship in Debian's `cura` (GUI) package: unpack it, do not install it.
CURA_DEB="$REPO/out/peers/cura-deb"
if [ ! -f "$CURA_DEB/usr/share/cura/resources/definitions/fdmprinter.def.json" ]; then
  mkdir -p "$REPO/out/peers/dl"
  ( cd "$REPO/out/peers/dl" && apt-get download cura >&2 )
  dpkg -x "$(ls "$REPO"/out/peers/dl/cura_*.deb | head -1)" "$CURA_DEB"
fi

PY="$(scripts/setup_python.sh)"
"$PY" -c "import matplotlib" 2>/dev/null || "$PY" -m pip install --quiet --disable-pip-version-check matplotlib >&2
cargo build --release --quiet
exec "$PY" scripts/compare_peers.py --bin target/release/nurbslice --cura-resources "$CURA_DEB/usr/share/cura/resources" "$@"
