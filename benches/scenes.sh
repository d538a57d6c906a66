#!/usr/bin/env bash
# Times every built-in scene with `wobble run --arch ARCH` (300 frames; ARCH defaults to ecs, the
# entity-per-point layout) on 1 and 2 threads, with the sequential and the multi-threaded system
# executor, and prints the Markdown table recorded in docs/results.md.
#
#   bash benches/scenes.sh [ARCH]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
wobble=target/release/wobble
arch=${1:-ecs}
echo "| scene | threads | executor | points | springs (end) | ms/frame median | p95 | topology | forces | collisions | integration | contacts |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for scene in $("$wobble" scenes | awk '{print $1}'); do
  for threads in 1 2; do
   for executor in sequential multi-threaded; do
    flag=()
    [ "$executor" = multi-threaded ] && flag=(--parallel-systems)
    out=$("$wobble" run "$scene" --arch "$arch" --threads "$threads" "${flag[@]}")
    points=$(awk '/^points/ {print $2}' <<<"$out")
    springs=$(awk '/^springs/ {print $2}' <<<"$out")
    read -r median p95 < <(sed -n 's/^ms\/frame *median \([0-9.]*\), p95 \([0-9.]*\).*/\1 \2/p' <<<"$out")
    stages=$(sed -n 's/^stage ms *topology \([0-9.]*\), forces \([0-9.]*\), collisions \([0-9.]*\), integration \([0-9.]*\).*/\1 | \2 | \3 | \4/p' <<<"$out")
    contacts=$(awk '/^contacts/ {print $2}' <<<"$out")
    echo "| $scene | $threads | $executor | $points | $springs | $median | $p95 | $stages | $contacts |"
   done
  done
done
