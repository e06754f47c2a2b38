#!/bin/bash
# The selective method's trial (--mmlt-gate) at equal time (bench/RESULTS.md, "The measured
# trial"): 128x128, 30 s, seed 1 on six scenes, seed 2 on the three whose mask flags pixels.
# REFS: a folder with NAME-128x128.exr for bathroom and floor-lamps (bench/refs/) and the
# water pool and glass torus (IBPT halves beside the checkout, bench/refs/NOISE.md: too
# noisy to judge relMSE there). Usage: bench/selective_gate.sh REFS
set -e
cd "$(dirname "$0")/.."
REFS=${1:?usage: bench/selective_gate.sh REFS}
S="scenes/bathroom/bathroom.gltf scenes/floor-lamps/floor-lamps.gltf ../shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf ../shared/scenes/conv-cornell-box-measured/cornell-box.gltf scenes/water-pool/water-pool.gltf scenes/glass-torus/glass-torus.gltf"
bench/time_vs_error.py --methods pt,ibpt,selective,selective-ungated --budgets 30 --size 128x128 --scenes $S --refs "$REFS" --seed 1 --out bench/out/gate-seed1
bench/time_vs_error.py --methods ibpt,selective --budgets 30 --size 128x128 --scenes scenes/bathroom/bathroom.gltf scenes/water-pool/water-pool.gltf scenes/glass-torus/glass-torus.gltf --refs "$REFS" --seed 2 --out bench/out/gate-seed2
