#!/usr/bin/env bash
# The README's GPU figures in one run, on any machine with a Vulkan device (a real GPU; on
# lavapipe it measures the CPU): nothing is judged here.
#
#   ci/gpu_figures.sh [--width W] [--height H] [--device D] [--rays N] [--out DIR]
#
# Builds release; prints `radioray info`; runs the rays bench (the Cornell box, N random
# closest-hit and any-hit rays per traversal, 2^22 by default, Mitsuba's on the same rays
# where it is installed); then renders the Cornell box at W x H (1920 x 1080 by default),
# each three times, pass 1 run every time (no cache):
#   radioray   the default settings (--spp 4 --shadow-rays 16), --accel bvh
#   rayquery   the same with --accel rayquery (where the device has ray queries)
#   path16     the path tracer at 16 spp, --accel bvh
# Writes DIR/figures.csv (config, run, pass 1 + reduction GPU ms, pass 2 GPU ms, rays) and
# DIR/figures.md: per config the median pass-2 (frame) time, pass 1's, and Grays/s (pass-2
# rays over pass-2 GPU time), then the rays bench's Grays/s, headed by the device's name, as
# the README records them.
set -euo pipefail
cd "$(dirname "$0")/.."
width=1920 height=1080 device=() rays=4194304 out=target/gpu-figures
while [ $# -gt 0 ]; do
  case $1 in
    --width) width=$2; shift 2 ;;
    --height) height=$2; shift 2 ;;
    --device) device=(--device "$2"); shift 2 ;;
    --rays) rays=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "ci/gpu_figures.sh: unknown argument $1" >&2; exit 1 ;;
  esac
done
cargo build --release --locked --quiet --bin radioray
bin=target/release/radioray
mkdir -p "$out"
"$bin" info | tee "$out/info.txt"
name=$("$bin" info "${device[@]}" | sed -n 's/^device [0-9]*: //p' | head -n 1)
[ ${#device[@]} -gt 0 ] && name=$(echo "$name" | grep -i -- "${device[1]}" || echo "$name")
"$bin" bench --part rays --rays "$rays" --scene builtin --quiet "${device[@]}" --out "$out/bench"
configs=(radioray path16)
if "$bin" info "${device[@]}" | grep -q 'ray queries: *yes'; then
  configs=(radioray rayquery path16)
else
  echo "ci/gpu_figures.sh: the device has no ray queries: no rayquery row" >&2
fi
csv="$out/figures.csv"
echo "config,run,pass1_ms,pass2_ms,rays" > "$csv"
for config in "${configs[@]}"; do
  case $config in
    radioray) args=(--accel bvh) ;;
    rayquery) args=(--accel rayquery) ;;
    path16) args=(--accel bvh --method path --spp 16) ;;
  esac
  for run in 1 2 3; do
    line=$("$bin" render --width "$width" --height "$height" "${args[@]}" "${device[@]}" --no-cache -q \
      -o "$out/$config.exr" | grep ' rays, ')
    echo "$config,$run,$(echo "$line" | python3 -c '
import re, sys
line = sys.stdin.read()
gpu = lambda what: sum(float(v) for v in re.findall(what + r" ([0-9.]+) ms GPU", line))
pass2 = gpu("pass 2") + gpu("path tracer")
rays = re.search(r"\| ([0-9]+) (?:pass 2|path tracer) rays", line).group(1)
pass1 = gpu("pass 1") + gpu("reduction")
print(f"{pass1:.3f},{pass2:.3f},{rays}")')" >> "$csv"
  done
done
python3 - "$csv" "$name" "$width" "$height" "$out/figures.md" "$out/bench/rays.csv" <<'PY'
import csv, statistics, sys
path, name, w, h, md, rays_csv = sys.argv[1:7]
rows = list(csv.DictReader(open(path)))
lines = [f"GPU figures on {name}, the Cornell box at {w}x{h} (medians of 3; `ci/gpu_figures.sh`):", "",
         "| config | pass 2 (frame) ms | pass 1 + reduction ms | Grays/s |", "|---|---:|---:|---:|"]
for config in dict.fromkeys(r["config"] for r in rows):
    rs = [r for r in rows if r["config"] == config]
    p2 = statistics.median(float(r["pass2_ms"]) for r in rs)
    p1 = statistics.median(float(r["pass1_ms"]) for r in rs)
    rays = int(rs[0]["rays"])
    lines.append(f"| {config} | {p2:.1f} | {p1:.1f} | {rays / p2 / 1e6:.3f} |")
lines += ["", "Random rays in the Cornell box (`radioray bench --part rays`):", "",
          "| traversal | query | rays | Grays/s |", "|---|---|---:|---:|"]
for r in csv.DictReader(open(rays_csv)):
    lines.append(f"| {r['accel']} | {r['kind']} | {r['rays']} | {float(r['mrays_per_s']) / 1e3:.3f} |")
open(md, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
echo "ci/gpu_figures.sh: rays bench in $out/bench/rays.csv, figures in $out/figures.md" >&2
