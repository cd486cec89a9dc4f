#!/bin/bash
# The Slurm recipe of docs/farm.md on a real one-node Slurm (munged,
# slurmctld, slurmd on localhost, state under a temporary directory).
#
#   tests/farm/slurm.sh PATH/TO/secondlight
#
# 1. Submits docs/farm/slurm/submit.sh (pass 1, 3 tiles as a job array,
#    assemble) for a 64×48 render and `cmp`s the assembled EXR and PNG with
#    a one-process render of the same config.
# 2. Submits a frame whose tile 1 cannot write its EXR (a directory stands
#    in its place), checks that tile 1 FAILED and the assemble job was
#    CANCELLED (not left pending forever), removes the obstacle, runs
#    docs/farm/slurm/rerun.sh and `cmp`s the result again.
#
# Installs Debian's slurm-wlm and munge when missing (root and apt-get
# needed); where they cannot be had it prints SKIP and why, and exits 0.
# Every daemon it started is stopped and the directory removed on exit;
# the whole run is bounded by FARM_TIMEOUT seconds (default 600).
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
sl=$(realpath "${1:?usage: tests/farm/slurm.sh PATH/TO/secondlight}")
[ -x "$sl" ] || { echo "slurm.sh: $sl is not an executable; build it with cargo build --bin secondlight" >&2; exit 1; }
deadline=$((SECONDS + ${FARM_TIMEOUT:-600}))
start=$SECONDS

skip() {
  echo "SKIP farm/slurm: $*"
  exit 0
}

install_slurm() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null \
    && command -v mungekey >/dev/null && return 0
  [ "$(id -u)" = 0 ] || skip "slurm-wlm and munge are not installed and this is not root (apt-get install slurm-wlm munge)"
  command -v apt-get >/dev/null || skip "slurm-wlm and munge are not installed and there is no apt-get"
  echo "installing slurm-wlm and munge with apt-get"
  timeout 600 apt-get update -qq >/dev/null 2>&1 || skip "apt-get update failed (no package registry?)"
  DEBIAN_FRONTEND=noninteractive timeout 900 apt-get install -y -qq --no-install-recommends slurm-wlm munge \
    >/dev/null 2>&1 || skip "apt-get install slurm-wlm munge failed"
}
install_slurm

