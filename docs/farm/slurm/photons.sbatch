#!/bin/bash
# Pass 1 of a frame, once: the photon file every tile reads (submit.sh).
set -euo pipefail
: "${CONFIG:?}" "${RUN:?}" "${SECONDLIGHT:?}"
exec "$SECONDLIGHT" photons "$CONFIG" --out "$RUN/pass1.slp" \
  --set threads="${SLURM_CPUS_PER_TASK:-0}"
