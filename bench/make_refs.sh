#!/usr/bin/env bash
# References for the equal-time tables (bench/selective_tables.sh, bench/time_vs_error.py
# --refs bench/refs): a render in two independent halves (seeds 101 and 102) of SPP samples
# per pixel each, the reference being their mean (RGB). Since relMSE(a, b) ~ var(a) + var(b)
# over the mean squared and the halves' variances are equal, the mean's own relMSE is about a
# quarter of the halves' relMSE against each other, which the script prints and appends to
# bench/refs/NOISE.md with the LDR MSE. A reference may judge a render only where that is
# 10x or more below the render's error. Long: run it in the background.
#
#   bench/make_refs.sh [SCENE:SPP[:METHOD[:SIZE]] ...]
#
# SCENE is a project scene's name (scenes/NAME/NAME.gltf) or a glTF file, whose stem names
# the reference as time_vs_error.py names it; METHOD defaults to ibpt, SIZE (square) to
# 128. At 256, a
# 128x128 reference of exact 2x2 block means is written beside it. Default: the four
# paper-like scenes (~20 min each half on 2 cores). The shared scenes' (Tungsten's own
# references have relMSE 1.2e-4 and 2.0e-4 at 256, too noisy for 60-s renders):
#   bench/make_refs.sh ../shared/scenes/conv-cornell-box-measured/cornell-box.gltf:20000:pt:256 \
#                      ../shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf:5000:ibpt:256
set -euo pipefail
cd "$(dirname "$0")/.."
selmlt=${SELMLT:-build/src/app/selmlt}
command -v oiiotool > /dev/null || { echo "error: make_refs.sh needs oiiotool (apt-get install openimageio-tools)" >&2; exit 1; }
specs=("$@")
[ ${#specs[@]} -gt 0 ] || specs=(glass-torus:9000 water-pool:7300 bathroom:2900 floor-lamps:3300)
for spec in "${specs[@]}"; do
  IFS=: read -r scene spp method size <<< "$spec"
  method=${method:-ibpt} size=${size:-128}
  case $scene in
    *.gltf) gltf=$scene name=$(basename "$scene" .gltf) ;;
    *) gltf=scenes/$scene/$scene.gltf name=$scene ;;
  esac
  [ -f "$gltf" ] || { echo "error: scene $gltf not found" >&2; exit 1; }
  ref=bench/refs/$name-${size}x$size
  for seed in 101 102; do
    out=$ref-seed$seed.exr
    [ -f "$out" ] && continue
    "$selmlt" render "$gltf" --method "$method" --width "$size" --height "$size" --spp "$spp" --seed "$seed" \
      --no-progress -o "$out.partial.exr"
    mv "$out.partial.exr" "$out"
  done
  oiiotool "$ref-seed101.exr" --ch R,G,B "$ref-seed102.exr" --ch R,G,B --add --mulc 0.5 -d float -o "$ref.exr"
  if [ "$size" = 256 ]; then
    oiiotool "$ref.exr" --resize:filter=box 128x128 -d float -o "bench/refs/$name-128x128.exr"
  fi
  read -r halves ldr < <("$selmlt" compare "$ref-seed101.exr" "$ref-seed102.exr" |
                         awk '$1 == "relMSE" {r = $2} $1 == "LDR_MSE" {l = $2} END {print r, l}')
  own=$(python3 -c "print('%.3g' % (float('$halves') / 4))")
  line="| $name | ${size}x$size | $method | $spp x 2 | $halves | $own | $ldr | mean of the halves |"
  echo "$line"
  echo "$line" >> bench/refs/NOISE.md
done
