#!/usr/bin/env bash
# Work-group size against throughput (issue 7: "work-group sizes ... keep what the
# benchmark shows faster"). Every sampling, bootstrap and mutation launch uses the
# session's work-group size (64 by default); SELMLT_WORK_GROUP_SIZE overrides it. For
# each method the sizes are run in turn within each round (interleaved, so load from
# other processes falls on all alike), ROUNDS rounds, and the median of the renderer's
# own rate (M paths/s, MMLT: M mutations/s, bootstrap excluded) is reported.
# Usage: bench/work_group_size.sh [BUILD_DIR] [OUT_PREFIX]
#   (defaults: build, bench/results/work_group_size -> .csv and .md)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
prefix=${2:-$root/bench/results/work_group_size}
bin=$build/src/app/selmlt
sizes=${SIZES:-"16 32 64 128 256"}
rounds=${ROUNDS:-3}
scene=${SCENE:-$root/scenes/cornell-box/cornell-box.gltf}
res=${RES:-256}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
budget() {
  case "$1" in
    mmlt) echo "--mutations-per-pixel 32" ;;
    ibpt) echo "--spp 8" ;;
    *) echo "--spp 16" ;;
  esac
}
echo "method,work_group_size,round,rate_M_per_s" > "$prefix.csv"
for m in pt lt ibpt mmlt; do
  # Fill the program caches (selmlt's and PoCL's, per work-group size) first.
  for wg in $sizes; do
    SELMLT_WORK_GROUP_SIZE=$wg "$bin" render "$scene" -o "$out/w.exr" --method "$m" $(budget "$m") \
      --width 32 --height 32 --no-progress >/dev/null 2>&1
  done
  for r in $(seq "$rounds"); do
    for wg in $sizes; do
      line=$(SELMLT_WORK_GROUP_SIZE=$wg "$bin" render "$scene" -o "$out/$m.exr" --method "$m" $(budget "$m") \
        --width "$res" --height "$res" --no-progress 2>&1 | grep -E '^program:')
      rate=$(echo "$line" | grep -oE '[0-9.]+ M (paths|mutations)/s' | grep -oE '^[0-9.]+')
      echo "$m,$wg,$r,$rate" >> "$prefix.csv"
      echo "$m wg $wg round $r: $rate"
    done
  done
done
/usr/bin/python3 - "$prefix.csv" "$prefix.md" "$(date -u '+%Y-%m-%d %H:%M UTC')" "$(git -C "$root" rev-parse --short HEAD)" \
  "$(cat /proc/loadavg | cut -d' ' -f1-3)" "$scene" "$res" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
by = {}
for r in rows:
    by.setdefault(r["method"], {}).setdefault(int(r["work_group_size"]), []).append(float(r["rate_M_per_s"]))
sizes = sorted({int(r["work_group_size"]) for r in rows})
with open(sys.argv[2], "w") as f:
    f.write("# Work-group size against throughput\n\n")
    f.write("Made by `bench/work_group_size.sh` on %s at commit %s, load average at the end %s; scene `%s` at %sx%s, "
            "PoCL on 2 cores. Median over rounds of the renderer's own rate (M paths/s; mmlt: M mutations/s); "
            "in brackets, relative to 64 (the default).\n\n" % (sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6].split('/')[-1], sys.argv[7], sys.argv[7]))
    f.write("| method | " + " | ".join(str(s) for s in sizes) + " |\n|---|" + "---:|" * len(sizes) + "\n")
    for m, d in by.items():
        base = statistics.median(d.get(64, [float("nan")]))
        cells = ["%.3f (%.2f)" % (statistics.median(d[s]), statistics.median(d[s]) / base) for s in sizes]
        f.write("| %s | %s |\n" % (m, " | ".join(cells)))
print(open(sys.argv[2]).read())
PY
