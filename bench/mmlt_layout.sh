#!/usr/bin/env bash
# MMLT chain-state layout against mutation rate (issue 7: "memory layout ... of the path
# state (structure of arrays)"). A chain's primary-sample coordinates (PssCoord, 16 bytes
# each, SL_NUM_STREAMS x (4 length + 6) per chain) are the state MMLT keeps between
# launches; SELMLT_MMLT_COORDS picks each chain's coordinates together ("chain", the
# default) or interleaved across the chains of one length ("interleaved": coordinate i of
# neighbouring work items side by side, as coalesced GPU loads want). Both layouts run
# exactly the same chains (tests/unit/test_mmlt_chains.cpp), so only speed differs.
# The layouts run in turn within each round (interleaved in time, so that load from
# other processes falls on both alike); the renderer's own rate (M mutations/s,
# bootstrap excluded) is recorded.
# Usage: bench/mmlt_layout.sh [BUILD_DIR] [CSV]
#   env: SCENES (glTF files; default cornell-box and bathroom), ROUNDS (default 3),
#        RES (default 256), MPP (mutations per pixel, default 64), CHAINS (space-separated
#        --chains values; default "0": the renderer's default), SELMLT_DEVICE
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
csv=${2:-$root/bench/results/mmlt_layout.csv}
bin=$build/src/app/selmlt
scenes=${SCENES:-"$root/scenes/cornell-box/cornell-box.gltf $root/scenes/bathroom/bathroom.gltf"}
rounds=${ROUNDS:-3}
res=${RES:-256}
mpp=${MPP:-64}
chains_list=${CHAINS:-0}
[ -x "$bin" ] || { echo "no renderer at $bin (build first)" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
dev=()
[ -n "${SELMLT_DEVICE:-}" ] && dev=(--device "$SELMLT_DEVICE")
echo "# $(date -u '+%Y-%m-%d %H:%M UTC') $(git -C "$root" rev-parse --short HEAD) load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
echo "scene,chains,layout,round,mutations_per_s_M,load1" > "$csv"
for scene in $scenes; do
  name=$(basename "$scene" .gltf)
  for chains in $chains_list; do
    copt=()
    [ "$chains" != 0 ] && copt=(--chains "$chains")
    # Fill the program caches first.
    "$bin" render "$scene" -o "$out/w.exr" --method mmlt --mutations-per-pixel 1 --width 16 --height 16 \
      "${copt[@]}" "${dev[@]}" --no-progress >/dev/null 2>&1
    for r in $(seq "$rounds"); do
      for layout in chain interleaved; do
        line=$(SELMLT_MMLT_COORDS=$layout "$bin" render "$scene" -o "$out/m.exr" --method mmlt \
          --mutations-per-pixel "$mpp" --width "$res" --height "$res" "${copt[@]}" "${dev[@]}" --no-progress 2>&1 |
          grep -E '^mmlt: b =')
        rate=$(echo "$line" | grep -oE '[0-9.]+ M mutations/s' | grep -oE '^[0-9.]+')
        load=$(cut -d' ' -f1 /proc/loadavg)
        echo "$name,$chains,$layout,$r,$rate,$load" >> "$csv"
        echo "$name chains $chains $layout round $r: $rate M mutations/s (load $load)" >&2
      done
    done
  done
done
/usr/bin/python3 - "$csv" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
keys = sorted({(r["scene"], r["chains"]) for r in rows})
print("| scene | chains | chain: M mutations/s | interleaved | interleaved / chain (median of rounds) |")
print("|---|---:|---:|---:|---:|")
for k in keys:
    sel = [r for r in rows if (r["scene"], r["chains"]) == k]
    a = {r["round"]: float(r["mutations_per_s_M"]) for r in sel if r["layout"] == "chain"}
    b = {r["round"]: float(r["mutations_per_s_M"]) for r in sel if r["layout"] == "interleaved"}
    ratios = [b[x] / a[x] for x in a if x in b and a[x] > 0]
    print(f"| {k[0]} | {k[1] if k[1] != '0' else 'default'} | {statistics.median(a.values()):.3f} | "
          f"{statistics.median(b.values()):.3f} | {statistics.median(ratios):.3f} |")
PY
