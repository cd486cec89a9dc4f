#!/usr/bin/env bash
# Renders every committed config under configs/ and prints the sha256 of
# each EXR, so a refactoring can show that every image is bit-identical:
#
#   scripts/hash-configs.sh > before.txt    # on the old commit
#   scripts/hash-configs.sh > after.txt     # on the new one
#   diff before.txt after.txt               # no output: identical
#
# Configs that take long at their own settings render at 64×48 (the same
# overrides every time, listed in the output); the small ones, the
# regression cases and the batch demo at their own settings (the batch at
# 64×48). Uses $SECONDLIGHT if set, else target/release/secondlight (build
# it first: cargo build --release -p secondlight). Images go to $OUT
# (default out/hash-configs); the configs' PNG and report still go where
# they say.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${SECONDLIGHT:-target/release/secondlight}
OUT=${OUT:-out/hash-configs}
SMALL=(--set image.width=64 --set image.height=48)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
[ -x "$BIN" ] || { echo "no binary at $BIN: cargo build --release -p secondlight" >&2; exit 1; }

render() { # name config overrides...
    local name=$1 config=$2
    shift 2
    "$BIN" render "$config" "$@" --set "output.exr=$OUT/$name.exr" >/dev/null 2>"$OUT/$name.log" ||
        { echo "render of $config failed" >&2; exit 1; }
    printf '%s  %-40s %s\n' "$(sha256sum "$OUT/$name.exr" | cut -c1-64)" "$config" "${*:-(own settings)}"
}

for c in configs/cornell-box.toml configs/cornell-box-path.toml configs/regress/*.toml; do
    render "$(basename "$(dirname "$c")")-$(basename "$c" .toml)" "$c"
done
for c in configs/spotlight-room.toml configs/spotlight-room-traditional.toml configs/spotlight-room-path.toml \
    configs/spotlight-room-cache.toml configs/sun-room.toml configs/sun-room-path.toml; do
    render "small-$(basename "$c" .toml)" "$c" "${SMALL[@]}"
done
rm -f out/batch-demo/*.exr
"$BIN" batch configs/batch-demo "${SMALL[@]}" >/dev/null 2>&1 || { echo "batch failed" >&2; exit 1; }
for e in out/batch-demo/*.exr; do
    printf '%s  %-40s %s\n' "$(sha256sum "$e" | cut -c1-64)" "batch configs/batch-demo → $e" "${SMALL[*]}"
done
