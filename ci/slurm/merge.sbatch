#!/usr/bin/env bash
#SBATCH --job-name=radioray-merge
#SBATCH --cpus-per-task=1
# Puts OUT/tile_*.exr together into OUT/merged.exr once the tile array is done
# (--dependency=afterok on it). radioray merge refuses tiles of other renders and names
# any that are missing. Environment: RADIORAY, OUT.
set -euo pipefail
exec "${RADIORAY:-radioray}" merge -o "$OUT/merged.exr" "$OUT"/tile_*.exr