dir=$(mktemp -d /tmp/sl-farm-slurm.XXXXXX)
chmod 711 "$dir"
cleanup() {
  local rc=$?
  [ -n "${SLURM_CONF:-}" ] && scancel --quiet --user=root 2>/dev/null || true
  local pids=() file
  for file in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [ -f "$file" ] && pids+=("$(cat "$file")")
  done
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  if [ "$rc" != 0 ]; then
    echo "--- farm/slurm failed; daemon logs:" >&2
    tail -n 20 "$dir"/*.log "$dir"/run*/logs/*.log 2>/dev/null >&2 || true
  fi
  rm -rf "$dir"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

fail() {
  echo "FAIL farm/slurm: $*" >&2
  exit 1
}

# A free port pair on loopback for slurmctld and slurmd.
port=$((20000 + RANDOM % 20000))

start_daemons() {
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool"
  chmod 711 "$dir/munge"
  mungekey -c -k "$dir/munge/munge.key"
  munged -f --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.sock" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge.log" --seed-file="$dir/munge/munged.seed"
  cat >"$dir/slurm.conf" <<EOF
ClusterName=secondlight-test
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.sock
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=4000 State=UNKNOWN
PartitionName=main Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF="$dir/slurm.conf"
  slurmctld
  slurmd -N localhost
  for _ in $(seq 60); do
    [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && return 0
    sleep 1
  done
  fail "the node did not come up idle within 60 s (sinfo: $(sinfo -h 2>&1))"
}

# Waits until none of the jobs $@ is pending or running.
wait_jobs() {
  local ids
  ids=$(IFS=,; echo "$*")
  while [ -n "$(squeue -h -j "$ids" 2>/dev/null)" ]; do
    ((SECONDS < deadline)) || fail "jobs $ids still queued at the time limit: $(squeue -j "$ids")"
    sleep 1
  done
}

# "JOB[_TASK] STATE EXIT" for every task of job $1.
states() {
  scontrol -o show job "$1" | while read -r line; do
    local id task state exit
    id=$(grep -oE 'ArrayJobId=[0-9]+' <<<"$line" | cut -d= -f2 || grep -oE '^JobId=[0-9]+' <<<"$line" | cut -d= -f2)
    task=$(grep -oE 'ArrayTaskId=[0-9]+' <<<"$line" | cut -d= -f2 || true)
    state=$(grep -oE 'JobState=[A-Z_]+' <<<"$line" | cut -d= -f2)
    exit=$(grep -oE ' ExitCode=[0-9:]+' <<<"$line" | cut -d= -f2)
    echo "$id${task:+_$task} $(grep -oE 'JobName=[^ ]+' <<<"$line" | cut -d= -f2) $state exit $exit"
  done | sort -t_ -k2n
}

# Submits a frame to RUN=$1; sets photons, tiles, assemble to the job ids.
submit() {
  local out
  out=$(CONFIG="$dir/config.toml" RUN="$1" TILES=3 CPUS=1 MEM=1G TIME=00:10:00 SECONDLIGHT="$sl" \
    "$root/docs/farm/slurm/submit.sh")
  echo "submitted: $out"
  read -r _ photons _ tiles _ assemble <<<"$out"
}

same() {
  cmp "$1" "$2" || fail "$1 differs from the one-process render $2"
  echo "identical: $(basename "$1") = one-process $(basename "$2") ($(stat -c %s "$1") bytes)"
}

start_daemons
echo "slurm $(sinfo -V | cut -d' ' -f2) up: node localhost, 2 CPUs ($((SECONDS - start)) s)"

cat >"$dir/config.toml" <<EOF
scene = "$root/scenes/spotlight-room.gltf"
seed = 7
[image]
width = 64
height = 48
spp = 2
[photons]
global = 20000
[gather]
stratified = 8
explicit = 16
EOF
"$sl" render "$dir/config.toml" --set output.exr="$dir/full.exr" --set output.png="$dir/full.png" 2>/dev/null

# 1. The recipe as the docs give it.
submit "$dir/run1"
wait_jobs "$photons" "$tiles" "$assemble"
states "$photons"
states "$tiles"
states "$assemble"
for job in "$photons" "$tiles" "$assemble"; do
  states "$job" | grep -qv COMPLETED && fail "job $job did not complete: $(states "$job")"
done
same "$dir/run1/frame.exr" "$dir/full.exr"
same "$dir/run1/frame.png" "$dir/full.png"
grep -q '"tiles"' "$dir/run1/frame.json" || fail "the merged report $dir/run1/frame.json lists no tiles"

# 2. Tile 1 fails (a directory stands where its EXR goes); the assemble job
# must be cancelled, and rerun.sh must bring the frame to the same image.
mkdir -p "$dir/run2/frame.tile-1-of-3.exr"
submit "$dir/run2"
wait_jobs "$photons" "$tiles" "$assemble"
states "$tiles"
states "$assemble"
states "$tiles" | grep -q "_1 sl-tiles FAILED" || fail "tile 1 did not fail: $(states "$tiles")"
[ "$(states "$tiles" | grep -c COMPLETED)" = 2 ] || fail "tiles 0 and 2 did not complete: $(states "$tiles")"
states "$assemble" | grep -q CANCELLED || fail "assemble was not cancelled: $(states "$assemble")"
[ -e "$dir/run2/frame.exr" ] && fail "a frame was assembled although tile 1 failed"
rmdir "$dir/run2/frame.tile-1-of-3.exr"
out=$("$root/docs/farm/slurm/rerun.sh" "$dir/run2")
echo "rerun.sh: $(tr '\n' ' ' <<<"$out")"
retiles=$(grep -oE '^tiles [0-9,]+: [0-9]+' <<<"$out" | awk '{print $3}')
reassemble=$(grep -oE '^assemble [0-9]+' <<<"$out" | awk '{print $2}')
grep -q '^tiles 1: ' <<<"$out" || fail "rerun.sh should re-render exactly tile 1: $out"
wait_jobs "$retiles" "$reassemble"
states "$retiles"
states "$reassemble"
for job in "$retiles" "$reassemble"; do
  states "$job" | grep -qv COMPLETED && fail "job $job did not complete: $(states "$job")"
done
same "$dir/run2/frame.exr" "$dir/full.exr"
echo "PASS farm/slurm in $((SECONDS - start)) s"
