#!/usr/bin/env bash
# PoCL's work-group specialisation against its generic work-group function (src/cl/device.cpp
# turns specialisation off unless POCL_WORK_GROUP_SPECIALIZATION is set). Each method at a
# fixed budget of samples, whole process, farm-bench pairs A (specialised, PoCL's own default)
# against B (generic, ours):
#   warm: PoCL's kernel cache and our program cache filled by the warm-up run (steady state);
#   cold: both caches empty in every run (a user's first render of a scene).
# Usage: bench/pocl_specialisation.sh [BUILD_DIR] > OUT.txt   (env RUNS, default 4)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/build}/src/app/selmlt
runs=${RUNS:-4}
scene=$root/../shared/scenes/conv-cornell-box-measured/cornell-box.gltf
common="--width 256 --height 256 --seed 1 --no-progress -o /dev/null"
declare -A budget=([pt]="--spp 128" [lt]="--spp 128" [ibpt]="--spp 48" [mmlt]="--mutations-per-pixel 128"
                   [selective]="--spp 48")
for m in pt lt ibpt mmlt selective; do
  args="render $scene --method $m ${budget[$m]} $common"
  echo "== warm $m: $args"
  farm-bench -n "$runs" --timeout 1200 --vs "env POCL_WORK_GROUP_SPECIALIZATION=0 $bin $args" -- \
    env POCL_WORK_GROUP_SPECIALIZATION=1 "$bin" $args
done
cold='d=$(mktemp -d); POCL_CACHE_DIR=$d SELMLT_CACHE_DIR=$d "$0" "$@"; rc=$?; rm -rf "$d"; exit $rc'
for m in mmlt selective; do
  args="render $scene --method $m ${budget[$m]} $common"
  echo "== cold $m: $args"
  farm-bench -n "$runs" --warmup 0 --timeout 1200 \
    --vs "env POCL_WORK_GROUP_SPECIALIZATION=0 sh -c '$cold' $bin $args" -- \
    env POCL_WORK_GROUP_SPECIALIZATION=1 sh -c "$cold" "$bin" $args
done
