#!/usr/bin/env bash
# Error against time, `--indirect adaptive` and `patch` (and our path tracer, `path`) against
# Mitsuba 3 in the same run: the README's convergence tables. Not a test: nothing is judged here.
#
#   ci/adaptive_vs_mitsuba.sh [--width W] [--out DIR] [--budgets "MS ..."] [--spp "N ..."]
#                             [--modes "adaptive patch path"] [SCENE ...]
#   (default: builtin, 96 px, budgets 250 1000 4000 ms, spp 4 16 64, modes adaptive patch;
#   --spp "" leaves out the fixed-spp points)
#
# Per scene: the converged reference (Mitsuba `path`, 16384 spp, cached), Mitsuba at 4, 16,
# 64, 256 and 1024 spp (seed 1, median wall time of 3 runs after its JIT warm-up); radioray
# `adaptive` and `patch` with `--time-budget` at each budget (one run each; the time is the
# GPU time it says it spent: pass 1, its pilot and the render) and at each spp (median of 3
# runs of pass 1 + reduction + pass 2 GPU time, pass 1 run each time). Writes DIR/convergence.csv (scene, method, spp,
# ms, relMSE, FLIP) and prints, for each of our points, Mitsuba's relMSE and FLIP at the
# same time (log-log interpolation of its curve) and the ratios ours / Mitsuba's.
set -euo pipefail
cd "$(dirname "$0")/.."
width=96 out=target/convergence scenes=() budgets="250 1000 4000" spps="4 16 64" modes="adaptive patch"
while [ $# -gt 0 ]; do
  case $1 in
    --width) width=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --budgets) budgets=$2; shift 2 ;;
    --spp) spps=$2; shift 2 ;;
    --modes) modes=$2; shift 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[ ${#scenes[@]} -eq 0 ] && scenes=(builtin)
source ci/lib/peer.sh
peer_setup
mkdir -p "$out"
csv="$out/convergence.csv"
echo "scene,method,spp,ms,relmse,flip" > "$csv"
for scene in "${scenes[@]}"; do
  export_scene "$scene" "$width" "$out"
  field() { python3 -c "import json,sys; print(json.load(sys.stdin)[\"$1\"])"; }
  ref=$("$python" ci/mitsuba/render_reference.py "$out/$name.mitsuba" --spp 16384 | field exr)
  for spp in 4 16 64 256 1024; do
    answer=$("$python" ci/mitsuba/render_reference.py "$out/$name.mitsuba" --spp "$spp" --seed 1 --runs 3)
    exr=$(echo "$answer" | field exr)
    # The timings live in the cache's JSON (the answer of a cached render has none).
    ms=$(python3 -c 'import json,sys; print(1000 * json.load(open(sys.argv[1]))["wall_s"])' "$(echo "$answer" | field json)")
    echo "$name,mitsuba,$spp,$ms,$("$compare" "$ref" "$exr" | awk '{print $1 "," $3}')" >> "$csv"
  done
  for mode in $modes; do
    # `path` is our path tracer; the others are indirect modes of RadioRay.
    how=(--indirect "$mode")
    [ "$mode" = path ] && how=(--method path)
    for budget in $budgets; do
      # --time-budget: the time is what it says it spent (pass 1, its pilot and the render).
      line=$("$bin" render "${arg[@]}" --width "$width" --height "$h" --time-budget "$budget" "${how[@]}" \
        --no-cache -q -o "$out/$name.$mode.b$budget.exr" | grep '^time budget')
      ms=$(echo "$line" | sed -E 's/.*spent ([0-9.]+) ms GPU.*/\1/')
      spp=$(( $(echo "$line" | sed -E 's/.*rendered ([0-9]+) \+ ([0-9]+) spp.*/\1 + \2/') ))
      echo "$name,$mode budget $budget,$spp,$ms,$("$compare" "$ref" "$out/$name.$mode.b$budget.exr" | awk '{print $1 "," $3}')" >> "$csv"
    done
    for spp in $spps; do
      times=()
      for run in 1 2 3; do
        line=$("$bin" render "${arg[@]}" --width "$width" --height "$h" --spp "$spp" "${how[@]}" \
          --no-cache --stats -q -o "$out/$name.$mode.$spp.exr" 2>&1 | grep ' pass 2 rays')
        times+=("$(echo "$line" | python3 -c '
import re, sys
line = sys.stdin.read()
ms = [float(m) for m in re.findall(r"([0-9.]+) ms GPU", line)]
print(sum(ms))')")
      done
      ms=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
      echo "$name,$mode,$spp,$ms,$("$compare" "$ref" "$out/$name.$mode.$spp.exr" | awk '{print $1 "," $3}')" >> "$csv"
    done
  done
  echo "ci/adaptive_vs_mitsuba.sh: $name done" >&2
done
python3 - "$csv" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for scene in dict.fromkeys(r["scene"] for r in rows):
    theirs = sorted((float(r["ms"]), float(r["relmse"]), float(r["flip"])) for r in rows
                    if r["scene"] == scene and r["method"] == "mitsuba")
    def at(t, k):
        # Log-log interpolation of Mitsuba's curve at time t (extrapolated at the ends).
        pts = [(math.log(p[0]), math.log(p[k])) for p in theirs]
        lt = math.log(t)
        i = max(0, min(len(pts) - 2, sum(1 for p in pts if p[0] < lt) - 1))
        (x0, y0), (x1, y1) = pts[i], pts[i + 1]
        return math.exp(y0 + (y1 - y0) * (lt - x0) / (x1 - x0))
    print(f"{scene}: ours against Mitsuba at equal time")
    print("| method | spp | ms | relMSE | FLIP | Mitsuba relMSE | Mitsuba FLIP | relMSE ratio | FLIP ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["scene"] != scene:
            continue
        t, e, f = float(r["ms"]), float(r["relmse"]), float(r["flip"])
        if r["method"] == "mitsuba":
            print(f"| mitsuba | {r['spp']} | {t:.0f} | {e:.5f} | {f:.4f} | | | | |")
            continue
        me, mf = at(t, 1), at(t, 2)
        print(f"| {r['method']} | {r['spp']} | {t:.0f} | {e:.5f} | {f:.4f} | {me:.5f} | {mf:.4f} | {e / me:.2f} | {f / mf:.2f} |")
PY
