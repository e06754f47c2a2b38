#!/usr/bin/env bash
# References for the equal-time tables of the project's scenes (bench/selective_tables.sh,
# bench/time_vs_error.py --refs bench/refs): IBPT at 128x128 in two independent halves
# (seeds 101 and 102) of SPP samples per pixel each. NAME-128x128.exr is the first half;
# its own relMSE is about half the two halves' relMSE against each other (each half's
# variance is the same, and relMSE(a, b) ~ var(a) + var(b) over the mean squared), which
# the script prints and appends to bench/refs/NOISE.md. A reference may judge a render only
# where that is 10x or more below the render's error. Long: run it in the background.
#
#   bench/make_refs.sh [NAME:SPP ...]   (default: the four paper-like scenes, ~20 min each half
#                                        on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
selmlt=${SELMLT:-build/src/app/selmlt}
specs=("$@")
[ ${#specs[@]} -gt 0 ] || specs=(glass-torus:9000 water-pool:7300 bathroom:2900 floor-lamps:3300)
for spec in "${specs[@]}"; do
  name=${spec%%:*} spp=${spec##*:}
  for seed in 101 102; do
    out=bench/refs/$name-128x128-seed$seed.exr
    [ -f "$out" ] && continue
    "$selmlt" render "scenes/$name/$name.gltf" --method ibpt --width 128 --height 128 --spp "$spp" --seed "$seed" \
      --no-progress -o "$out.partial.exr"
    mv "$out.partial.exr" "$out"
  done
  cp "bench/refs/$name-128x128-seed101.exr" "bench/refs/$name-128x128.exr"
  halves=$("$selmlt" compare "bench/refs/$name-128x128-seed101.exr" "bench/refs/$name-128x128-seed102.exr" |
           awk '$1 == "relMSE" {print $2}')
  own=$(python3 -c "print('%.3g' % (float('$halves') / 2))")
  line="| $name | 128x128 | ibpt | $spp x 2 | $halves | $own |"
  echo "$line"
  echo "$line" >> bench/refs/NOISE.md
done
