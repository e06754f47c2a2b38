#!/usr/bin/env bash
# Cold compile against warm start: for each method, one tiny render (16x16, 1 sample)
# with empty program caches, then renders with the caches filled. Records the program
# build seconds the renderer prints (`program: compiled (X s)` / `from cache (X s)`, the
# sum over every program the method builds) and the whole process's wall time.
#
# Usage: bench/compile_time.sh [BUILD_DIR] [CSV]
#   defaults: build, bench/results/compile_time.csv
#   env: SCENES (space-separated glTF files; default the project's cornell-box, the
#        smallest kernel variant, and bathroom, the largest: transmission+specular+metal),
#        METHODS (default "pt lt ibpt mmlt selective mis"), WARM_REPS (default 2),
#        SELMLT_DEVICE (the device, as --device).
#
# States, one row each:
#   cold      SELMLT_CACHE_DIR and, on PoCL, POCL_CACHE_DIR fresh and empty: selmlt
#             builds from source and PoCL generates the kernels' machine code.
#   pocl-cold selmlt's cache filled, PoCL's empty (PoCL only): what a warm selmlt start
#             costs after PoCL's own cache (~/.cache/pocl) is cleared. PoCL compiles a
#             kernel's code for the work-group size at its first launch, outside
#             clBuildProgram, so this time shows in the wall time, not in program_s.
#   warm      both caches filled (WARM_REPS rows).
# Each method gets its own fresh cache folders, so a program two methods share (the
# G-buffer kernels, MMLT inside mis/selective) is cold for each.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
csv=${2:-$root/bench/results/compile_time.csv}
bin=$build/src/app/selmlt
scenes=${SCENES:-"$root/scenes/cornell-box/cornell-box.gltf $root/scenes/bathroom/bathroom.gltf"}
methods=${METHODS:-"pt lt ibpt mmlt selective mis"}
warm_reps=${WARM_REPS:-2}
[ -x "$bin" ] || { echo "no renderer at $bin (build first)" >&2; exit 1; }
mkdir -p "$(dirname "$csv")"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

device=$("$bin" render "$root/scenes/cornell-box/cornell-box.gltf" -o "$tmp/d.exr" --spp 1 --width 8 --height 8 \
           --no-progress 2>&1 | sed -n 's/^device: //p')
pocl=0
case "$device" in *"Portable Computing Language"*) pocl=1 ;; esac
echo "device: $device"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"

echo "scene,method,state,rep,program,program_s,setup_s,render_s,bootstrap_s,wall_s,device" > "$csv"
now() { date +%s.%N; }

# run SCENE METHOD STATE REP: one tiny render under the current cache variables
run() {
  local scene=$1 method=$2 state=$3 rep=$4 samples
  case "$method" in
    mmlt|mis) samples=(--mutations-per-pixel 1) ;;
    selective) samples=(--spp 2 --mask-spp 1) ;;
    *) samples=(--spp 1) ;;
  esac
  local t0 t1 err
  t0=$(now)
  err=$("$bin" render "$scene" -o "$tmp/out.exr" --method "$method" --width 16 --height 16 "${samples[@]}" \
          --no-progress 2>&1) || { echo "render failed: $scene $method" >&2; echo "$err" >&2; exit 1; }
  t1=$(now)
  local line prog ps setup wall render boot
  line=$(echo "$err" | grep '^program:')
  prog=$(echo "$line" | sed -E 's/^program: (from cache|compiled) .*/\1/')
  ps=$(echo "$line" | sed -E 's/^program: [a-z ]+ \(([0-9.]+) s\).*/\1/')
  setup=$(echo "$line" | sed -E 's/.*setup ([0-9.]+) s.*/\1/')
  # sampling time (summary line) and, for the MMLT methods, the bootstrap inside it
  render=$(echo "$err" | sed -nE 's/.*render ([0-9.]+) s[,:].*/\1/p' | head -1)
  boot=$(echo "$err" | sed -nE 's/.*bootstrap of [0-9]+ paths in ([0-9.]+) s.*/\1/p' | head -1)
  wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')
  local name
  name=$(basename "$scene" .gltf)
  printf '%s,%s,%s,%s,%s,%s,%s,%s,%s,%.3f,"%s"\n' "$name" "$method" "$state" "$rep" "$prog" "$ps" "$setup" \
    "$render" "$boot" "$wall" "$device" >> "$csv"
  printf '  %-12s %-10s %-10s rep %s  program %-10s %7s s  render %6s s (bootstrap %5s s)  wall %7.2f s\n' \
    "$name" "$method" "$state" "$rep" "$prog" "$ps" "$render" "${boot:--}" "$wall"
}

for scene in $scenes; do
  for method in $methods; do
    export SELMLT_CACHE_DIR="$tmp/selmlt-$method-$(basename "$scene" .gltf)"
    export POCL_CACHE_DIR="$tmp/pocl-$method-$(basename "$scene" .gltf)"
    mkdir -p "$SELMLT_CACHE_DIR" "$POCL_CACHE_DIR"
    run "$scene" "$method" cold 1
    if [ "$pocl" = 1 ]; then
      rm -rf "$POCL_CACHE_DIR"
      mkdir -p "$POCL_CACHE_DIR"
      run "$scene" "$method" pocl-cold 1
    fi
    for r in $(seq "$warm_reps"); do run "$scene" "$method" warm "$r"; done
  done
done
echo "wrote $csv"
