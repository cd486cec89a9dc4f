#!/bin/bash
# The farm recipes of docs/farm.md end to end: the Kubernetes manifests run
# locally (k8s.py), then the Slurm scripts on a real one-node Slurm
# (slurm.sh). Run by `cargo xtask farm` and by .ci/run.
#   tests/farm/run.sh PATH/TO/secondlight
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sl="${1:?usage: tests/farm/run.sh PATH/TO/secondlight}"
passed=0 failed=0 skipped=0
log=$(mktemp)
trap 'rm -f "$log"' EXIT

tally() { # name, exit status, output
  if [ "$2" != 0 ]; then
    failed=$((failed + 1))
  elif grep -q '^SKIP' <<<"$3"; then
    skipped=$((skipped + 1))
  else
    passed=$((passed + 1))
  fi
}

if ! python3 -c 'import yaml' 2>/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-yaml) >/dev/null 2>&1
fi
if python3 -c 'import yaml' 2>/dev/null; then
  python3 "$here/k8s.py" "$sl" 2>&1 | tee "$log"
  tally k8s "${PIPESTATUS[0]}" "$(cat "$log")"
else
  echo "SKIP farm/k8s: python3 with PyYAML is not available (apt-get install python3-yaml)"
  skipped=$((skipped + 1))
fi
bash "$here/slurm.sh" "$sl" 2>&1 | tee "$log"
tally slurm "${PIPESTATUS[0]}" "$(cat "$log")"
echo "farm: $passed passed, $failed failed, $skipped skipped"
[ "$failed" = 0 ]
