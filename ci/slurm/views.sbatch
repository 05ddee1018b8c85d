#!/usr/bin/env bash
#SBATCH --job-name=radioray-view
#SBATCH --cpus-per-task=1
# One view (a walkthrough's frame) per array task: task I renders --view I of the scene's
# views ([camera], then [[cameras]]; or a camera path's, with --camera-path in
# RADIORAY_ARGS) into OUT/frame_####.exr (#### = I, zero-padded), all from the one pass 1
# that prepare.sbatch wrote. Environment: RADIORAY, SCENE, CACHE, RADIORAY_ARGS, OUT.
set -euo pipefail
# shellcheck disable=SC2086
exec "${RADIORAY:-radioray}" render ${SCENE:+"$SCENE"} --cache "$CACHE" \
  --view "$SLURM_ARRAY_TASK_ID" -o "$OUT/frame_####.exr" -q ${RADIORAY_ARGS:-}
