#!/usr/bin/env bash
# Installs what scripts/mitsuba needs (a developer's tool; CI does not run
# it): Debian's libllvm19, which Mitsuba's LLVM variants (llvm_ad_rgb) load
# through DRJIT_LIBLLVM_PATH, and a virtualenv scripts/mitsuba/.venv with
# requirements.txt. Run it once; then use scripts/mitsuba/run.sh.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if ! dpkg -s libllvm19 >/dev/null 2>&1; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo=sudo
    $sudo apt-get update
    $sudo apt-get install -y libllvm19
fi
python3 -m venv "$here/.venv"
"$here/.venv/bin/pip" install --quiet -r "$here/requirements.txt"
echo "ready: scripts/mitsuba/run.sh SCRIPT [ARGS...] (SCRIPT: gltf_to_mitsuba, render, check_spot, bias_references, compare)"
