#!/bin/bash
# Issue 13's benchmark: what compiling only a scene's features saves. For each
# scene, `vk-denoise bench` with the scene's feature set and with
# `--features all` (the unspecialised pipelines), one after the other on the
# same device: reference-mode path-tracing throughput and real-time frame time.
#   BIN     the vk-denoise binary (default target/release/vk-denoise)
#   SHARED  the folder holding scenes/ and envmaps/ (default ../shared)
#   SIZE    image size (default 1920x1080), SPP and FRAMES the run lengths
# Scenes: the built-in Cornell box (diffuse, no env map, no textures),
# DamagedHelmet under an HDRI, ToyCar (clearcoat, sheen, transmission).
set -e
BIN=${BIN:-target/release/vk-denoise}
SHARED=${SHARED:-../shared}
SIZE=${SIZE:-1920x1080}
SPP=${SPP:-16}
FRAMES=${FRAMES:-100}
ENV="--envmap $SHARED/envmaps/royal_esplanade_1k.hdr"
run() {
  local label=$1
  shift
  for features in scene all; do
    echo "== $label, --features $features"
    # shellcheck disable=SC2068
    $BIN bench $@ --size "$SIZE" --spp "$SPP" --cast-rays 4 --realtime-frames "$FRAMES" \
      --features $features
  done
}
run "Cornell box (built-in)"
run "DamagedHelmet + HDRI" "$SHARED/scenes/DamagedHelmet/DamagedHelmet.glb" $ENV \
  --look-from 0,0,3.5 --look-at 0,0,0 --fov 40
run "ToyCar + HDRI" "$SHARED/scenes/ToyCar/ToyCar.gltf" $ENV
