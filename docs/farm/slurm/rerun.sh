#!/bin/bash
# Re-renders the tiles of a frame that have no tile EXR (a failed or
# cancelled task) and submits a new assemble job that waits for them:
#   docs/farm/slurm/rerun.sh /shared/renders/frame-0001
# The old assemble job was cancelled when its dependency failed, so no
# stale job waits on the dead array.
set -euo pipefail
run="${1:?usage: rerun.sh RUN (the directory submit.sh was given)}"
# shellcheck source=/dev/null
source "$run/farm.env"
export CONFIG RUN TILES CPUS MEM TIME SECONDLIGHT
here=$(cd "$(dirname "$0")" && pwd)
[ -f "$RUN/pass1.slp" ] || { echo "$RUN/pass1.slp is missing: pass 1 failed; submit the frame again (submit.sh)" >&2; exit 1; }
missing=()
for ((i = 0; i < TILES; i++)); do
  [ -f "$RUN/frame.tile-$i-of-$TILES.exr" ] || missing+=("$i")
done
# shellcheck disable=SC2086 # SBATCH_FLAGS is a list of flags
sb() { sbatch --parsable --export=ALL --mem="$MEM" --time="$TIME" ${SBATCH_FLAGS:-} "$@"; }
dep=()
if ((${#missing[@]})); then
  list=$(IFS=,; echo "${missing[*]}")
  t=$(sb --job-name=sl-tiles --cpus-per-task="$CPUS" --array="$list" \
    --output="$RUN/logs/tile-%a.log" "$here/tiles.sbatch")
  dep=(--dependency="afterok:$t" --kill-on-invalid-dep=yes)
  echo "tiles $list: $t"
fi
a=$(sb --job-name=sl-assemble --cpus-per-task=1 "${dep[@]}" \
  --output="$RUN/logs/assemble.log" "$here/assemble.sbatch")
echo "assemble $a"
