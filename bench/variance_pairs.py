#!/usr/bin/python3
"""Error without a reference: each method (or variant) renders a scene twice with
independent seeds at the same budget, and the two renders are compared with each other
(`selmlt compare A B`). For unbiased estimators E[(A - B)^2] = 2 Var, so relMSE(A, B) / 2
is one render's relative variance (the denominator B^2 + 0.01 is noisy, equally so for
the methods compared), and efficiency = 2 / (relMSE(A, B) x wall seconds). This ranks
changes that keep the mean (a sample source, a roulette rule) on scenes with no strong
reference; bias needs time_vs_error.py and a reference.

Usage:
  bench/variance_pairs.py --methods pt,pt-hash,ibpt,ibpt-hash [--time 10 | --spp 64]
                          [--scenes F.gltf ...] [--size 128x128] [--out CSV]
Method variants are those of time_vs_error.py (METHOD_VARIANTS).
"""

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from time_vs_error import METHOD_VARIANTS  # noqa: E402

DEFAULT_SCENES = ["scenes/cornell-box/cornell-box.gltf", "scenes/glass-torus/glass-torus.gltf",
                  "scenes/floor-lamps/floor-lamps.gltf", "scenes/bathroom/bathroom.gltf",
                  "scenes/water-pool/water-pool.gltf",
                  "../shared/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf",
                  "../shared/scenes/conv-cornell-box-measured/cornell-box.gltf"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--methods", default="pt,pt-hash,ibpt,ibpt-hash")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--time", type=float, default=None, help="seconds per render")
    g.add_argument("--spp", type=int, default=None, help="samples per pixel per render")
    p.add_argument("--scenes", nargs="*", default=None)
    p.add_argument("--size", default="128x128")
    p.add_argument("--seeds", default="11,12", help="the two seeds")
    p.add_argument("--out", default=None, help="CSV to write (default: print only)")
    p.add_argument("--selmlt", default=str(ROOT / "build/src/app/selmlt"))
    a = p.parse_args()
    if a.time is None and a.spp is None:
        a.time = 10.0
    w, h = a.size.split("x")
    seeds = a.seeds.split(",")
    scenes = a.scenes or [str((ROOT / s).resolve()) for s in DEFAULT_SCENES]
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="selmlt-pairs-"))
    for scene in scenes:
        if not Path(scene).exists():
            print(f"skip {scene}: not found", flush=True)
            continue
        for method in a.methods.split(","):
            base, extra = METHOD_VARIANTS.get(method, (method, []))
            walls, outs = [], []
            for seed in seeds:
                out = tmp / f"{method}-{seed}.exr"
                cmd = [a.selmlt, "render", scene, "-o", str(out), "--method", base, "--width", w, "--height", h,
                       "--seed", seed, "--no-progress"] + extra
                cmd += ["--time", str(a.time)] if a.time is not None else ["--spp", str(a.spp)]
                t0 = time.monotonic()
                r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                walls.append(time.monotonic() - t0)
                if r.returncode != 0:
                    sys.exit(f"error: {' '.join(cmd)}: {r.stderr.strip().splitlines()[-1]}")
                outs.append(out)
            c = subprocess.run([a.selmlt, "compare", str(outs[0]), str(outs[1])], stdout=subprocess.PIPE, text=True)
            vals = dict(l.split() for l in c.stdout.splitlines() if len(l.split()) == 2)
            wall = sum(walls) / len(walls)
            rel = float(vals["relMSE"]) / 2
            row = {"scene": Path(scene).stem, "method": method, "budget": a.time or a.spp, "wall_s": f"{wall:.2f}",
                   "rel_var": f"{rel:.4g}", "ldr_var": f"{float(vals['LDR_MSE']) / 2:.4g}",
                   "efficiency": f"{1.0 / (rel * wall):.4g}" if rel > 0 else ""}
            rows.append(row)
            print(" ".join(f"{k} {v}" for k, v in row.items()), flush=True)
    if a.out:
        with open(a.out, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            wr.writeheader()
            wr.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
