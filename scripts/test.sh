#!/usr/bin/env bash
# Installs what is needed (Debian 12, as root) and runs the whole test suite on
# lavapipe with the validation layer (and its synchronization validation) on, then
# runs every example, validated, and fails on any validation message.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
export PATH="$HOME/.cargo/bin:$PATH"
# LIGHTSUM_SHADERC_FROM_SOURCE=1: build glslang from source instead of linking Debian's.
features=()
if [ "${LIGHTSUM_SHADERC_FROM_SOURCE:-0}" = 1 ]; then
    features=(--features shaderc-from-source)
fi
# Tests run on Mesa's CPU driver unless LIGHTSUM_DEVICE names another device.
export LIGHTSUM_DEVICE="${LIGHTSUM_DEVICE:-llvmpipe}"
cargo test --release "${features[@]}" --all-targets "$@"
cargo test --release "${features[@]}" --doc

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
run_example() {
    local name="$1"
    shift
    echo "example $name $*"
    if ! LIGHTSUM_VALIDATION=sync cargo run --release "${features[@]}" --quiet --example "$name" -- "$@" \
        2>"$out/$name.stderr"; then
        cat "$out/$name.stderr"
        echo "example $name failed" >&2
        exit 1
    fi
    if grep -q "validation" "$out/$name.stderr"; then
        cat "$out/$name.stderr"
        echo "example $name: validation messages" >&2
        exit 1
    fi
}
run_example minimal "$out/minimal.png" 160 90
run_example custom_scene "$out/custom_scene.png" 160 90
run_example animation "$out/frames" 500 3 160 90
run_example embed_ash "$out/embedded.png"
run_example model_cost 64 32 1
for png in minimal.png custom_scene.png frames/frame_0002.png embedded.png; do
    test -s "$out/$png" || { echo "example output $png is missing" >&2; exit 1; }
done
