#!/bin/bash
# Denoiser and real-time benchmarks on the device tool's NVIDIA GPU (no cargo there).
# Prepare on the build machine first (both folders are ignored by git, .git/info/exclude):
#   .gl/     the amd64 debs of libvulkan1, libglvnd0, libegl1, libgl1, libglx0, libgles2, libopengl0
#            (`apt-get download` them); the device image has the NVIDIA ICD but no loader
#   .devbin/ target/release/vk-denoise, DamagedHelmet.glb and royal_esplanade_1k.hdr from ../shared
# then run this script through the device tool with carry [".gl", ".devbin"].
set -e
# shellcheck source=scripts/device-env.sh
. scripts/device-env.sh
B=.devbin/vk-denoise
H=".devbin/DamagedHelmet.glb --envmap .devbin/royal_esplanade_1k.hdr"
for size in 1920x1080 2560x1440; do
  for d in reblur relax; do
    $B bench --size $size --spp 4 --cast-rays 4 --realtime-frames 200 --denoiser $d
    # shellcheck disable=SC2086
    $B bench $H --size $size --spp 4 --cast-rays 4 --realtime-frames 200 --denoiser $d
  done
done
# shellcheck disable=SC2086
$B render --frames 16 --size 1920x1080 $H --look-from 0,0,3.5 --look-at 0,0,0 --fov 40 \
  --out "${OUT:-.}/helmet_relax_1080.png"
