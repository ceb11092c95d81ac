#!/usr/bin/env bash
# The prepared check for a machine with a real GPU (no Rust toolchain there):
# build here with `cargo build --release`, carry target/release/quadtune,
# run this script there (one call, under 10 minutes in all). Everything it
# learns goes under $OUT.
set -u
OUT=${OUT:-out/device}
BIN=${BIN:-target/release/quadtune}
mkdir -p "$OUT"
{
  echo "== icd"; ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>&1
  echo "== loader"; ldconfig -p | grep -i vulkan
  echo "== nvidia-smi"; nvidia-smi 2>&1 | head -15
} > "$OUT/probe.txt" 2>&1
"$BIN" adapters --json > "$OUT/adapters.json" 2>&1
# docs/design.md §13's conformance report: every adapter, each kernel variant
# (exact: NoContraction + o(); declared: NoContraction alone; fast: neither).
for k in exact declared fast; do
  timeout 60 "$BIN" verify --all-adapters --kernel "$k" --json > "$OUT/conformance_$k.json" 2> "$OUT/conformance_$k.err"
done
timeout 150 "$BIN" bench --kernel exact,declared,fast --particles 500,50000,1000000 --steps 1000 --single-thread-max 50000 --json > "$OUT/bench.json" 2> "$OUT/bench.err"
timeout 60 "$BIN" verify --preset robust --ensemble 16 --json > "$OUT/verify_ensemble.json" 2> "$OUT/verify_ensemble.err"
timeout 60 "$BIN" verify --space anfis --json > "$OUT/verify_anfis.json" 2> "$OUT/verify_anfis.err"
timeout 100 "$BIN" bench --preset robust --ensemble 64 --particles 500 --steps 30000 --single-thread-max 0 --json > "$OUT/bench_ensemble.json" 2> "$OUT/bench_ensemble.err"
timeout 90 "$BIN" tune --device gpu --space scaling --out "$OUT/tune" -q > "$OUT/tune.txt" 2>&1
echo "done: $(ls "$OUT")"
