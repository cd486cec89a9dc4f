#!/bin/bash
# One tile of a frame: array task I renders tile I of TILES (submit.sh).
set -euo pipefail
: "${CONFIG:?}" "${RUN:?}" "${SECONDLIGHT:?}"
# The frame's tile count is TILES; SLURM_ARRAY_TASK_COUNT is only right for
# the first, full array (a re-run of two tiles is an array of two tasks).
tiles="${TILES:-$SLURM_ARRAY_TASK_COUNT}"
exec "$SECONDLIGHT" render "$CONFIG" \
  --tile "$SLURM_ARRAY_TASK_ID/$tiles" \
  --set photons.load="$RUN/pass1.slp" \
  --set threads="${SLURM_CPUS_PER_TASK:-0}" \
  --set output.exr="$RUN/frame.exr" \
  --set output.report="$RUN/frame.json"
