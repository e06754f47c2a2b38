#!/usr/bin/env bash
# What kernel specialisation buys: the renderer builds its OpenCL programs with -D defines
# for only the features the scene uses (src/scene/scene_common.cpp, kFeatures), so code for
# unused features compiles away. This renders the same image with that "specialised"
# program and with a "generic" one, every feature define forced on through
# SELMLT_CL_OPTIONS (appended to the build options, src/render/session.cpp), and records
#   - cold build time of each variant: SELMLT_CACHE_DIR and POCL_CACHE_DIR fresh and empty,
#     `program: compiled (X s)` (clBuildProgram, every program the method builds) and the
#     whole process's wall time (which also holds PoCL's code generation at first launch);
#   - size of the program binaries selmlt caches and of PoCL's kernel cache;
#   - a correctness check: both variants at a fixed sample count and seed, compared with
#     `selmlt compare` (identical images, or means within noise: then a second seed of the
#     specialised variant gives the noise scale);
#   - throughput: after one untimed --time 1 render each, --time T renders, specialised and generic interleaved A B A B ..., both
#     caches warm (compile excluded), the renderer's own M paths/s or M mutations/s.
#
# Usage: bench/specialisation.sh [BUILD_DIR] [CSV]
#   defaults: build, bench/results/specialisation.csv (the summary goes next to it, .md)
#   env: SELMLT_SHARED_DIR (default ../shared beside the repository; holds
#          scenes/conv-CornellBox-Sphere), SCENES (space-separated glTF files),
#        METHODS (default "pt ibpt", every scene), MMLT_SCENES (scenes also run with mmlt;
#          default the cornell box), PAIRS (A B pairs, default 4), TIME (seconds per timed
#          render, default 5), SIZE (width = height, default 256), CHECK_SPP (default 8),
#        SELMLT_DEVICE (the device, as --device).
# The summary's "## Conclusion" section, if there is one, is kept across reruns.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
csv=${2:-$root/bench/results/specialisation.csv}
md=${csv%.csv}.md
bin=$build/src/app/selmlt
shared=${SELMLT_SHARED_DIR:-$root/../shared}
scenes=${SCENES:-"$root/scenes/cornell-box/cornell-box.gltf $root/scenes/bathroom/bathroom.gltf $shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf"}
methods=${METHODS:-"pt ibpt"}
mmlt_scenes=${MMLT_SCENES:-"$root/scenes/cornell-box/cornell-box.gltf"}
pairs=${PAIRS:-4}
time_s=${TIME:-5}
size=${SIZE:-256}
check_spp=${CHECK_SPP:-8}
[ -x "$bin" ] || { echo "no renderer at $bin (build first)" >&2; exit 1; }
mkdir -p "$(dirname "$csv")"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Every feature define, read from the renderer's own table so that it stays in step.
generic=$(grep -oE '"-DSL_FEATURE_[A-Z_]+"' "$root/src/scene/scene_common.cpp" | tr -d '"' | tr '\n' ' ')
generic=${generic% }
[ -n "$generic" ] || { echo "no feature defines found in src/scene/scene_common.cpp" >&2; exit 1; }

started=$(date -u '+%Y-%m-%d %H:%M UTC')
load_start=$(cut -d' ' -f1-3 /proc/loadavg)
t_start=$(date +%s)
device=$("$bin" render "$root/scenes/cornell-box/cornell-box.gltf" -o "$tmp/d.exr" --spp 1 --width 8 --height 8 \
           --no-progress 2>&1 | sed -n 's/^device: //p')
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
echo "device: $device"
echo "cpu: $cpu ($(nproc) cores)"
echo "load average: $load_start"
echo "generic defines: $generic"

echo "scene,method,variant,stage,rep,rate,rate_unit,rate_fine,samples,render_s,program,program_s,wall_s,selmlt_cache_bytes,pocl_cache_bytes,relmse,mean_ratio,features,load1" > "$csv"
now() { date +%s.%N; }

