#!/usr/bin/env bash
# The wgpu backend against flex on a real Vulkan device: installs Mesa's software rasteriser
# lavapipe (Debian mesa-vulkan-drivers) if no Vulkan device is there, then runs ficl-agent's
# wgpu tests (crates/agent/src/wgpu_checks.rs: forward pass, gradients and one PPO update, each
# compared with flex). The tests print why and pass when no wgpu adapter opens. The first build
# of burn's wgpu backend takes a while (a separate target folder, target-wgpu/, so the default
# build is not invalidated); the tests themselves take seconds on lavapipe.
#
#   bash scripts/wgpu-check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi
CARGO_TARGET_DIR=target-wgpu cargo test --release -p ficl-agent --features wgpu --lib wgpu_checks -- --nocapture
