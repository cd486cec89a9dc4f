#!/bin/bash
# Assembles a frame's tiles into frame.exr, frame.png and frame.json (the
# tiles' reports merged), after every tile succeeded (submit.sh, rerun.sh).
set -euo pipefail
: "${RUN:?}" "${TILES:?}" "${SECONDLIGHT:?}"
tiles=()
for ((i = 0; i < TILES; i++)); do tiles+=("$RUN/frame.tile-$i-of-$TILES.exr"); done
exec "$SECONDLIGHT" assemble "${tiles[@]}" \
  --out "$RUN/frame.exr" --png "$RUN/frame.png" --report "$RUN/frame.json"
