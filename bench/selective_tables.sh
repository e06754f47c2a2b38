#!/bin/bash
# The selective-MLT paper's comparison (METHOD.md section 6), at equal time, on the
# project's four paper-like scenes and on CornellBox-Sphere: the OMC method alone, MMLT,
# the selective method and Kelemen's MIS combination, LDR MSE and HDR MSE against a
# reference (Tungsten's for CornellBox-Sphere; ours, IBPT at REF_TIME, for the others).
# Writes OUT/{paper-ibpt,paper-lt,shared}/time_vs_error.csv, plots and pictures (every
# image and mask) through bench/time_vs_error.py.
#
#   bench/selective_tables.sh [BUDGET_S=30] [REF_TIME_S=420] [OUT=bench/out/selective]
set -euo pipefail
cd "$(dirname "$0")/.."
budget=${1:-30}
ref_time=${2:-420}
out=${3:-bench/out/selective}
tve() { /usr/bin/python3 bench/time_vs_error.py --budgets "$budget" --ref-time "$ref_time" --pictures "$@"; }
# The paper pairs IBPT with MMLT for the glass torus and the water, LT with MMLT for the
# floor lamps and the bathroom.
tve --methods ibpt,mmlt,selective,selective-auto,mis --size 128 --out "$out/paper-ibpt" \
    --scenes scenes/glass-torus/glass-torus.gltf scenes/water-pool/water-pool.gltf
tve --methods lt,ibpt,mmlt,selective-lt,selective-lt-auto,selective,mis --size 128 --out "$out/paper-lt" \
    --scenes scenes/floor-lamps/floor-lamps.gltf scenes/bathroom/bathroom.gltf
tve --methods ibpt,mmlt,selective,selective-auto,mis --budgets "$((2 * budget))" --out "$out/shared" \
    --scenes ../shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf
