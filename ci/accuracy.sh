#!/usr/bin/env bash
# The accuracy tables of the README: every indirect mode and the path tracer against a
# converged Mitsuba 3 reference on the shipped scenes (and the stress suite with --stress).
#
#   ci/accuracy.sh [--stress] [--width W] [--mitsuba-spp N] [--out DIR] [SCENE ...]
#
# For each scene: `radioray export-mitsuba` at W pixels wide (height by the camera's
# aspect), the Mitsuba reference rendered once into target/mitsuba-references (cached by
# the exported files' hash, ci/mitsuba/render_reference.py), then radioray at the default
# settings (--spp 4 --shadow-rays 16) with --indirect face, patch, paper, vertex, gather, none;
# `face` with 2^22 photons (the best a constant per face and side can do: the photons'
# exact face means); and the path tracer at 16 and 256 spp. Writes DIR/accuracy.csv
# (scene, config, relMSE = mean (x − y)²/(y² + 0.01), SMAPE, FLIP, mean r/g/b as
# test/reference − 1, ms, reference) and DIR/accuracy.md. Not a test: nothing is judged here.
#
# The reference: Mitsuba's `path` integrator, except for a scene with a point light and a
# mirror or glass, whose caustics no path tracer finds: there the particle-tracer composite
# (render_reference.py --light: `ptracer` where the camera first sees a diffuse surface,
# `path` elsewhere), every metric taken over the pixels it holds every path of (its mask:
# where the camera sees a diffuse surface; compare --mask). The `reference` column says which.
set -euo pipefail
cd "$(dirname "$0")/.."
width=96 spp=16384 out=target/accuracy stress=0 scenes=()
while [ $# -gt 0 ]; do
  case $1 in
    --stress) stress=1; shift ;;
    --width) width=$2; shift 2 ;;
    --mitsuba-spp) spp=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
if [ ${#scenes[@]} -eq 0 ]; then
  if [ $stress = 1 ]; then scenes=(scenes/stress/*.toml); else scenes=(builtin scenes/*.toml scenes/paper/*.toml); fi
fi
source ci/lib/peer.sh
peer_setup
mkdir -p "$out"
csv="$out/accuracy.csv"
echo "scene,config,relmse,smape,flip,mean_r,mean_g,mean_b,ms,reference" > "$csv"
for scene in "${scenes[@]}"; do
  [ "$scene" = scenes/cornell.toml ] && continue  # it is the built-in box
  export_scene "$scene" "$width" "$out"
  w=$width
  light=() kind=path
  if [ "$scene" != builtin ] && grep -q '^\[\[point_lights\]\]' "$scene" && grep -Eq '^(mirror|transmission) *=' "$scene"; then
    light=(--light) kind=light
  fi
  answer=$("$python" ci/mitsuba/render_reference.py "$out/$name.mitsuba" --spp "$spp" "${light[@]}")
  ref=$(echo "$answer" | python3 -c 'import json,sys; print(json.load(sys.stdin)["exr"])')
  mask=()
  [ $kind = light ] && mask=(--mask "$(echo "$answer" | python3 -c 'import json,sys; print(json.load(sys.stdin)["mask"])')")
  run() {
    local label=$1; shift
    local started ended
    started=$(date +%s%N)
    "$bin" render "${arg[@]}" --width "$w" --height "$h" --no-cache -q -o "$out/$name.$label.exr" "$@" >/dev/null
    ended=$(date +%s%N)
    echo "$name,$label,$("$compare" "$ref" "$out/$name.$label.exr" "${mask[@]}" | tr ' ' ','),$(( (ended - started) / 1000000 )),$kind" >> "$csv"
  }
  for mode in face patch paper vertex gather none; do
    run "$mode" --spp 4 --shadow-rays 16 --indirect "$mode"
  done
  run face-exact --spp 4 --shadow-rays 16 --indirect face --photons 4194304
  run path16 --method path --spp 16
  run path256 --method path --spp 256
  echo "ci/accuracy.sh: $name done" >&2
done
python3 - "$csv" "$out/accuracy.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
configs = ["face", "patch", "paper", "vertex", "gather", "none", "face-exact", "path16", "path256"]
by = {}
for r in rows:
    by.setdefault(r["scene"], {})[r["config"]] = r
with open(sys.argv[2], "w") as f:
    f.write("| scene | reference | " + " | ".join(configs) + " | face mean (g) | patch mean (g) |\n")
    f.write("|---|---|" + "---:|" * (len(configs) + 2) + "\n")
    for scene, c in by.items():
        cells = [f"{float(c[k]['relmse']):.4f} / {float(c[k]['flip']):.3f}" if k in c else "-" for k in configs]
        means = [f"{float(c[k]['mean_g']) * 100:+.1f} %" if k in c else "-" for k in ("face", "patch")]
        kind = next(iter(c.values()))["reference"]
        f.write(f"| {scene} | {'ptracer (floor)' if kind == 'light' else 'path'} | " + " | ".join(cells + means) + " |\n")
print(open(sys.argv[2]).read())
PY
