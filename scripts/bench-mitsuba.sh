#!/bin/bash
# Issue 15: time to equal error against Mitsuba 3 on this machine, both measured in the same run
# (the fair comparison on a shared machine). For each scene, Mitsuba 3 (llvm_ad_rgb, glTF BRDF,
# ../shared/tools/reference_render.py) and `vk-denoise render --mode reference` render the same
# camera at SPP samples per pixel, alternately, ROUNDS times; each renderer's fastest render time
# and its image's relMSE against an independent converged reference (shared/tools/compare.py)
# give its time to a given error, t * relMSE (Monte Carlo: error x time is constant). The ratio
# is ours over Mitsuba's: 1 is equal speed to equal error, above 1 we are slower.
#   BIN       vk-denoise binary (default target/release/vk-denoise)
#   SHARED    folder with scenes/, envmaps/, tools/ (default ../shared)
#   VENV      the Mitsuba venv (default ~/.venv-mitsuba; made by shared/tools/setup_mitsuba.sh
#             when missing, which also installs Debian's libllvm19)
#   OUT       where images, references and the table go (default out/bench-mitsuba)
#   SPP       samples per pixel of the timed renders (default 1024), SIZE the square size (256)
#   SAMPLERS  our samplers to time (default "sobol independent")
#   ROUNDS    timed renders per renderer and setting (default 2; the fastest counts)
#   SCENES    which scenes (default "cornell helmet")
# Scenes: the shared Cornell box (camera 0; reference: Mitsuba's 4096-spp render in shared/)
# and DamagedHelmet under royal_esplanade (reference: Mitsuba at 4096 spp, made once, cached in
# OUT). Normal maps are off on both sides for the helmet (the two renderers' tangent frames
# differ, see README) and our texture prefiltering is off (Mitsuba samples full resolution), so
# that both converge to the same image and the error is noise, not a convention.
set -euo pipefail
BIN=${BIN:-target/release/vk-denoise}
SHARED=${SHARED:-../shared}
VENV=${VENV:-$HOME/.venv-mitsuba}
OUT=${OUT:-out/bench-mitsuba}
SPP=${SPP:-1024}
SIZE=${SIZE:-256}
SAMPLERS=${SAMPLERS:-sobol independent}
ROUNDS=${ROUNDS:-2}
SCENES=${SCENES:-cornell helmet}
PY="$VENV/bin/python"
TOOLS="$SHARED/tools"
if [ ! -x "$PY" ] || ! "$PY" -c "import mitsuba" 2>/dev/null; then
  VENV="$VENV" bash "$TOOLS/setup_mitsuba.sh"
fi
mkdir -p "$OUT"
ENV="$SHARED/envmaps/royal_esplanade_1k.hdr"
HELMET="$SHARED/scenes/DamagedHelmet/DamagedHelmet.glb"
CORNELL="$SHARED/scenes/CornellBox/cornell_box.gltf"

# name | reference | Mitsuba's arguments | ours
scene_cornell() {
  REF="$SHARED/scenes/CornellBox/mitsuba_ref_gltf_4096spp.exr"
  MI_ARGS=(gltf "$CORNELL" --gltf-camera 0)
  OUR_ARGS=("$CORNELL" --camera 0)
}
scene_helmet() {
  REF="$OUT/helmet_mitsuba_4096.exr"
  MI_ARGS=(gltf "$HELMET" --cam-pos 0 0 3 --cam-target 0 0 0 --fov 45 --envmap "$ENV" --no-normal-maps)
  OUR_ARGS=("$HELMET" --look-from 0,0,3 --look-at 0,0,0 --fov 45 --envmap "$ENV" --no-normal-maps)
  if [ ! -f "$REF" ]; then
    echo "== helmet: Mitsuba reference, 4096 spp (once; cached in $OUT)"
    "$PY" "$TOOLS/reference_render.py" "${MI_ARGS[@]}" --bsdf gltf --rfilter box --max-depth -1 \
      --rr-depth 5 --res "$SIZE" --spp 4096 --seed 7 --out "$OUT/helmet_mitsuba_4096" >/dev/null
  fi
}

