#!/usr/bin/env bash
# Installs what is needed (Debian 12, as root), builds lightsum and renders the
# built-in default scene to lightsum.png (extra arguments go to `lightsum render`).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
export PATH="$HOME/.cargo/bin:$PATH"
cargo run --release -- render "$@"
