#!/usr/bin/env bash
# Path-tracing throughput per scene: M paths/s at 512x512, max depth 64, measured by the
# renderer itself over the sampling passes (program build and loading excluded; the
# first run of a scene fills the program cache and is not counted).
# Usage: bench/pt_throughput.sh [BUILD_DIR] [CSV]   (defaults: build, bench/pt_throughput.csv)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
csv=${2:-$root/bench/pt_throughput.csv}
bin=$build/src/app/selmlt
shared=${SELMLT_SHARED_DIR:-$root/../shared}
spp=${SPP:-16}
reps=${REPS:-3}
scenes=(
  "$root/scenes/cornell-box/cornell-box.gltf"
  "$shared/scenes/conv-cornell-box-measured/cornell-box.gltf"
  "$shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf"
  "$root/scenes/glass-torus/glass-torus.gltf"
  "$root/scenes/water-pool/water-pool.gltf"
  "$root/scenes/floor-lamps/floor-lamps.gltf"
  "$root/scenes/bathroom/bathroom.gltf"
  "$shared/scenes/conv-veach-mis/veach-mis.gltf"
)
out=$(mktemp -d)
echo "scene,width,height,max_depth,spp,rep,render_s,M_paths_per_s" > "$csv"
for s in "${scenes[@]}"; do
  name=$(basename "$s" | sed 's/\.[^.]*$//')
  "$bin" render "$s" -o "$out/warm.exr" --method pt --spp 1 --width 64 --height 64 --no-progress >/dev/null 2>&1
  for r in $(seq "$reps"); do
    line=$("$bin" render "$s" -o "$out/$name.exr" --method pt --spp "$spp" --width 512 --height 512 --max-depth 64 \
             --no-progress 2>&1 | grep 'M paths/s')
    secs=$(echo "$line" | sed -E 's/.*render ([0-9.]+) s.*/\1/')
    rate=$(echo "$line" | sed -E 's/.* ([0-9.]+) M paths\/s.*/\1/')
    echo "$name,512,512,64,$spp,$r,$secs,$rate" | tee -a "$csv"
  done
done
rm -rf "$out"
