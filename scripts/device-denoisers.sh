#!/bin/bash
# The denoisers on real content at 1920x1080 on the device tool's NVIDIA GPU: `vk-denoise accuracy`
# over denoiser=none,reblur,relax, frames=1..64 and spp=1..64 (timings after a warm-up), for
# DamagedHelmet (--look-from 0,0,3 --look-at 0,0,0 --fov 45), MetalRoughSpheresNoTextures and ToyCar,
# each under royal_esplanade against our own 1024-spp reference rendered there. With a second binary
# in .devbin/vk-denoise-base (an older build) each scene is measured with both, on one reference.
# Prepare as for scripts/device-bench.sh, plus in .devbin/ MetalRoughSpheresNoTextures.glb and the
# ToyCar folder (.devbin/ToyCar/ToyCar.gltf with its .bin and textures) from ../shared; run through
# the device tool with carry [".gl", ".devbin"]. COMPARE_BASE=1 also runs .devbin/vk-denoise-base
# (a baseline build whose reference mode has the same defaults, or its reference is rendered again). Each scene's reports come back (less their EXRs)
# as $OUT/denoisers_<scene>.tar as soon as they are done.
set -e
# shellcheck source=scripts/device-env.sh
. scripts/device-env.sh
# Binaries may come gzip'd (two stripped builds and the scenes exceed the
# device tool's 64 MiB carry otherwise): .devbin/NAME.gz becomes .devbin/NAME.
for gz in .devbin/*.gz; do
  [ -e "$gz" ] || continue
  gunzip -k -f "$gz"
  chmod +x "${gz%.gz}"
done
R=/tmp/denoiser-reports
mkdir -p "$R"
E="--envmap .devbin/royal_esplanade_1k.hdr"
report() {
  local scene=$1
  shift
  local first=""
  for b in vk-denoise vk-denoise-base; do
    [ -x ".devbin/$b" ] || continue
    # The baseline build doubles the run (about 4 min a scene at 1080p on an
    # H200): only when asked.
    [ "$b" = vk-denoise-base ] && [ -z "${COMPARE_BASE:-}" ] && continue
    local out="$R/${scene}_$b"
    mkdir -p "$out"
    # The first binary's reference serves the second (same scene, settings and key).
    [ -n "$first" ] && cp "$first"/reference_* "$out"/
    # shellcheck disable=SC2086 # $E is a list of options
    time ".devbin/$b" accuracy "$@" $E --size 1920x1080 --backend pipeline --reference-spp 1024 \
      --sweep denoiser=none,reblur,relax --sweep frames=1..64 --sweep spp=1..64 --out "$out"
    first=$out
  done
  (cd "$R" && tar --exclude='*.exr' -cf "${OUT:-.}/denoisers_$scene.tar" "${scene}"_*)
}
# The scenes named as arguments (helmet, spheres, toycar; all three without any): about 4 min
# each at 1080p on an H200, so one device call (10 min) takes two.
want() { [ ${#SCENES[@]} -eq 0 ] || [[ " ${SCENES[*]} " == *" $1 "* ]]; }
SCENES=("$@")
want helmet && report helmet .devbin/DamagedHelmet.glb --look-from 0,0,3 --look-at 0,0,0 --fov 45
want spheres && report spheres .devbin/MetalRoughSpheresNoTextures.glb
want toycar && report toycar .devbin/ToyCar/ToyCar.gltf
true
