#!/usr/bin/env bash
# Batch scaling: `nurbslice batch` of whole assemblies on 1 and 2 threads, median of 3 runs each,
# interleaved in the same run. Target: 2 threads at least 1.8x faster than 1.
# Usage: scripts/bench_batch.sh [MODEL.step ...]   (default: the assemblies in models/)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
. scripts/ensure_rust.sh
cargo build --release --quiet
B=target/release/nurbslice
if [ $# -eq 0 ]; then
  set -- models/real/caxif_as1-oc-214_occ_asm.stp models/real/voron0_minisb_adxl_mount_ldo_asm.step models/real/voron0_rpi_btt_pico_din_mount_sw2019_asm.STEP models/fixtures/assembly_nested.step
fi
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
printf "| model | parts | 1 thread s | 2 threads s | speed-up |\n|---|---:|---:|---:|---:|\n"
for m in "$@"; do
  t1=(); t2=()
  for r in 1 2 3; do
    for n in 1 2; do
      s=$(date +%s%N)
      "$B" --threads $n batch "$m" --out-dir "$OUT/$n" --quiet --json > "$OUT/sum$n.json" || true
      e=$(date +%s%N)
      if [ $n = 1 ]; then t1+=($(( (e - s) / 1000000 ))); else t2+=($(( (e - s) / 1000000 ))); fi
    done
  done
  med() { printf "%s\n" "$@" | sort -g | sed -n 2p; }
  a=$(med "${t1[@]}"); b=$(med "${t2[@]}")
  parts=$(python3 -c "import json;d=json.load(open('$OUT/sum1.json'));print(d['parts'] - d['failed'], '/', d['parts'])")
  python3 -c "import sys; a, b = int(sys.argv[3]), int(sys.argv[4]); print(f'| {sys.argv[1]} | {sys.argv[2]} | {a/1000:.3f} | {b/1000:.3f} | {a/max(b,1):.2f}x |')" "$(basename "$m")" "$parts" "$a" "$b"
done
