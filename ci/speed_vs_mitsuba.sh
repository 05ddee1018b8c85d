#!/usr/bin/env bash
# The fast-rays issue's render-time targets, measured in one run on one machine: the Cornell
# box at 256², Mitsuba 3's path integrator at 16 spp against our path tracer at 16 spp and
# against the default RadioRay render (--spp 4 --shadow-rays 16).
#
#   ci/speed_vs_mitsuba.sh [--rounds K] [--width W] [--out DIR] [SCENE]
#
# The three renders alternate for K rounds (default 5) after one warm-up of each (Mitsuba's
# JIT compile, our pipeline compile), so a load change on a shared machine hits all three.
# Mitsuba's time is its render after the warm-up (render_reference.py's wall_s). Ours are
# the passes' GPU time (timestamps) and the whole process's wall time (device start, the
# cached pipelines, BVH, upload, every pass, the PNG). Prints medians and the ratios of the
# medians; DIR/speed.csv keeps every run. Not a test: the times are this machine's.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=5 width=256 out=target/speed scene=()
while [ $# -gt 0 ]; do
  case $1 in
    --rounds) rounds=$2; shift 2 ;;
    --width) width=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) scene=("$1"); shift ;;
  esac
done
ci/mitsuba_setup.sh >/dev/null
python=${RADIORAY_MITSUBA_PYTHON:-target/mitsuba-venv/bin/python}
cargo build --release --locked --quiet
bin=target/release/radioray
mkdir -p "$out"
"$bin" export-mitsuba "${scene[@]}" -o "$out/scene.mitsuba" --width "$width" --height "$width" >/dev/null
csv="$out/speed.csv"
echo "round,what,gpu_ms,wall_ms" > "$csv"

mitsuba() {
  "$python" ci/mitsuba/render_reference.py "$out/scene.mitsuba" --spp 16 --seed "$1" --cache "$out/cache" --force 2>/dev/null |
    python3 -c 'import json,sys; a=json.load(sys.stdin); print(json.load(open(a["json"]))["wall_s"] * 1000)'
}
# Prints "GPU_ms wall_ms" of one radioray render: the passes' GPU times from its summary line.
ours() {
  local started ended line
  started=$(date +%s%N)
  line=$("$bin" render "${scene[@]}" --width "$width" --height "$width" --no-cache -o "$out/ours.png" "$@")
  ended=$(date +%s%N)
  gpu=$(echo "$line" | grep -oE '(pass 1|reduction|pass 2|path tracer) [0-9.]+ ms GPU' | grep -oE '[0-9.]+' | paste -sd+ | bc)
  echo "$gpu $(( (ended - started) / 1000000 ))"
}
mitsuba 1 >/dev/null
ours --method path --spp 16 >/dev/null
ours --spp 4 --shadow-rays 16 >/dev/null
for ((r = 1; r <= rounds; r++)); do
  echo "$r,mitsuba_path16,,$(mitsuba "$((r + 1))")" >> "$csv"
  read -r g w < <(ours --method path --spp 16); echo "$r,radioray_path16,$g,$w" >> "$csv"
  read -r g w < <(ours --spp 4 --shadow-rays 16); echo "$r,radioray_default,$g,$w" >> "$csv"
  echo "ci/speed_vs_mitsuba.sh: round $r of $rounds" >&2
done
python3 - "$csv" "$width" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
med = lambda what, col: statistics.median(float(r[col]) for r in rows if r["what"] == what)
m = med("mitsuba_path16", "wall_ms")
w = sys.argv[2]
print(f"Cornell box {w}x{w}, medians of {len(rows) // 3} alternating rounds:")
print(f"  Mitsuba 3 path, 16 spp:                {m:9.1f} ms (render after warm-up)")
for what, label in [("radioray_path16", "radioray path tracer, 16 spp"), ("radioray_default", "radioray default (spp 4, 16 sr)")]:
    g, wall = med(what, "gpu_ms"), med(what, "wall_ms")
    print(f"  {label:38s} {g:9.1f} ms GPU ({g / m:.2f}x Mitsuba), {wall:9.1f} ms wall ({wall / m:.2f}x)")
PY
