#!/usr/bin/env bash
# Installs what lightsum needs on Debian 12 (run as root). Idempotent: packages
# already present are skipped, and a Rust toolchain already on PATH is kept.
#   - Vulkan loader, lavapipe (Mesa's CPU Vulkan driver), validation layers, vulkaninfo
#   - Debian's shaderc, glslang and SPIRV-Tools (libshaderc-dev, glslang-dev,
#     spirv-tools), which build.rs links to compile the shaders in seconds; g++ for its
#     C++ runtime
#   - with LIGHTSUM_SHADERC_FROM_SOURCE=1, cmake, python3 and git instead, for cargo's
#     `--features shaderc-from-source` build of glslang (about 7 minutes on 2 cores)
set -euo pipefail

packages=(
  libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  g++ pkg-config ca-certificates curl
)
if [ "${LIGHTSUM_SHADERC_FROM_SOURCE:-0}" = 1 ]; then
  packages+=(cmake python3 git)
else
  packages+=(libshaderc-dev glslang-dev spirv-tools)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "install-deps: need root to install: ${missing[*]}" >&2
    exit 1
  fi
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if ! command -v cargo >/dev/null 2>&1; then
  if [ -x "$HOME/.cargo/bin/cargo" ]; then
    :
  else
    echo "install-deps: installing a Rust toolchain with rustup"
    curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal -c rustfmt,clippy
  fi
fi
echo "install-deps: ok"
