#!/usr/bin/env bash
#SBATCH --job-name=radioray-prepare
#SBATCH --cpus-per-task=1
# Pass 1 and the energy reduction of the scene, once, into the cache file every tile and
# view job then reads (a folder all nodes see). The tile and view arrays depend on this job
# (ci/slurm/submit.sh: --dependency=afterok). Environment (sbatch --export):
#   RADIORAY       the radioray binary (default: radioray on PATH)
#   SCENE          the scene file (empty: the built-in Cornell box)
#   CACHE          the pass-1 cache file to write
#   RADIORAY_ARGS  options every job of the render shares (pass-1 settings must be the same
#                  in every job, or the renders will not find the cache)
set -euo pipefail
# shellcheck disable=SC2086
exec "${RADIORAY:-radioray}" prepare ${SCENE:+"$SCENE"} --cache "$CACHE" -q ${RADIORAY_ARGS:-}
