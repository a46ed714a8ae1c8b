#!/usr/bin/env bash
# Installs what is needed (Debian 12, as root), builds lightsum and renders the
# built-in default scene to lightsum.png (extra arguments go to `lightsum render`).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
export PATH="$HOME/.cargo/bin:$PATH"
# LIGHTSUM_SHADERC_FROM_SOURCE=1: build glslang from source instead of linking Debian's.
features=()
if [ "${LIGHTSUM_SHADERC_FROM_SOURCE:-0}" = 1 ]; then
    features=(--features shaderc-from-source)
fi
cargo run --release "${features[@]}" -- render "$@"
