#!/bin/bash
# Runs one frame on Kubernetes: pass 1, the tiles as an Indexed Job, then
# assemble, each Job created only after the one before completed.
#   RUN=/data/runs/frame-0001 docs/farm/k8s/run.sh
# RUN is the frame's directory on the shared volume (it overrides the
# manifests' RUN). Job names are generated (sl-tiles-x7k2q), so a second
# frame runs beside the first. After a failure, run it again with the same
# RUN: tiles already written are skipped.
set -euo pipefail
: "${RUN:?set RUN to the directory of the frame on the volume, e.g. /data/runs/frame-0001}"
here=$(cd "$(dirname "$0")" && pwd)

# Creates the Job of manifest $1 for this frame; prints its name (job/…).
create() {
  kubectl set env --local -f "$here/$1" RUN="$RUN" -o yaml | kubectl create -f - -o name
}

# Waits until Job $1 is Complete (status 0) or Failed (status 1), at most
# $2 seconds: `kubectl wait --for=condition=complete` alone would wait out
# its whole timeout on a Job that failed.
wait_job() {
  local end=$((SECONDS + $2)) conditions
  while ((SECONDS < end)); do
    conditions=$(kubectl get "$1" -o jsonpath='{range .status.conditions[?(@.status=="True")]}{.type}{" "}{end}')
    case " $conditions " in
      *" Complete "*) echo "$1 complete" && return 0 ;;
      *" Failed "*) echo "$1 failed: see kubectl describe $1 and kubectl logs $1" >&2 && return 1 ;;
    esac
    sleep "${POLL_SECONDS:-10}"
  done
  echo "$1 has not finished after $2 s" >&2
  return 1
}

photons=$(create sl-photons.yaml)
wait_job "$photons" 7200
tiles=$(create sl-tiles.yaml)
wait_job "$tiles" 43200
assemble=$(create sl-assemble.yaml)
wait_job "$assemble" 3600
