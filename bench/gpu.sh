#!/usr/bin/env bash
# The throughput and error benchmarks on an OpenCL GPU: bench_rays (--csv), pt_throughput.sh,
# wavefront.sh (megakernel against wavefront), mmlt_layout.sh (MMLT chain-state layout), cost_growth.py, compile_time.sh and time_vs_error.py, each writing the CSV it writes on
# the CPU, all into one folder with the device recorded (device.txt, and a device column
# in the CSVs that have one).
#
# Usage: bench/gpu.sh [--device SPEC] [--allow-cpu] [--quick] [--build DIR] [--out DIR]
#                     [--only LIST] [--shared DIR]
#   --device SPEC  index or name, as selmlt's --device (default SELMLT_DEVICE, else the
#                  first GPU 'selmlt devices' lists)
#   --allow-cpu    accept a CPU device (for smoke-testing on a machine without a GPU);
#                  without it the script stops when the device chosen is not a GPU
#   --quick        tiny sizes: a smoke test of a few minutes
#   --build DIR    build folder (default build)
#   --out DIR      results (default bench/results/gpu)
#   --only LIST    comma-separated subset of rays,pt,wavefront,mmlt-layout,cost,compile,error
#                  (default all)
#   --shared DIR   the shared folder (default $SELMLT_SHARED_DIR or ../shared)
#   env TVE_ARGS   extra arguments for time_vs_error.py (default on a full run:
#                  --methods pt,ibpt,mmlt --budgets 5,10,30: the two shared scenes with
#                  Tungsten references, so no reference has to be rendered first)
#   env COST_ARGS  extra arguments for cost_growth.py (e.g. "--scale 4" for larger images)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build
out=$root/bench/results/gpu
spec=${SELMLT_DEVICE:-}
allow_cpu=0
quick=0
only=rays,pt,wavefront,mmlt-layout,cost,compile,error
shared=${SELMLT_SHARED_DIR:-$root/../shared}
while [ $# -gt 0 ]; do
  case "$1" in
    --device) spec=$2; shift 2 ;;
    --allow-cpu) allow_cpu=1; shift ;;
    --quick) quick=1; shift ;;
    --build) build=$(cd "$2" && pwd); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --shared) shared=$2; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "gpu.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
bin=$build/src/app/selmlt
[ -x "$bin" ] || { echo "gpu.sh: no renderer at $bin (build first)" >&2; exit 1; }
export SELMLT_SHARED_DIR=$shared

# ---- the device --------------------------------------------------------------------------
# 'selmlt devices' prints one line per device: "[*] INDEX: NAME [PLATFORM] GPU|CPU/other, ..."
list=$("$bin" devices 2>&1) || { echo "gpu.sh: 'selmlt devices' failed:" >&2; echo "$list" >&2; exit 1; }
lines=$(echo "$list" | grep -E '^[* ] *[0-9]+: ' || true)
[ -n "$lines" ] || { echo "gpu.sh: no OpenCL device at all:" >&2; echo "$list" >&2; exit 1; }
pick=
if [ -n "$spec" ]; then
  if [[ "$spec" =~ ^[0-9]+$ ]]; then
    pick=$(echo "$lines" | grep -E "^[* ] *$spec: " | head -1 || true)
  else
    # as selmlt: a case-insensitive substring of "PLATFORM NAME"; here of the whole line
    pick=$(echo "$lines" | grep -iF -- "$spec" | head -1 || true)
  fi
  [ -n "$pick" ] || { echo "gpu.sh: no OpenCL device matches '$spec'; 'selmlt devices' lists:" >&2; echo "$list" >&2; exit 1; }
else
  pick=$(echo "$lines" | grep -F '] GPU,' | head -1 || true)
  if [ -z "$pick" ]; then
    if [ "$allow_cpu" = 1 ]; then
      pick=$(echo "$lines" | head -1)
    else
      echo "gpu.sh: no OpenCL GPU device found. 'selmlt devices' lists:" >&2
      echo "$list" >&2
      echo "(install the GPU's OpenCL driver, or pass --allow-cpu to run these benchmarks on a CPU device)" >&2
      exit 1
    fi
  fi
fi
index=$(echo "$pick" | sed -E 's/^[* ] *([0-9]+): .*/\1/')
name=$(echo "$pick" | sed -E 's/^[* ] *[0-9]+: //')
if ! echo "$pick" | grep -qF '] GPU,'; then
  if [ "$allow_cpu" != 1 ]; then
    echo "gpu.sh: device $index is not a GPU: $name" >&2
    echo "(pass --allow-cpu to run on it anyway)" >&2
    exit 1
  fi
  echo "gpu.sh: running on a CPU device (--allow-cpu): $name"
fi
export SELMLT_DEVICE=$index
mkdir -p "$out"
{
  echo "device_index: $index"
  echo "device: $name"
  echo "date: $(date -Iseconds)"
  echo "host: $(hostname) ($(nproc) CPUs)"
  echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "commit: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')"
  echo "quick: $quick"
  if command -v nvidia-smi >/dev/null 2>&1; then nvidia-smi -L 2>/dev/null | sed 's/^/nvidia-smi: /' || true; fi
  echo "selmlt devices:"
  echo "$list" | sed 's/^/  /'
} > "$out/device.txt"
cat "$out/device.txt"

want() { [[ ",$only," == *",$1,"* ]]; }
step() { echo; echo "==== $* ($(date +%T))"; }

