#!/usr/bin/env bash
# Submits a render to Slurm: one prepare job (pass 1 into a shared cache), then, depending
# on it, an array of TILES tile jobs and a merge job after them, and/or an array of VIEWS
# view jobs. Prints the job ids, one per line: prepare, tiles, merge, views.
#
#   ci/slurm/submit.sh [--scene FILE] --cache FILE --out DIR [--tiles N] [--views M] [-- radioray options]
#
# The cache and the output folder must be on storage every node sees. Options after `--`
# go to every job (prepare included: pass-1 settings must match), e.g.
#   ci/slurm/submit.sh --scene scenes/paper/fig4_mirrors.toml --cache /shared/fig4.rrcache \
#     --out /shared/fig4 --tiles 16 -- --width 1920 --height 1080
# sbatch options for every job (partition, account, time) come from SBATCH_* variables.
set -euo pipefail
here=$(dirname "$0")
scene="" cache="" out="" tiles=0 views=0
while [ $# -gt 0 ]; do
  case $1 in
    --scene) scene=$2; shift 2 ;;
    --cache) cache=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --tiles) tiles=$2; shift 2 ;;
    --views) views=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "ci/slurm/submit.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$cache" ] && [ -n "$out" ] || { echo "ci/slurm/submit.sh: --cache FILE and --out DIR are required" >&2; exit 2; }
[ "$tiles" -gt 0 ] || [ "$views" -gt 0 ] || { echo "ci/slurm/submit.sh: give --tiles N and/or --views M" >&2; exit 2; }
mkdir -p "$out/logs"
export SCENE="$scene" CACHE="$cache" OUT="$out" RADIORAY="${RADIORAY:-radioray}" RADIORAY_ARGS="$*"
logs="$out/logs/%x_%A_%a.out"
prepare=$(sbatch --parsable --export=ALL -o "$logs" "$here/prepare.sbatch")
echo "$prepare"
if [ "$tiles" -gt 0 ]; then
  tile_job=$(sbatch --parsable --export=ALL -o "$logs" --dependency="afterok:$prepare" --array="0-$((tiles - 1))" "$here/tiles.sbatch")
  echo "$tile_job"
  sbatch --parsable --export=ALL -o "$logs" --dependency="afterok:$tile_job" "$here/merge.sbatch"
fi
if [ "$views" -gt 0 ]; then
  sbatch --parsable --export=ALL -o "$logs" --dependency="afterok:$prepare" --array="0-$((views - 1))" "$here/views.sbatch"
fi