# render SCENE METHOD VARIANT OUT ARGS...: one render under the variant's caches; sets
# R_ERR (stderr) and R_WALL
render() {
  local scene=$1 method=$2 variant=$3 out=$4
  shift 4
  local t0 t1
  if [ "$variant" = generic ]; then export SELMLT_CL_OPTIONS="$generic"; else unset SELMLT_CL_OPTIONS; fi
  export SELMLT_CACHE_DIR="$cache/$variant/selmlt" POCL_CACHE_DIR="$cache/$variant/pocl"
  mkdir -p "$SELMLT_CACHE_DIR" "$POCL_CACHE_DIR"
  t0=$(now)
  R_ERR=$("$bin" render "$scene" -o "$out" --method "$method" --width "$size" --height "$size" "$@" \
            --no-progress 2>&1) || { echo "render failed: $scene $method $variant" >&2; echo "$R_ERR" >&2; exit 1; }
  t1=$(now)
  R_WALL=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')
  unset SELMLT_CL_OPTIONS
}

# row SCENE METHOD VARIANT STAGE REP [RELMSE MEAN_RATIO]: parse R_ERR, append a CSV row
row() {
  local scene=$1 method=$2 variant=$3 stage=$4 rep=$5 relmse=${6:-} ratio=${7:-}
  local line prog ps render rate unit samples fine feats sb pb
  line=$(echo "$R_ERR" | grep '^program:' | head -1)
  prog=$(echo "$line" | sed -E 's/^program: (from cache|compiled) .*/\1/')
  ps=$(echo "$line" | sed -E 's/^program: [a-z ]+ \(([0-9.]+) s\).*/\1/')
  render=$(echo "$line" | sed -nE 's/.*render ([0-9.]+) s,.*/\1/p')
  rate=$(echo "$line" | sed -nE 's/.* ([0-9.]+) M (paths|mutations)\/s.*/\1/p')
  unit=$(echo "$line" | sed -nE 's/.* [0-9.]+ M (paths|mutations)\/s.*/M \1\/s/p')
  samples=$(echo "$line" | sed -nE 's/.*render [0-9.]+ s, ([0-9.]+) (spp|mutations\/px),.*/\1 \2/p')
  # pt/ibpt: pixels x spp / render s, the same figure with more digits than the 3 printed
  fine=""
  case "$samples" in
    *spp) fine=$(awk -v n="${samples% spp}" -v s="$render" -v w="$size" \
                   'BEGIN { if (s > 0) printf "%.5f", w * w * n / s / 1e6 }') ;;
  esac
  [ -n "$fine" ] || fine=$rate
  feats=$(echo "$R_ERR" | sed -nE 's/.*features: (.*)$/\1/p' | head -1)
  sb=$(du -sb "$cache/$variant/selmlt" | cut -f1)
  pb=$(du -sb "$cache/$variant/pocl" | cut -f1)
  printf '%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,"%s",%s\n' "$name" "$method" "$variant" "$stage" "$rep" \
    "$rate" "$unit" "$fine" "$samples" "$render" "$prog" "$ps" "$R_WALL" "$sb" "$pb" "$relmse" "$ratio" "$feats" \
    "$(cut -d' ' -f1 /proc/loadavg)" >> "$csv"
  printf '  %-18s %-5s %-8s %-6s %-2s %8s %-15s program %-10s %6s s  wall %7s s\n' "$name" "$method" "$variant" \
    "$stage" "$rep" "$rate" "$unit" "$prog" "$ps" "$R_WALL"
}

# compare A B: sets C_REL and C_RATIO
compare() {
  local out
  out=$("$bin" compare "$1" "$2" 2>&1)
  C_REL=$(echo "$out" | sed -n 's/^relMSE //p')
  C_RATIO=$(echo "$out" | sed -n 's/^mean_ratio //p')
}

configs=()
for scene in $scenes; do
  if [ ! -f "$scene" ]; then echo "skipping $scene (not found; set SELMLT_SHARED_DIR)" >&2; continue; fi
  for method in $methods; do configs+=("$scene|$method"); done
done
for scene in $mmlt_scenes; do [ -f "$scene" ] && configs+=("$scene|mmlt"); done

