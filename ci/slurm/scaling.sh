#!/usr/bin/env bash
# Render-farm scaling on paper (Amdahl) from measured times: one machine measures what every
# job of a farm render would take, and the table says how long N machines would need.
#
#   ci/slurm/scaling.sh [--tiles N] [--out DIR] [--report] [SCENE] [-- RENDER ARGS...]
#
# Defaults: the fig-4 room (scenes/paper/fig4_mirrors.toml) at 1920x1080, 8 tiles, the
# scene's own settings. Measured, one after another on this machine, each a separate process
# as a farm job is (device start, pipeline compile, cache read, render, EXR write):
#   prepare   `radioray prepare`: BVH, pass 1, reduction, the cache written (once per render)
#   tile I    `radioray render --tile I/N --cache` for every I
#   warmup    a 1-row render without cache that fills the pipeline cache (not in the table)
#   job       the fixed cost of a render job: a 1-row tile (--tile 0/HEIGHT) from the cache
#   merge     `radioray merge` of the N tiles
#   single    the whole frame in one process without a cache (the one-machine baseline)
# Then T(M) for M machines and M tiles: prepare + job + merge + k · (Σ tiles − N·job)/M, the
# pass-2 work divided among the tiles, k the measured imbalance of row tiles (the slowest
# tile's CPU time over the mean's: rows of floor and furniture cost more than rows of
# ceiling; CPU time, because on a shared machine wall time also measures the neighbours),
# and the speedup single/T(M). Writes DIR/scaling.csv (every measured process: what, seconds
# wall, seconds CPU) and DIR/scaling.md; prints the table. --report only re-reads
# DIR/scaling.csv. Not a test: the times are this machine's.
set -euo pipefail
cd "$(dirname "$0")/../.."
report=0 tiles=8 out=target/scaling scene=scenes/paper/fig4_mirrors.toml extra=(--width 1920 --height 1080)
while [ $# -gt 0 ]; do
  case $1 in
    --tiles) tiles=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --report) report=1; shift ;;
    --) shift; extra=("$@"); break ;;
    *) scene=$1; shift ;;
  esac
done
csv="$out/scaling.csv"
if [ "$report" = 0 ]; then
cargo build --release --locked --quiet
bin=$PWD/target/release/radioray
mkdir -p "$out"
echo "what,wall_s,cpu_s" > "$csv"
# Runs one process, appends its wall and CPU (user + system, all threads) seconds.
measure() {
  local what=$1; shift
  /usr/bin/time -f "%e %U %S" -o "$out/time.txt" "$@" > "$out/$what.log" 2>&1 || {
    echo "ci/slurm/scaling.sh: $what failed:" >&2; cat "$out/$what.log" >&2; exit 1; }
  read -r wall user sys < "$out/time.txt"
  echo "$what,$wall,$(echo "$user + $sys" | bc)" >> "$csv"
  echo "ci/slurm/scaling.sh: $what ${wall} s" >&2
}
command -v /usr/bin/time >/dev/null || { echo "ci/slurm/scaling.sh: needs GNU time (apt-get install time)" >&2; exit 1; }
cache="$out/scene.rrcache"
rm -f "$cache"
height=$(printf '%s\n' "${extra[@]}" | sed -n '/^--height$/{n;p}')
height=${height:-1080}
# The first process on a machine compiles the pipelines (LLVM on lavapipe) into the on-disk
# pipeline cache; every later job reads them. Measured once, apart, and left out of the jobs.
measure warmup "$bin" render "$scene" --no-cache --tile "0/$height" -o "$out/warmup.exr" -q "${extra[@]}"
measure prepare "$bin" prepare "$scene" --cache "$cache" "${extra[@]}"
for ((i = 0; i < tiles; i++)); do
  measure "tile_$i" "$bin" render "$scene" --cache "$cache" --tile "$i/$tiles" -o "$out/tile_$i.exr" -q "${extra[@]}"
done
measure job "$bin" render "$scene" --cache "$cache" --tile "0/$height" -o "$out/row.exr" -q "${extra[@]}"
measure merge "$bin" merge -o "$out/merged.exr" $(for ((i = 0; i < tiles; i++)); do echo "$out/tile_$i.exr"; done)
measure single "$bin" render "$scene" --no-cache -o "$out/single.exr" -q "${extra[@]}"
fi
python3 - "$csv" "$out/scaling.md" "$tiles" "$scene" "${extra[*]}" <<'PY'
import csv, sys
rows = {r["what"]: r for r in csv.DictReader(open(sys.argv[1]))}
n, scene, extra = int(sys.argv[3]), sys.argv[4], sys.argv[5]
w = lambda k: float(rows[k]["wall_s"])
cpu = lambda k: float(rows[k]["cpu_s"])
prepare, job, merge, single, warmup = w("prepare"), w("job"), w("merge"), w("single"), w("warmup")
tile = [w(f"tile_{i}") for i in range(n)]
tile_cpu = [cpu(f"tile_{i}") for i in range(n)]
work = sum(tile) - n * job
serial = prepare + job + merge
k = max(tile_cpu) / (sum(tile_cpu) / n)
lines = [f"`ci/slurm/scaling.sh` on {scene} ({extra}), every job a process of its own: prepare {prepare:.1f} s, "
         f"{n} row tiles {min(tile):.1f}–{max(tile):.1f} s each (Σ {sum(tile):.1f} s; CPU {min(tile_cpu):.1f}–{max(tile_cpu):.1f} s, "
         f"imbalance k = {k:.2f}), a render job's fixed cost {job:.2f} s (device, cached pipelines, cache read, "
         f"a 1-row tile), merge {merge:.2f} s; the single render {single:.1f} s (CPU {cpu('single'):.1f} s against the tiles' Σ "
         f"{sum(tile_cpu):.1f} s). A 1-row render before them took {warmup:.1f} s (it fills the pipeline cache where that is cold).", "",
         "| machines (= tiles) | T(M) s | speedup over the single render | of which serial |",
         "|---:|---:|---:|---:|"]
for m in [1, 2, 4, 8, 16, 32, 64]:
    t = serial + (1.0 if m == 1 else k) * work / m
    lines.append(f"| {m} | {t:.1f} | {single / t:.2f}× | {serial / t * 100:.0f} % |")
lines.append(f"| ∞ | {serial:.1f} | {single / serial:.0f}× | 100 % |")
lines.append("")
lines.append(f"Measured directly with {n} tiles: prepare + the slowest tile + merge = "
             f"{prepare + max(tile) + merge:.1f} s of wall time, what {n} machines would take on this loaded one.")
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