# ---- ray throughput: bench_rays --csv ------------------------------------------------------
if want rays; then
  step "bench_rays"
  if [ -x "$build/bench/bench_rays" ]; then
    if [ "$quick" = 1 ]; then
      "$build/bench/bench_rays" --device "$index" --reps 1 --size 64 --csv "$out/rays.csv" \
        "$root/scenes/cornell-box/cornell-box.gltf"
    else
      # the default list needs the shared scenes where bench_rays was configured to look
      # (SELMLT_SHARED_DIR at cmake time); name them all here so that --shared wins
      mapfile -t rscenes < <(ls "$shared"/scenes/*/*.gltf "$root"/scenes/*/*.gltf 2>/dev/null)
      "$build/bench/bench_rays" --device "$index" --csv "$out/rays.csv" "${rscenes[@]}"
    fi
  else
    echo "no $build/bench/bench_rays (built with Embree only): skipped"
  fi
fi

# ---- path-tracing throughput per scene: pt_throughput.sh --------------------------------
if want pt; then
  step "pt_throughput.sh"
  if [ "$quick" = 1 ]; then
    SPP=1 REPS=1 "$root/bench/pt_throughput.sh" "$build" "$out/pt_throughput.csv"
  else
    "$root/bench/pt_throughput.sh" "$build" "$out/pt_throughput.csv"
  fi
fi

# ---- megakernel against wavefront, AoS against SoA: wavefront.sh ------------------------
# On a GPU the wavefront's waves of 2^18 paths are the ones to read; the 16384-path waves
# (sized for a CPU's caches) leave most of a large GPU idle in the tail of each wave.
if want wavefront; then
  step "wavefront.sh"
  # MMLT's wave is its chain population: the default (1024 per compute unit) and 4x that.
  mmlt_designs="megakernel wavefront-aos wavefront-soa"
  if [ "$quick" = 1 ]; then
    ROUNDS=1 RES=64 "$root/bench/wavefront.sh" "$build" "$out/wavefront"
    METHODS=mmlt DESIGNS="$mmlt_designs" ROUNDS=1 RES=64 "$root/bench/wavefront.sh" "$build" "$out/wavefront_mmlt"
  else
    ROUNDS=5 "$root/bench/wavefront.sh" "$build" "$out/wavefront"
    cu=$(echo "$pick" | grep -oE '[0-9]+ compute units' | grep -oE '^[0-9]+' || echo 0)
    [ "${cu:-0}" -gt 0 ] && mmlt_designs="$mmlt_designs megakernel@$((4096 * cu)) wavefront-aos@$((4096 * cu)) wavefront-soa@$((4096 * cu))"
    METHODS=mmlt DESIGNS="$mmlt_designs" ROUNDS=5 "$root/bench/wavefront.sh" "$build" "$out/wavefront_mmlt"
  fi
fi

# ---- MMLT chain-state layout: mmlt_layout.sh --------------------------------------------
# Each chain's coordinates together (the default; on PoCL's CPU device 1-3 % faster) against
# interleaved across a length's chains, which coalesced GPU loads should prefer.
if want mmlt-layout; then
  step "mmlt_layout.sh"
  if [ "$quick" = 1 ]; then
    ROUNDS=1 RES=32 MPP=4 SCENES="$root/scenes/cornell-box/cornell-box.gltf" \
      "$root/bench/mmlt_layout.sh" "$build" "$out/mmlt_layout.csv"
  else
    ROUNDS=3 RES=512 MPP=16 CHAINS="0 65536 262144" "$root/bench/mmlt_layout.sh" "$build" "$out/mmlt_layout.csv"
  fi
fi

# ---- how cost grows: cost_growth.py ------------------------------------------------------
if want cost; then
  step "cost_growth.py"
  q=()
  [ "$quick" = 1 ] && q=(--quick)
  # shellcheck disable=SC2086
  "$root/bench/cost_growth.py" "${q[@]}" --selmlt "$bin" --device "$index" --results "$out/cost_growth" \
    --out "$root/bench/out/gpu/cost_growth" ${COST_ARGS:-}
fi

# ---- cold compile and warm start: compile_time.sh ----------------------------------------
if want compile; then
  step "compile_time.sh"
  if [ "$quick" = 1 ]; then
    SCENES="$root/scenes/cornell-box/cornell-box.gltf" METHODS="pt mmlt" WARM_REPS=1 \
      "$root/bench/compile_time.sh" "$build" "$out/compile_time.csv"
  else
    "$root/bench/compile_time.sh" "$build" "$out/compile_time.csv"
  fi
fi

# ---- run time against error: time_vs_error.py --------------------------------------------
if want error; then
  step "time_vs_error.py"
  if [ "$quick" = 1 ]; then
    args=(--quick --methods pt --budgets 1,2 --scenes "$shared/scenes/conv-cornell-box-measured/cornell-box.gltf")
  else
    args=(--methods pt,ibpt,mmlt --budgets 5,10,30
          --scenes "$shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf"
                   "$shared/scenes/conv-cornell-box-measured/cornell-box.gltf")
  fi
  # shellcheck disable=SC2206
  [ -n "${TVE_ARGS:-}" ] && args=(${TVE_ARGS})
  # run in the git-ignored bench/out (references it makes are large and cached there),
  # then copy the CSV and plots into the results
  tve=$root/bench/out/gpu/time_vs_error
  "$root/bench/time_vs_error.py" --selmlt "$bin" --shared "$shared" --out "$tve" "${args[@]}"
  mkdir -p "$out/time_vs_error"
  cp "$tve"/*.csv "$tve"/*.png "$out/time_vs_error/" 2>/dev/null || true
fi

echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg)" >> "$out/device.txt"
echo
echo "done: $out (device: $name)"
