#!/usr/bin/env bash
# Installs what is needed (Debian 12, as root) and runs the whole test suite on
# lavapipe with the validation layer (and its synchronization validation) on.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
export PATH="$HOME/.cargo/bin:$PATH"
# Tests run on Mesa's CPU driver unless LIGHTSUM_DEVICE names another device.
export LIGHTSUM_DEVICE="${LIGHTSUM_DEVICE:-llvmpipe}"
cargo test --release --all-targets "$@"
cargo test --release --doc
