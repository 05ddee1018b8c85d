#!/usr/bin/env bash
# The README's scene-size table ("Scene size: past 128 MiB"): the bumpy ball in the Cornell
# box at about 10^5, 10^6 and 4*10^6 triangles (ci/mesh/bumpy_ball.py), each rendered at the
# default settings (256², 4 spp, 16 shadow rays, `patch`) RUNS times in turn with --no-cache;
# the medians of the BVH build, the upload, the passes' GPU times, the wall time and the peak
# resident memory (GNU time's maximum RSS), and whether the scene's arrays were read through
# device addresses (a buffer past maxStorageBufferRange).
#
#   ci/mesh/scale.sh [RUNS]          (default 3; writes target/scale/, prints a Markdown table)
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-3}
out=target/scale
mkdir -p "$out"
cargo build --release --quiet
bin=target/release/radioray
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2)}'; }
field() { grep -o "$1 [0-9.]*" | head -1 | awk '{print $NF}'; }
echo "| triangles | primitives | BVH nodes | BVH build | upload | pass 1 | reduction | pass 2 | wall | peak RSS | arrays |"
echo "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
for n in 224 707 1415; do
  [ -f "$out/ball$n.toml" ] || python3 ci/mesh/bumpy_ball.py "$n" "$out" > /dev/null
  : > "$out/ball$n.log"
  for _ in $(seq "$runs"); do
    /usr/bin/time -f "rss_kb %M" "$bin" render "$out/ball$n.toml" --no-cache --stats -o "$out/ball$n.png" \
      >> "$out/ball$n.log" 2>&1
  done
  log="$out/ball$n.log"
  summary=$(grep "primitives," "$log" | tail -1)
  prims=$(echo "$summary" | grep -o "[0-9]* primitives" | awk '{print $1}')
  nodes=$(echo "$summary" | grep -o "[0-9]* BVH nodes" | awk '{print $1}')
  build=$(grep -o "build [0-9.]* ms" "$log" | awk '{print $2}' | median)
  upload=$(grep -o "upload [0-9.]* ms" "$log" | awk '{print $2}' | median)
  pass1=$(grep -o "pass 1 [0-9.]* ms" "$log" | awk '{print $3}' | median)
  reduce=$(grep -o "reduction [0-9.]* ms" "$log" | awk '{print $2}' | median)
  pass2=$(grep -o "pass 2 [0-9.]* ms" "$log" | awk '{print $3}' | median)
  total=$(grep -o "total [0-9.]* ms" "$log" | awk '{print $2}' | median)
  rss=$(grep -o "rss_kb [0-9]*" "$log" | awk '{print $2}' | median)
  arrays=$(grep -q "device addresses" "$log" && echo "addressed" || echo "bound")
  tris=$((2 * (n - 1) * n))
  printf "| %d | %d | %d | %.0f ms | %.0f ms | %.0f ms | %.1f ms | %.0f ms | %.1f s | %.0f MB | %s |\n" \
    "$tris" "$prims" "$nodes" "$build" "$upload" "$pass1" "$reduce" "$pass2" "$(echo "$total / 1000" | bc -l)" \
    "$(echo "$rss / 1000" | bc -l)" "$arrays"
done
