#!/usr/bin/env bash
# Medians over RUNS renders (default 5) of one scene: per-pass GPU times (timestamp
# queries) and Mrays/s. Extra arguments go to `radioray render`, e.g.
#   ci/measure.sh                      the built-in Cornell box at its 256x256, spp 4
#   ci/measure.sh scenes/soft_shadow.toml --spp 16
# Pass 1 runs every time (no cache) so its time is measured too.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${RUNS:-5}
cargo build --release --quiet
mkdir -p target/measure
log=target/measure/summary.txt
: > "$log"
for _ in $(seq "$runs"); do
  ./target/release/radioray render -o target/measure/render.png --quiet --no-cache "$@" | tail -n 1 >> "$log"
done
median() { sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) print "n/a"; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
field() { grep -oE "$1 [0-9.]+ ms GPU" "$log" | sed -E 's/.* ([0-9.]+) ms GPU/\1/' | median; }
echo "$(head -n 1 "$log" | cut -d'|' -f1) medians of $runs runs:"
echo "  pass 1      $(field 'pass 1') ms GPU"
echo "  reduction   $(field 'reduction') ms GPU"
echo "  pass 2      $(field 'pass 2') ms GPU"
echo "  pass 2      $(grep -oE '[0-9.]+ Mrays/s' "$log" | grep -oE '^[0-9.]+' | median) Mrays/s"
echo "  wall total  $(grep -oE 'total [0-9.]+ ms' "$log" | grep -oE '[0-9.]+' | median) ms"
