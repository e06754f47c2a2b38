#!/bin/bash
# The default method under a sample budget (bench/RESULTS.md, "The trial under sample
# budgets"): `selmlt render SCENE --spp SPP` (the selective method, its trial on the work
# clock) beside IBPT with as many samples per pixel as the selective image ended with, both
# timed whole and compared with REFS/NAME-128x128.exr where there is one (Tungsten's for the
# shared scenes). 128x128, seed 1. Usage: bench/selective_spp.sh REFS [SPP] > table.csv
set -e
cd "$(dirname "$0")/.."
REFS=${1:?usage: bench/selective_spp.sh REFS [SPP]}
SPP=${2:-64}
BIN=build/src/app/selmlt
OUT=bench/out/selective-spp
mkdir -p "$OUT"
ref_of() {
  case "$1" in
    CornellBox-Sphere) echo ../shared/refs/CornellBox-Sphere-tungsten-128.exr ;;
    cornell-box-measured) echo ../shared/refs/cornell-box-tungsten-128.exr ;;
    *) if [ -f "$REFS/$1-128x128.exr" ]; then echo "$REFS/$1-128x128.exr"; fi ;;
  esac
}
field() { grep "^$1 " "$2" | awk '{print $2}'; }
echo "scene,method,spp,wall_s,decision,trial,relMSE,LDR_MSE,mean_ratio"
for s in scenes/bathroom/bathroom.gltf scenes/floor-lamps/floor-lamps.gltf scenes/water-pool/water-pool.gltf \
         scenes/glass-torus/glass-torus.gltf scenes/cornell-box/cornell-box.gltf \
         ../shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf \
         ../shared/scenes/conv-cornell-box-measured/cornell-box.gltf; do
  name=$(basename "$s" .gltf)
  case "$s" in *measured*) name=cornell-box-measured ;; esac
  ref=$(ref_of "$name")
  common="--width 128 --height 128 --seed 1 --no-progress"
  t0=$(date +%s.%N)
  $BIN render "$s" -o "$OUT/$name-selective.exr" --spp "$SPP" $common > "$OUT/$name-selective.log" 2>&1
  t1=$(date +%s.%N)
  spp=$(oiiotool --info -v "$OUT/$name-selective.exr" | sed -n 's/.*selmlt:omc_spp: "\([0-9]*\)".*/\1/p')
  decision=$(oiiotool --info -v "$OUT/$name-selective.exr" | sed -n 's/.*selmlt:decision: "\(.*\)".*/\1/p')
  trial=$(oiiotool --info -v "$OUT/$name-selective.exr" | sed -n 's/.*selmlt:mmlt_trial: "\(.*\)".*/\1/p')
  $BIN render "$s" -o "$OUT/$name-ibpt.exr" --method ibpt --spp "$spp" $common > "$OUT/$name-ibpt.log" 2>&1
  t2=$(date +%s.%N)
  for m in selective ibpt; do
    if [ $m = selective ]; then wall=$(echo "$t1 - $t0" | bc); else wall=$(echo "$t2 - $t1" | bc); fi
    err=",,"
    if [ -n "$ref" ]; then
      $BIN compare "$OUT/$name-$m.exr" "$ref" > "$OUT/$name-$m.cmp"
      err="$(field relMSE "$OUT/$name-$m.cmp"),$(field LDR_MSE "$OUT/$name-$m.cmp"),$(field mean_ratio "$OUT/$name-$m.cmp")"
    fi
    if [ $m = selective ]; then echo "$name,$m,$spp,$wall,$decision,${trial:--},$err"; else echo "$name,$m,$spp,$wall,,,$err"; fi
  done
done
