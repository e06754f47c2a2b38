#!/usr/bin/env bash
# Megakernel against wavefront, and the wavefront's path-state layout (issue 7: "kernel
# design by measurement ... keep what the benchmark shows faster"). pt, lt, ibpt and mmlt,
# each by its megakernel (SELMLT_KERNELS=megakernel), the wavefront with path states as an
# array of structures (wavefront-aos) and as a structure of arrays (wavefront-soa). For
# pt, lt and ibpt at the default wave of 2^18 paths and (DESIGN@N) at waves of N paths
# (SELMLT_WAVEFRONT_PATHS); for mmlt, whose wave is its chain population, at the default
# population and (DESIGN@N, megakernel too) at N chains (--chains N).
# The designs run in turn within each round, in an order rotated from round to round, so
# that load from other processes falls on all alike; the renderer's own rate (M paths/s or
# M mutations/s, sampling passes only) is recorded, and each design is also given
# relative to the megakernel of the same round (the median of those paired ratios is the
# number to read on a noisy machine).
# Usage: bench/wavefront.sh [BUILD_DIR] [OUT_PREFIX]
#   (defaults: build, bench/results/wavefront -> OUT_PREFIX.csv and OUT_PREFIX_table.md)
#   env ROUNDS (4), DESIGNS, SCENES, METHODS ("pt lt ibpt"), RES (512), DEPTH (64)
#   (ibpt's rate counts pixel samples, each a camera and a light sub-path)
#   e.g. METHODS=mmlt DESIGNS="megakernel wavefront-aos wavefront-soa megakernel@16384 wavefront-aos@16384"
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
prefix=${2:-$root/bench/results/wavefront}
bin=$build/src/app/selmlt
rounds=${ROUNDS:-4}
res=${RES:-512}
depth=${DEPTH:-64}
read -r -a designs <<< "${DESIGNS:-megakernel wavefront-aos wavefront-soa wavefront-aos@16384 wavefront-soa@16384}"
read -r -a methods <<< "${METHODS:-pt lt ibpt}"
read -r -a scenes <<< "${SCENES:-$root/scenes/cornell-box/cornell-box.gltf $root/scenes/bathroom/bathroom.gltf}"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Samples (mutations) per pixel: the bathroom's paths are about 4x longer than the Cornell box's.
spp_for() {
  case "$2:$1" in mmlt:*bathroom*) echo 4 ;; mmlt:*) echo 8 ;; *:*bathroom*) echo 8 ;; *) echo 16 ;; esac
}
run() {  # design scene method spp width -> the renderer's rate line
  local design=${1%@*} waves=262144 budget=(--spp "$4") chains=()
  [[ "$3" == mmlt ]] && budget=(--mutations-per-pixel "$4")
  if [[ "$1" == *@* ]]; then
    if [[ "$3" == mmlt ]]; then chains=(--chains "${1#*@}"); else waves=${1#*@}; fi
  fi
  SELMLT_KERNELS=$design SELMLT_WAVEFRONT_PATHS=$waves "$bin" render "$2" -o "$out/w.exr" --method "$3" "${budget[@]}" \
    "${chains[@]}" --width "$5" --height "$5" --max-depth "$depth" --no-progress 2>&1 | grep -E '^program:'
}
start_load=$(cut -d' ' -f1-3 /proc/loadavg)
start_date=$(date -u '+%Y-%m-%d %H:%M UTC')
# rate_M_paths_per_s: M mutations/s for mmlt (spp: its mutations per pixel).
echo "scene,method,design,round,spp,rate_M_paths_per_s,render_s" > "$prefix.csv"
for s in "${scenes[@]}"; do
  name=$(basename "$s" | sed 's/\.[^.]*$//')
  for m in "${methods[@]}"; do
    # Fill the program caches (selmlt's and PoCL's) first, at the full size: PoCL compiles
    # a kernel again at its first launch of a larger grid.
    for d in "${designs[@]}"; do run "$d" "$s" "$m" 1 "$res" >/dev/null; done
    for r in $(seq "$rounds"); do
      n=${#designs[@]}
      for i in $(seq 0 $((n - 1))); do
        d=${designs[$(((i + r - 1) % n))]}
        line=$(run "$d" "$s" "$m" "$(spp_for "$s" "$m")" "$res")
        rate=$(echo "$line" | grep -oE '[0-9.]+ M (paths|mutations)/s' | grep -oE '^[0-9.]+')
        secs=$(echo "$line" | sed -E 's/.*render ([0-9.]+) s.*/\1/')
        echo "$name,$m,$d,$r,$(spp_for "$s" "$m"),$rate,$secs" >> "$prefix.csv"
        echo "$name $m $d round $r: $rate M/s ($secs s)"
      done
    done
  done
done
/usr/bin/python3 - "$prefix.csv" "${prefix}_table.md" "$start_date" "$(date -u '+%H:%M UTC')" \
  "$(git -C "$root" rev-parse --short HEAD)" "$start_load" "$(cut -d' ' -f1-3 /proc/loadavg)" "$res" "$depth" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
rate = {}
for r in rows:
    rate[(r["scene"], r["method"], r["design"], r["round"])] = float(r["rate_M_paths_per_s"])
keys = []
for r in rows:
    k = (r["scene"], r["method"], r["design"])
    if k not in keys: keys.append(k)
with open(sys.argv[2], "w") as f:
    f.write("Made by `bench/wavefront.sh` from %s to %s at commit %s; load average %s at the start, %s at the end; "
            "%sx%s, max depth %s, PoCL on 2 cores. Median over rounds of the renderer's rate (M paths/s; mmlt: M mutations/s), its range, "
            "and the median over rounds of the ratio to the megakernel of the same round.\n\n"
            % (sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6], sys.argv[7], sys.argv[8], sys.argv[8], sys.argv[9]))
    f.write("| scene | method | design | M paths/s (median) | range | vs megakernel (paired median) |\n")
    f.write("|---|---|---|---:|---:|---:|\n")
    for (s, m, d) in keys:
        rounds = sorted({r for (s2, m2, d2, r) in rate if (s2, m2, d2) == (s, m, d)})
        v = [rate[(s, m, d, r)] for r in rounds]
        ratios = [rate[(s, m, d, r)] / rate[(s, m, "megakernel", r)] for r in rounds if (s, m, "megakernel", r) in rate]
        f.write("| %s | %s | %s | %.3f | %.3f-%.3f | %s |\n" % (s, m, d, statistics.median(v), min(v), max(v),
                "%.2f" % statistics.median(ratios) if ratios else "-"))
print(open(sys.argv[2]).read())
PY