relmse() {
  "$PY" "$TOOLS/compare.py" "$1" "$2" | "$PY" -c "import json,sys; print(json.load(sys.stdin)['relmse'])"
}

# relMSE without the 0.1 % worst pixels: at these sample counts a handful of fireflies (rare
# caustic paths, different in every renderer and seed) make up half of the helmet's relMSE, so the
# table shows both; the ratio column uses the full relMSE.
trimmed_relmse() {
  "$PY" - "$1" "$2" <<'EOF'
import sys
import mitsuba as mi
import numpy as np
mi.set_variant("scalar_rgb")
r, t = (np.array(mi.Bitmap(p))[..., :3].astype(np.float64) for p in sys.argv[1:3])
e = np.sort(((t - r) ** 2 / (r * r + 0.01)).mean(-1).ravel())
print(e[: len(e) - len(e) // 1000].mean())
EOF
}

TABLE="$OUT/time_to_error.md"
{
  echo "| scene | renderer | spp | render s (fastest of $ROUNDS) | relMSE | without 0.1 % worst px | time x relMSE | ratio to Mitsuba |"
  echo "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
} >"$TABLE"
for scene in $SCENES; do
  "scene_$scene"
  declare -A best=()
  for round in $(seq "$ROUNDS"); do
    echo "== $scene, round $round: Mitsuba 3, $SPP spp"
    "$PY" "$TOOLS/reference_render.py" "${MI_ARGS[@]}" --bsdf gltf --rfilter box --max-depth -1 \
      --rr-depth 5 --res "$SIZE" --spp "$SPP" --seed $((11 + round)) --out "$OUT/${scene}_mitsuba" >/dev/null
    t=$("$PY" -c "import json; print(json.load(open('$OUT/${scene}_mitsuba.json'))['times']['render_s'])")
    echo "   ${t} s"
    if [ -z "${best[mitsuba]:-}" ] || "$PY" -c "import sys; sys.exit(0 if $t < ${best[mitsuba]} else 1)"; then
      best[mitsuba]=$t
      cp "$OUT/${scene}_mitsuba.exr" "$OUT/${scene}_mitsuba_best.exr"
    fi
    for sampler in $SAMPLERS; do
      echo "== $scene, round $round: vk-denoise, $SPP spp, sampler $sampler"
      log=$("$BIN" render "${OUR_ARGS[@]}" --size "${SIZE}x${SIZE}" --mode reference --spp "$SPP" \
        --texture-prefilter off --sampler "$sampler" --seed $((11 + round)) \
        --out "$OUT/${scene}_ours_${sampler}.exr" 2>&1 | tail -n 1)
      echo "   $log"
      t=$(echo "$log" | sed -n 's/.* in \([0-9.]*\) s .*/\1/p')
      if [ -z "${best[$sampler]:-}" ] || "$PY" -c "import sys; sys.exit(0 if $t < ${best[$sampler]} else 1)"; then
        best[$sampler]=$t
        cp "$OUT/${scene}_ours_${sampler}.exr" "$OUT/${scene}_ours_${sampler}_best.exr"
      fi
    done
  done
  e_mi=$(relmse "$REF" "$OUT/${scene}_mitsuba_best.exr")
  x_mi=$(trimmed_relmse "$REF" "$OUT/${scene}_mitsuba_best.exr")
  c_mi=$("$PY" -c "print(${best[mitsuba]} * $e_mi)")
  echo "| $scene | Mitsuba 3.9.1 llvm_ad_rgb | $SPP | ${best[mitsuba]} | $e_mi | $x_mi | $c_mi | 1 |" >>"$TABLE"
  for sampler in $SAMPLERS; do
    e=$(relmse "$REF" "$OUT/${scene}_ours_${sampler}_best.exr")
    x=$(trimmed_relmse "$REF" "$OUT/${scene}_ours_${sampler}_best.exr")
    c=$("$PY" -c "print(${best[$sampler]} * $e)")
    r=$("$PY" -c "print(round($c / $c_mi, 2))")
    echo "| $scene | vk-denoise, $sampler | $SPP | ${best[$sampler]} | $e | $x | $c | $r |" >>"$TABLE"
  done
  unset best
done
echo
cat "$TABLE"
