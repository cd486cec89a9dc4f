#!/usr/bin/env bash
# Runs one of scripts/mitsuba's tools in its virtualenv (made by setup.sh)
# with DRJIT_LIBLLVM_PATH pointing at libllvm19's libLLVM.so.19.1.
# Usage: scripts/mitsuba/run.sh render scenes/sun-room.gltf out/sun-room.exr --spp 4096
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -lt 1 ] || [ ! -f "$here/$1.py" ]; then
    echo "usage: $0 {gltf_to_mitsuba|render|check_spot|check_masking|glossy|bias_references|compare|timing} [ARGS...]" >&2
    exit 2
fi
if [ ! -x "$here/.venv/bin/python" ]; then
    echo "error: $here/.venv is missing: run scripts/mitsuba/setup.sh first" >&2
    exit 2
fi
if [ -z "${DRJIT_LIBLLVM_PATH:-}" ]; then
    DRJIT_LIBLLVM_PATH=$(dpkg -L libllvm19 2>/dev/null | grep 'libLLVM\.so\.19\.1$' | head -n 1 || true)
    if [ -z "$DRJIT_LIBLLVM_PATH" ]; then
        echo "error: libllvm19 is not installed (run scripts/mitsuba/setup.sh)" >&2
        exit 2
    fi
    export DRJIT_LIBLLVM_PATH
fi
script=$1
shift
exec "$here/.venv/bin/python" "$here/$script.py" "$@"
