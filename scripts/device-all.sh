#!/bin/bash
# Everything still to be measured on the device tool's NVIDIA GPU, in one call, most wanted first, each
# part's log written as soon as it is done: the denoisers on real content at 1080p
# (scripts/device-denoisers.sh, its reports as tar files), issue 15's profile (bench --profile, pipeline backend,
# 1080p, Cornell box and DamagedHelmet), issue 16's denoiser times and memory (scripts/device-bench.sh's
# loop), issue 13's renders and specialisation benchmark (scripts/device-materials.sh).
# Prepare .gl/ and .devbin/ as scripts/device-bench.sh and scripts/device-materials.sh say
# (.devbin/vk-denoise, .devbin/DamagedHelmet.glb, .devbin/royal_esplanade_1k.hdr, .devbin/shared/...),
# then run `bash scripts/device-all.sh [PART...]` through the device tool with carry [".gl", ".devbin"].
# PARTs: accuracy, profile, bench, materials (all four, in that order, when none is named), so that a
# call that must stay under the tool's 10-minute limit can run a few of them.
# shellcheck source=scripts/device-env.sh
. scripts/device-env.sh
B=.devbin/vk-denoise
H=".devbin/DamagedHelmet.glb --envmap .devbin/royal_esplanade_1k.hdr --look-from 0,0,3.5 --look-at 0,0,0 --fov 40"
O=${OUT:-/tmp}
PARTS=${*:-accuracy profile bench materials}
want() { [[ " $PARTS " == *" $1 "* ]]; }
want accuracy && timeout 330 bash scripts/device-denoisers.sh helmet 2>&1 | tee "$O/denoisers-accuracy.log"
step() {
  local t=$1
  shift
  echo "=== $*"
  timeout "$t" "$@" 2>&1
  echo "=== rc $?"
}
want profile && {
  nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader
  step 30 $B devices
  step 60 $B bench --profile --backend pipeline --size 1920x1080 --spp 16 --cast-rays 4 --realtime-frames 100
  # shellcheck disable=SC2086
  step 60 $B bench --profile --backend pipeline $H --size 1920x1080 --spp 16 --cast-rays 4 --realtime-frames 100
} | tee "$O/profile.log"
want bench && {
  for size in 1920x1080 2560x1440; do
    for d in reblur relax; do
      step 60 $B bench --size $size --spp 4 --cast-rays 4 --realtime-frames 200 --denoiser $d
      # shellcheck disable=SC2086
      step 60 $B bench $H --size $size --spp 4 --cast-rays 4 --realtime-frames 200 --denoiser $d
    done
  done
} | tee "$O/denoisers.log"
want materials && timeout 400 bash scripts/device-materials.sh 2>&1 | tee "$O/materials.log"
