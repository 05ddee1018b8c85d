#!/usr/bin/env bash
# The render-farm test: starts a single-node Slurm on this machine (cluster.sh), submits a
# 4-tile array and a 3-view array that share one prepared pass-1 cache (submit.sh), waits,
# and checks: every job completed; the merged tiles are the single render's image bit for
# bit; each view is the view rendered alone bit for bit; pass 1 ran once (the prepare job
# saved the cache, every render job's summary says it loaded it). It starts and stops the
# daemons itself and fails, never skips, if they cannot start. ci/test.sh runs it.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=$(realpath "${RADIORAY_BIN:-target/debug/radioray}")
[ -x "$bin" ] || { echo "ci/slurm/test.sh: $bin is missing; build it first (cargo build)" >&2; exit 1; }
work=$(mktemp -d /tmp/radioray-slurm.XXXXXX)
# The daemons stop on every exit; the work folder stays when a check failed (its logs).
cleanup() {
  status=$?
  ci/slurm/cluster.sh stop "$work/cluster" >/dev/null 2>&1 || true
  if [ $status -eq 0 ]; then rm -rf "$work"; else echo "ci/slurm/test.sh: logs kept in $work" >&2; fi
}
trap cleanup EXIT
ci/slurm/cluster.sh start "$work/cluster"
export SLURM_CONF="$work/cluster/slurm.conf"
args=(--spp 1 --shadow-rays 4 --camera-path "$PWD/ci/slurm/walkthrough.toml")
out="$work/out"
mapfile -t jobs < <(RADIORAY="$bin" ci/slurm/submit.sh --cache "$work/cornell.rrcache" --out "$out" --tiles 4 --views 3 -- "${args[@]}")
echo "ci/slurm/test.sh: submitted jobs ${jobs[*]} (prepare, tiles, merge, views)"
[ ${#jobs[@]} -eq 4 ] || { echo "ci/slurm/test.sh: expected 4 job ids" >&2; exit 1; }

deadline=$(( $(date +%s) + 900 ))
while squeue -h -j "$(IFS=,; echo "${jobs[*]}")" 2>/dev/null | grep -q .; do
  if [ "$(date +%s)" -gt "$deadline" ]; then
    echo "ci/slurm/test.sh: jobs still queued after 15 minutes" >&2; squeue >&2; exit 1
  fi
  sleep 2
done
fail=0
for j in "${jobs[@]}"; do
  states=$(scontrol -o show job "$j" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr '\n' ' ')
  echo "ci/slurm/test.sh: job $j: $states"
  if scontrol -o show job "$j" | grep -o 'JobState=[A-Z_]*' | grep -vq 'JobState=COMPLETED'; then fail=1; fi
done
if [ $fail -ne 0 ]; then
  echo "ci/slurm/test.sh: a job did not complete; its logs:" >&2
  tail -n +1 "$out"/logs/* >&2
  exit 1
fi

# Pass 1 ran once: prepare saved the cache, every render loaded it.
grep -q "saved $work/cornell.rrcache" "$out"/logs/radioray-prepare_* || { echo "ci/slurm/test.sh: prepare did not save the cache" >&2; exit 1; }
renders=$(ls "$out"/logs/radioray-tile_* "$out"/logs/radioray-view_* | wc -l)
loaded=$(grep -l "(loaded $work/cornell.rrcache)" "$out"/logs/radioray-tile_* "$out"/logs/radioray-view_* | wc -l)
echo "ci/slurm/test.sh: $loaded of $renders render jobs loaded the prepared pass 1"
[ "$renders" -eq 7 ] && [ "$loaded" -eq 7 ] || { echo "ci/slurm/test.sh: pass 1 did not run once" >&2; exit 1; }

# The merged tiles and every view against renders of their own (no cache, no farm).
"$bin" render --no-cache --view 0 -o "$work/single.exr" -q "${args[@]}" >/dev/null
cmp "$out/merged.exr" "$work/single.exr" || { echo "ci/slurm/test.sh: merged tiles differ from the single render" >&2; exit 1; }
for v in 0 1 2; do
  "$bin" render --no-cache --view "$v" -o "$work/alone_$v.exr" -q "${args[@]}" >/dev/null
  cmp "$out/frame_000$v.exr" "$work/alone_$v.exr" || { echo "ci/slurm/test.sh: view $v from the shared cache differs from view $v alone" >&2; exit 1; }
done
echo "ci/slurm/test.sh: merged tiles == single render and 3 views == views alone, bit for bit; pass 1 ran once"
