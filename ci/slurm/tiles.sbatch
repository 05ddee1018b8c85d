#!/usr/bin/env bash
#SBATCH --job-name=radioray-tile
#SBATCH --cpus-per-task=1
# One row tile of one image per array task: sbatch --array=0-(N-1) renders N tiles, task I
# writes OUT/tile_I.exr (its rows and a header saying what it belongs to); the merge job
# (merge.sbatch) puts them together. Every pixel has its own seeds, so the merged image is
# the single render's, bit for bit. Environment: RADIORAY, SCENE, CACHE, RADIORAY_ARGS as
# in prepare.sbatch, and OUT, the folder of the tiles.
set -euo pipefail
# shellcheck disable=SC2086
exec "${RADIORAY:-radioray}" render ${SCENE:+"$SCENE"} --cache "$CACHE" \
  --tile "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" -o "$OUT/tile_$SLURM_ARRAY_TASK_ID.exr" -q ${RADIORAY_ARGS:-}
