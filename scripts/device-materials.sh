#!/bin/bash
# Issue 13 on the device tool's NVIDIA GPU (no cargo there): the README's
# renders of Khronos' TransmissionTest and ToyCar, and the specialisation
# benchmark (scripts/bench-features.sh). Prepare on the build machine first:
#   .gl/      as for scripts/device-bench.sh
#   .devbin/  target/release/vk-denoise, and shared/scenes/{DamagedHelmet,ToyCar,TransmissionTest}
#             and shared/envmaps/royal_esplanade_1k.hdr copied from ../shared
# then run it through the device tool with carry [".gl", ".devbin"].
set -e
# shellcheck source=scripts/device-env.sh
. scripts/device-env.sh
B=.devbin/vk-denoise
S=.devbin/shared
E="--envmap $S/envmaps/royal_esplanade_1k.hdr"
O=${OUT:-.}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader || true
# shellcheck disable=SC2086
$B render $S/scenes/TransmissionTest/TransmissionTest.glb $E --mode reference --spp 1024 \
  --size 768x432 --out "$O/transmission_test.png"
# shellcheck disable=SC2086
$B render $S/scenes/ToyCar/ToyCar.gltf $E --camera 1 --mode reference --spp 1024 \
  --size 768x432 --out "$O/toy_car.png"
BIN=$B SHARED=$S SIZE=1920x1080 SPP=16 FRAMES=100 bash scripts/bench-features.sh
