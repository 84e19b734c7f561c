#!/usr/bin/env bash
# The GPU device (`device = "wgpu"`) end to end: builds sisl-nets with burn's wgpu backend into its own
# target dir and trains the small skill model on it (nets' `loss_decreases_on_the_wgpu_device`).
# Without a GPU it runs on Mesa's software Vulkan (lavapipe), installed from Debian if apt is there.
# Not part of CI: it builds the wgpu stack (32 min on a 2-core machine, the install included; the
# test itself 310 s on lavapipe). Usage: scripts/wgpu-check.sh [TARGET_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:-target/wgpu}
if ! ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1; then
  if command -v apt-get >/dev/null; then
    echo "wgpu-check: no Vulkan driver found; installing Mesa's (lavapipe, a CPU Vulkan) with apt-get"
    apt-get install -y -q mesa-vulkan-drivers >/dev/null
  else
    echo "wgpu-check: no Vulkan driver and no apt-get: install your GPU's Vulkan driver" >&2
    exit 2
  fi
fi
CARGO_TARGET_DIR=$target cargo test --release --features wgpu -p sisl-nets --lib -- --exact skill::tests::loss_decreases_on_the_wgpu_device
