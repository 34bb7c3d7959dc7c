#!/usr/bin/env bash
# Streaming throughput through a pty at 250000 baud (emulator-paced, 10 bits per byte):
# one line in flight (as printrun/OctoPrint) vs the ADVANCED_OK window, measured in one run.
# NURBSLICE_BENCH_LATENCY_MS=0,1,4 picks the USB adapter latencies (default 0,1).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench --bench serial_stream "$@"
