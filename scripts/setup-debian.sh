#!/usr/bin/env bash
# Installs what vk-denoise needs on Debian 12 (bookworm) when it is missing:
# Mesa lavapipe 25 from bookworm-backports (ray queries and ray-tracing pipelines;
# bookworm's own Mesa 22 has neither), glslc, the Khronos validation layer and the
# Vulkan loader, and Xvfb with the X libraries the viewer test needs. Idempotent: does
# nothing when everything is already present.
set -euo pipefail

if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo is missing; install Rust first (https://rustup.rs), then re-run" >&2
  exit 1
fi
# scripts/lint.sh needs clippy and rustfmt; rustup installs them where missing.
if command -v rustup >/dev/null 2>&1; then
  cargo clippy --version >/dev/null 2>&1 || rustup component add clippy
  cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt
fi

need=()
lvp_ok() {
  # lavapipe from Mesa >= 24 exposes VK_KHR_ray_query
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge 24
}
command -v glslc >/dev/null 2>&1 || need+=(glslc)
dpkg-query -W -f='${Status}' vulkan-validationlayers 2>/dev/null | grep -q "ok installed" || need+=(vulkan-validationlayers)
dpkg-query -W -f='${Status}' libvulkan1 2>/dev/null | grep -q "ok installed" || need+=(libvulkan1)
dpkg-query -W -f='${Status}' libvulkan-dev 2>/dev/null | grep -q "ok installed" || need+=(libvulkan-dev)
command -v vulkaninfo >/dev/null 2>&1 || need+=(vulkan-tools)
# The viewer test runs the window under Xvfb; winit loads these X libraries at run time.
command -v Xvfb >/dev/null 2>&1 || need+=(xvfb)
for lib in libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6 libx11-xcb1; do
  dpkg-query -W -f='${Status}' "$lib" 2>/dev/null | grep -q "ok installed" || need+=("$lib")
done

if lvp_ok && [ ${#need[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive

if ! lvp_ok; then
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
  fi
fi
$SUDO apt-get update -qq
if ! lvp_ok; then
  $SUDO apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers
fi
if [ ${#need[@]} -gt 0 ]; then
  $SUDO apt-get install -y -qq "${need[@]}"
fi
