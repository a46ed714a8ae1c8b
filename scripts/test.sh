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
out="$(mktemp -d)"
soak=""
trap '[ -n "$soak" ] && kill "$soak" 2>/dev/null; rm -rf "$out"' EXIT
if [ "$#" -eq 0 ]; then
    # The soak (tests/soak.rs: one renderer, 10,000 small frames, a minute or more of
    # mostly one core's work) runs in a process of its own beside the rest: the unit
    # tests, the integration suite (tests/suite.rs, one binary), the doc tests and the
    # examples; its output comes at the end. The suite runs one test at a time:
    # Debian 12's validation layer (1.3.239) looks a handle's layer data up in a map
    # that creating an instance or device writes without a lock
    # (KhronosGroup/Vulkan-ValidationLayers#4391), so a test creating its renderer
    # beside another's Vulkan calls can crash the process (seen once, a SIGSEGV inside
    # the layer). One at a time: 157-172 s for the suite here, against 76 s two at a
    # time (docs/testing.md).
    cargo test --release "${features[@]}" --all-targets --no-run
    cargo test --release "${features[@]}" --test soak >"$out/soak.log" 2>&1 &
    soak=$!
    RUST_TEST_THREADS=1 cargo test --release "${features[@]}" --lib --bins --examples --test suite
else
    cargo test --release "${features[@]}" --all-targets "$@"
fi
cargo test --release "${features[@]}" --doc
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
if [ -n "$soak" ]; then
    echo "waiting for the soak (tests/soak.rs)"
    status=0
    wait "$soak" || status=$?
    soak=""
    cat "$out/soak.log"
    if [ "$status" -ne 0 ]; then
        echo "the soak failed" >&2
        exit 1
    fi
fi
