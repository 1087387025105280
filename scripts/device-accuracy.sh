#!/bin/bash
# The accuracy report (`vk-denoise accuracy`, default sweep) on the device tool's NVIDIA GPU at
# 1920x1080: the shared Cornell box (camera 0) and DamagedHelmet under royal_esplanade, each against
# our own 4096-spp reference rendered there. Prepare as for scripts/device-bench.sh (.gl/ with the
# loader debs, .devbin/ with target/release/vk-denoise, DamagedHelmet.glb, royal_esplanade_1k.hdr,
# cornell_box.gltf and cornell_box.bin from ../shared), run through the device tool with carry
# [".gl", ".devbin"]; ACCURACY_ARGS (optional) adds options, for example a shorter sweep when
# little device time is left; the reports come back as $OUT/accuracy_h100_{cornell,helmet}_1080.tar.
set -e
# shellcheck source=scripts/device-env.sh
. scripts/device-env.sh
B=.devbin/vk-denoise
R=/tmp/accuracy-reports
mkdir -p "$R"
# Each report, less its reference (a large EXR), in one file as soon as it is done.
report() {
  local name=$1
  shift
  # shellcheck disable=SC2086 # ACCURACY_ARGS is a list of options
  time $B accuracy "$@" --size 1920x1080 ${ACCURACY_ARGS:-} --out "$R/$name"
  tar -C "$R" --exclude='*.exr' -cf "${OUT:-.}/accuracy_h100_$name.tar" "$name"
}
report cornell_1080 .devbin/cornell_box.gltf --camera 0
report helmet_1080 .devbin/DamagedHelmet.glb --envmap .devbin/royal_esplanade_1k.hdr \
  --look-from 0,0,3 --look-at 0,0,0 --fov 45
