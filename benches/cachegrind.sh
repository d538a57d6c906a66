#!/usr/bin/env bash
# Counts instructions, cache misses and branch mispredictions per frame for every architecture on one
# cell of the dissertation's experiments, with valgrind's cachegrind (this machine's virtual CPU has no
# hardware counters for `perf`). Prints the Markdown table recorded in docs/results.md.
#
#   bash benches/cachegrind.sh [EXPERIMENT] [SIDE] [K]      (default: fig5-3 20 48, i.e. 8,000 points)
#
# Each architecture runs twice on one thread, with 1 and with 3 measured frames after one warm-up
# frame; the difference of the two runs' counts, halved, is the cost of one frame without the set-up.
# The simulated caches are this machine's L1d (48 KiB, 12-way) and L2 (2 MiB, 16-way, standing in for
# the last level: the 480 MiB L3 is shared with the other tenants of the host).
set -euo pipefail
cd "$(dirname "$0")/.."
experiment=${1:-fig5-3}
side=${2:-20}
k=${3:-48}
cargo build --release --quiet
wobble=target/release/wobble
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The summary line of a cachegrind output: Ir I1mr ILmr Dr D1mr DLmr Dw D1mw DLmw Bc Bcm Bi Bim.
counts() {
  local arch=$1 frames=$2 out="$work/$1-$2.out"
  valgrind --tool=cachegrind --cache-sim=yes --branch-sim=yes \
    --D1=49152,12,64 --LL=2097152,16,64 --cachegrind-out-file="$out" \
    "$wobble" bench-cell --experiment "$experiment" --arch "$arch" --side "$side" --k "$k" \
    --threads 1 --warmup 1 --frames "$frames" >"$work/$arch-$frames.json" 2>/dev/null
  sed -n 's/^summary: //p' "$out"
}

springs=""
echo "| arch | instructions | data reads | data writes | L1d misses | L2 misses | branches | mispredicted | instructions per spring-step | L1d misses per spring-step | L2 misses per spring-step |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for arch in oop oop-master ecs soa; do
  one=$(counts "$arch" 1)
  three=$(counts "$arch" 3)
  springs=$(sed -n 's/.*"springs":\([0-9]*\).*/\1/p' "$work/$arch-3.json")
  awk -v arch="$arch" -v springs="$springs" -v a="$one" -v b="$three" 'BEGIN {
    split(a, x, " "); split(b, y, " ");
    for (i = 1; i <= 13; i++) d[i] = (y[i] - x[i]) / 2;
    steps = springs * 10;
    dmiss = d[5] + d[8]; llmiss = d[6] + d[9]; branches = d[10] + d[12]; mispred = d[11] + d[13];
    printf "| %s | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.1f | %.3f | %.4f |\n",
      arch, d[1], d[4], d[7], dmiss, llmiss, branches, mispred, d[1] / steps, dmiss / steps, llmiss / steps
  }'
done
echo
echo "$experiment, $((side * side * side)) points, K = $k, $springs springs at the end; counts per frame (10 substeps), one thread; a spring-step is one spring in one substep."
