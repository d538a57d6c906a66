#!/usr/bin/env bash
# Times every built-in scene with every architecture (`wobble run SCENE --arch A --threads T`,
# FRAMES frames, default 1000; oop and oop-master at one thread only, ecs and soa at 1 and 2 threads) and prints the
# Markdown table recorded in docs/results.md: the median over ROUNDS rounds (default 5) of each
# run's median ms per frame. Within a round the configurations of one scene run one after another,
# in an order that rotates each round, so that a slow spell of the machine falls on all of them.
#
#   bash benches/architectures.sh [ROUNDS] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
frames=${2:-1000}
cargo build --release --quiet
wobble=target/release/wobble
configs=("oop 1" "oop-master 1" "ecs 1" "soa 1" "ecs 2" "soa 2")
header="| scene | points | springs (end) |"
rule="|---|---|---|"
for c in "${configs[@]}"; do
  read -r arch threads <<<"$c"
  header="$header $arch ${threads}t |"
  rule="$rule---|"
done
echo "$header fastest |"
echo "$rule---|"
for scene in $("$wobble" scenes | awk '{print $1}'); do
  declare -A samples=()
  points="" springs=""
  for ((round = 0; round < rounds; round++)); do
    for ((turn = 0; turn < ${#configs[@]}; turn++)); do
      c=${configs[$(((turn + round) % ${#configs[@]}))]}
      read -r arch threads <<<"$c"
      out=$("$wobble" run "$scene" --arch "$arch" --threads "$threads" --frames "$frames")
      points=$(awk '/^points/ {print $2}' <<<"$out")
      springs=$(awk '/^springs/ {print $2}' <<<"$out")
      ms=$(sed -n 's/^ms\/frame *median \([0-9.]*\),.*/\1/p' <<<"$out")
      samples[$c]="${samples[$c]:-} $ms"
    done
  done
  row="| $scene | $points | $springs |"
  best="" best_ms=""
  for c in "${configs[@]}"; do
    median=$(tr ' ' '\n' <<<"${samples[$c]}" | sed '/^$/d' | sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}')
    row="$row $median |"
    if [ -z "$best_ms" ] || awk -v a="$median" -v b="$best_ms" 'BEGIN {exit !(a < b)}'; then
      best_ms=$median
      read -r arch threads <<<"$c"
      best="$arch ${threads}t"
    fi
  done
  echo "$row $best |"
  unset samples
done
echo
echo "ms per frame (median of $rounds rounds of $frames frames); 1t/2t: threads in the pool."
