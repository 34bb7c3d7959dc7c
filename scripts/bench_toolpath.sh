#!/usr/bin/env bash
# Toolpath planning time per layer on synthetic layers (release build).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench --bench toolpath_plan "$@"
