#!/bin/bash
# Submits one frame to Slurm: pass 1, TILES tiles as a job array, assemble.
#   CONFIG=/shared/configs/spotlight-room.toml RUN=/shared/renders/frame-0001 \
#     docs/farm/slurm/submit.sh
# Optional: TILES (8), CPUS per task (8), MEM per task (8G), TIME per task
# (02:00:00), SECONDLIGHT (/shared/bin/secondlight), SBATCH_FLAGS (e.g.
# "--partition=render"). RUN is this frame's own directory: a second frame
# gets another RUN and runs beside the first.
set -euo pipefail
: "${CONFIG:?set CONFIG to the render config}" "${RUN:?set RUN to the directory of this frame}"
export CONFIG RUN TILES="${TILES:-8}" CPUS="${CPUS:-8}" MEM="${MEM:-8G}" TIME="${TIME:-02:00:00}"
export SECONDLIGHT="${SECONDLIGHT:-/shared/bin/secondlight}"
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$RUN/logs"
# What rerun.sh needs to resubmit tiles of this frame.
declare -p CONFIG RUN TILES CPUS MEM TIME SECONDLIGHT >"$RUN/farm.env"
# Resources and log paths are given here, not as #SBATCH lines: those
# cannot expand $RUN or $TILES. --kill-on-invalid-dep cancels a job whose
# dependency failed instead of leaving it pending (DependencyNeverSatisfied).
# shellcheck disable=SC2086 # SBATCH_FLAGS is a list of flags
sb() { sbatch --parsable --export=ALL --mem="$MEM" --time="$TIME" ${SBATCH_FLAGS:-} "$@"; }
p=$(sb --job-name=sl-photons --cpus-per-task="$CPUS" --output="$RUN/logs/photons.log" \
  "$here/photons.sbatch")
t=$(sb --job-name=sl-tiles --cpus-per-task="$CPUS" --array="0-$((TILES - 1))" \
  --dependency="afterok:$p" --kill-on-invalid-dep=yes --output="$RUN/logs/tile-%a.log" \
  "$here/tiles.sbatch")
a=$(sb --job-name=sl-assemble --cpus-per-task=1 --dependency="afterok:$t" \
  --kill-on-invalid-dep=yes --output="$RUN/logs/assemble.log" "$here/assemble.sbatch")
echo "photons $p tiles $t assemble $a"
