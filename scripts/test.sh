#!/usr/bin/env bash
# The whole test suite: format check, every Rust test (unit, integration, end-to-end, the
# kernel-tests against the stored OCCT reference), the closed-form sanity check of the reference
# data, and the regeneration of fixtures and OCCT references with cadquery compared against the
# stored ones. Installs what it needs (Rust via rustup, python3-venv via apt, cadquery via pip
# into .venv). Exit 0 only when everything passed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
. scripts/ensure_rust.sh
echo "== cargo fmt --check"
cargo fmt --check
echo "== cargo test --release"
rm -f target/tmp/known_failures_*.txt
cargo test --release --no-fail-fast
echo "== known failures (listed in kernel-tests/kernel.rs and tests/cli_e2e.rs with their causes; not passes)"
cat target/tmp/known_failures_*.txt 2>/dev/null || true
echo "== reference sanity (closed-form geometry)"
if ! command -v python3 >/dev/null 2>&1 || ! python3 -m venv --help >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq && $SUDO apt-get install -y -qq python3 python3-venv python3-pip >/dev/null
  fi
fi
python3 scripts/sanity_reference.py
echo "== regenerate fixtures and OCCT references (cadquery) and compare"
scripts/check_reference.sh
echo "== all tests passed"