for cfg in "${configs[@]}"; do
  scene=${cfg%|*} method=${cfg#*|}
  name=$(basename "$scene" .gltf)
  cache=$tmp/cache-$name-$method
  if [ "$method" = mmlt ]; then one=(--mutations-per-pixel 1); check=(--mutations-per-pixel "$check_spp")
  else one=(--spp 1); check=(--spp "$check_spp"); fi
  echo "== $name $method"
  # cold build (fresh caches), then the check render at a fixed sample count (warm)
  for v in specialised generic; do
    render "$scene" "$method" "$v" "$tmp/cold.exr" "${one[@]}"
    row "$scene" "$method" "$v" cold 1
    render "$scene" "$method" "$v" "$tmp/check-$v.exr" "${check[@]}" --seed 1
    row "$scene" "$method" "$v" check 1
  done
  compare "$tmp/check-generic.exr" "$tmp/check-specialised.exr"
  rel=$C_REL ratio=$C_RATIO
  echo "  check: generic against specialised, same seed: relMSE $rel, mean ratio $ratio"
  if [ "$rel" != 0 ]; then
    # not identical: the noise scale, from a second seed of the specialised variant
    render "$scene" "$method" specialised "$tmp/check-seed2.exr" "${check[@]}" --seed 2
    compare "$tmp/check-seed2.exr" "$tmp/check-specialised.exr"
    echo "  noise: specialised seed 2 against seed 1: relMSE $C_REL, mean ratio $C_RATIO"
    printf '%s,%s,specialised-seed2,compare,1,,,,,,,,,,,%s,%s,,\n' "$name" "$method" "$C_REL" "$C_RATIO" >> "$csv"
  fi
  printf '%s,%s,generic,compare,1,,,,,,,,,,,%s,%s,,\n' "$name" "$method" "$rel" "$ratio" >> "$csv"
  # one short timed render each: PoCL still generates code for some kernels on the first
  # --time run (the cache grows), which must not fall into the timed pairs
  for v in specialised generic; do
    render "$scene" "$method" "$v" "$tmp/timed.exr" --time 1
    row "$scene" "$method" "$v" warm 1
  done
  # timed pairs, A B A B ...
  for p in $(seq "$pairs"); do
    for v in specialised generic; do
      render "$scene" "$method" "$v" "$tmp/timed.exr" --time "$time_s"
      row "$scene" "$method" "$v" rate "$p"
    done
  done
done
load_end=$(cut -d' ' -f1-3 /proc/loadavg)
elapsed=$(( $(date +%s) - t_start ))
echo "load average at the end: $load_end; $elapsed s"
echo "wrote $csv"

# The summary.
cmdline="bench/specialisation.sh${1:+ $1}${2:+ $2}"
envs=""
for e in SELMLT_SHARED_DIR SCENES METHODS MMLT_SCENES PAIRS TIME SIZE CHECK_SPP SELMLT_DEVICE; do
  [ -n "${!e:-}" ] && envs+="$e=${!e} "
done
python3 - "$csv" "$md" <<EOF
import csv, statistics, sys, os
rows = list(csv.DictReader(open(sys.argv[1])))
md = sys.argv[2]
keep = ""
if os.path.exists(md):
    text = open(md).read()
    i = text.find("\n## Conclusion")
    if i >= 0:
        keep = text[i + 1:]
configs = []
for r in rows:
    k = (r["scene"], r["method"])
    if k not in configs:
        configs.append(k)
def get(k, variant, stage):
    return [r for r in rows if (r["scene"], r["method"]) == k and r["variant"] == variant and r["stage"] == stage]
def f(x, d=3):
    return f"{float(x):.{d}f}" if x not in ("", None) else "-"
out = []
out.append("# Specialised against generic kernels\n")
out.append("Generated by \`bench/specialisation.sh\` (see bench/README.md). Command:\n")
out.append("\`\`\`sh\n${envs}$cmdline\n\`\`\`\n")
out.append("- date: $started, $elapsed s in all")
out.append("- machine: $cpu, $(nproc) cores; device: $device")
out.append("- load average (1, 5, 15 min): $load_start at the start, $load_end at the end; "
           "measurements at nice 0 beside other work")
out.append("- generic = the scene's own defines plus, through SELMLT_CL_OPTIONS, \`$generic\`")
out.append("- ${size}x${size}, timed renders --time $time_s, $pairs pairs interleaved specialised, generic, "
           "specialised, ... with both program caches warm\n")
out.append("| scene | method | features | specialised | generic | unit | ratio spec/gen (median, min-max) "
           "| cold program s spec / gen | cold wall s spec / gen | cache KiB spec / gen (selmlt, PoCL) | check |")
out.append("|---|---|---|---|---|---|---|---|---|---|---|")
for k in configs:
    a = get(k, "specialised", "rate"); b = get(k, "generic", "rate")
    if not a or not b:
        continue
    # PoCL generates a kernel's code for some launch conditions only when it first meets
    # them, which can happen inside a timed render even after the warm-up: its cache then
    # grows. Such a render is timing a compile: leave its pair out.
    def grown(rates, variant):
        prev = get(k, variant, "warm")[0]["pocl_cache_bytes"]
        out = set()
        for x in rates:
            if x["pocl_cache_bytes"] != prev:
                out.add(x["rep"])
            prev = x["pocl_cache_bytes"]
        return out
    bad = grown(a, "specialised") | grown(b, "generic")
    n_all = len(a)
    a = [x for x in a if x["rep"] not in bad]; b = [x for x in b if x["rep"] not in bad]
    ratios = []
    for ra in a:
        rb = [x for x in b if x["rep"] == ra["rep"]]
        if rb and float(rb[0]["rate_fine"]) > 0:
            ratios.append(float(ra["rate_fine"]) / float(rb[0]["rate_fine"]))
    if not ratios:
        continue
    ca = get(k, "specialised", "cold")[0]; cb = get(k, "generic", "cold")[0]
    sa = get(k, "specialised", "rate")[-1]; sb = get(k, "generic", "rate")[-1]
    cmp = get(k, "generic", "compare")[0]
    noise = get(k, "specialised-seed2", "compare")
    if cmp["relmse"] == "0":
        check = "identical"
    else:
        check = f"mean ratio {float(cmp['mean_ratio']):.4f}, relMSE {float(cmp['relmse']):.2g}"
        if noise:
            check += f" (seed 2: {float(noise[0]['mean_ratio']):.4f}, {float(noise[0]['relmse']):.2g})"
    feats = ca["features"]
    out.append(
        f"| {k[0]} | {k[1]} | {feats} | {statistics.median(float(x['rate']) for x in a):.3f} "
        f"| {statistics.median(float(x['rate']) for x in b):.3f} | {a[0]['rate_unit']} "
        f"| {statistics.median(ratios):.3f} ({min(ratios):.3f}-{max(ratios):.3f}) "
        f"{'' if len(ratios) == n_all else f'{len(ratios)} of {n_all} pairs '}"
        f"| {f(ca['program_s'], 2)} / {f(cb['program_s'], 2)} | {f(ca['wall_s'], 1)} / {f(cb['wall_s'], 1)} "
        f"| {int(sa['selmlt_cache_bytes']) // 1024}, {int(sa['pocl_cache_bytes']) // 1024} / "
        f"{int(sb['selmlt_cache_bytes']) // 1024}, {int(sb['pocl_cache_bytes']) // 1024} | {check} |")
out.append("")
out.append("Rates: median over the pairs of the renderer's figure (3 digits printed); a pair where "
           "PoCL's cache grew during a timed render (code generation fell into it) is left out, and "
           "the count of pairs used is shown. Ratio: median over "
           "pairs of specialised / generic in the same pair, from pixels x spp / render s for pt and ibpt "
           "(more digits than the printed rate), from the printed rate for mmlt; > 1 means the specialised "
           "kernel is faster. Cold: first render with empty SELMLT_CACHE_DIR and POCL_CACHE_DIR; "
           "program s is clBuildProgram for every program the method builds, wall s the whole process "
           "(PoCL generates the machine code at the first launch, which is in wall s only). Cache: "
           "bytes in both cache folders after the timed renders (selmlt: the program binaries it caches; "
           "PoCL: bitcode and the kernels' shared objects). Check: generic against specialised at "
           "the same seed and sample count (\`selmlt compare\`).\n")
text = "\n".join(out)
if keep:
    text += "\n" + keep
open(md, "w").write(text)
EOF
echo "wrote $md"
