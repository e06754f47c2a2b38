#!/usr/bin/python3
"""Scale-out: speed-up against the number of MPI ranks (and devices) on one machine, and
the cost of merging the films, from which a model of many machines follows.

Usage:
  bench/scale_out.py [--quick] [--reps N] [--selmlt PATH] [--results DIR]

Part 1, speed-up. The same fixed work (samples, or mutations per pixel) by
  - one process (`selmlt render`, no launcher),
  - `mpirun -np 1` and `mpirun -np 2` (ranks on one machine, each its own PoCL device),
  - one process with `--devices all` over two PoCL devices (POCL_DEVICES="pthread pthread"),
each in two settings: every rank (device) limited to one thread (POCL_MAX_PTHREAD_COUNT=1:
two ranks then have twice the cores of one, the scaling case), and every rank using all
cores (the ranks share them: what remains is the cost of working in step and merging).
Speed-up = wall time of one rank / wall time of the job; the median of --reps runs.

Part 2, merging. `pt` at 1 sample per pixel on 1 and 2 ranks at several resolutions: the
renderer's own `job:` line gives the bytes each member sent in the final merge and the
time it took (the exchange included). The exchanges before every pass (a dozen numbers
per member) are counted and timed by the renderer too (`job:` line, part 1's CSV):
that time includes waiting for the slowest member, so it is the whole cost of working
in step.

Writes bench/results/scale_out/{speedup.csv,merge.csv}. The shebang names
Debian's python3 (numpy from Debian packages).
"""

import argparse
import csv
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

FULL = {"reps": 3, "res": [128, 256, 512, 1024, 2048], "pt_spp": 64, "mmlt_mpp": 64, "size": 256}
QUICK = {"reps": 1, "res": [128, 256], "pt_spp": 16, "mmlt_mpp": 8, "size": 96}

CASES = [
    # name, scene, method arguments (fixed work)
    ("pt", "scenes/cornell-box/cornell-box.gltf", "--method pt --spp {pt_spp}"),
    ("mmlt", "scenes/cornell-box/cornell-box.gltf", "--method mmlt --mutations-per-pixel {mmlt_mpp}"),
    ("selective", "scenes/glass-torus/glass-torus.gltf", "--method selective --spp {pt_spp} --mutations-per-pixel {pt_spp}"),
]


def mpirun():
    m = shutil.which("mpirun") or shutil.which("mpiexec")
    if not m:
        sys.exit("error: no mpirun on PATH (apt-get install openmpi-bin)")
    return [m, "--oversubscribe", "--bind-to", "none"]


def run(cmd, env):
    t0 = time.monotonic()
    p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit("error: %s failed (%d):\n%s" % (" ".join(cmd), p.returncode, p.stderr[-2000:]))
    return wall, p.stderr


def parse(err):
    out = {}
    m = re.search(r"render ([0-9.]+) s", err)
    out["render_s"] = float(m.group(1)) if m else float("nan")
    m = re.search(r"merged in ([0-9.]+) s \(([0-9.]+) MB sent per device\)", err)
    out["merge_s"] = float(m.group(1)) if m else 0.0
    out["merge_mb"] = float(m.group(2)) if m else 0.0
    m = re.search(r"(\d+) exchanges before passes took ([0-9.]+) s", err)
    out["exchanges"] = int(m.group(1)) if m else 0
    out["exchange_s"] = float(m.group(2)) if m else 0.0
    m = re.search(r"shares of the work ([0-9% ]+);", err)
    out["shares"] = m.group(1).strip() if m else ""
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reps", type=int)
    ap.add_argument("--selmlt", default=str(ROOT / "build/src/app/selmlt"))
    ap.add_argument("--results", default=str(ROOT / "bench/results/scale_out"))
    a = ap.parse_args()
    cfg = dict(QUICK if a.quick else FULL)
    if a.reps:
        cfg["reps"] = a.reps
    res_dir = Path(a.results)
    res_dir.mkdir(parents=True, exist_ok=True)
    tmp = res_dir / "tmp"
    tmp.mkdir(exist_ok=True)
    base_env = dict(os.environ)
    if os.getuid() == 0:  # Open MPI refuses root without these
        base_env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    sel = a.selmlt
    mpi = mpirun()

    # Warm the program caches (one device kind, and the two-device set-up).
    for name, scene, margs in CASES:
        args = [sel, "render", str(ROOT / scene), "-o", str(tmp / "warm.exr"), "--width", "32", "--height", "32",
                "--no-progress"] + margs.format(pt_spp=16, mmlt_mpp=2).split()
        run(args, base_env)
        run(args + ["--devices", "all"], dict(base_env, POCL_DEVICES="pthread pthread"))

    # ---- part 1: speed-up ---------------------------------------------------------------------
    rows = []
    for threads in ("1", "all"):
        env = dict(base_env)
        if threads == "1":
            env["POCL_MAX_PTHREAD_COUNT"] = "1"
        for name, scene, margs in CASES:
            common = ["render", str(ROOT / scene), "-o", str(tmp / "s.exr"), "--width", str(cfg["size"]), "--height",
                      str(cfg["size"]), "--no-progress"] + margs.format(**cfg).split()
            configs = [
                ("1 process", [sel] + common, env),
                ("mpirun -np 1", mpi + ["-np", "1", sel] + common, env),
                ("mpirun -np 2", mpi + ["-np", "2", sel] + common, env),
                ("--devices all (2)", [sel] + common + ["--devices", "all"], dict(env, POCL_DEVICES="pthread pthread")),
            ]
            for label, cmd, e in configs:
                walls, renders, shares, exch, exch_s = [], [], "", 0, []
                for _ in range(cfg["reps"]):
                    wall, err = run(cmd, e)
                    p = parse(err)
                    walls.append(wall)
                    renders.append(p["render_s"])
                    shares, exch = p["shares"], p["exchanges"]
                    exch_s.append(p["exchange_s"])
                rows.append({"threads_per_rank": threads, "method": name, "config": label,
                             "wall_s": statistics.median(walls), "render_s": statistics.median(renders),
                             "shares": shares, "exchanges": exch, "exchange_s": statistics.median(exch_s)})
                print("%-4s %-9s %-18s wall %.2f s render %.2f s %s exchanges %d in %.3f s" % (
                    threads, name, label, rows[-1]["wall_s"], rows[-1]["render_s"], shares, exch,
                    rows[-1]["exchange_s"]), flush=True)
    for r in rows:
        ref = next(x for x in rows if x["threads_per_rank"] == r["threads_per_rank"] and x["method"] == r["method"]
                   and x["config"] == "1 process")
        r["speedup_wall"] = ref["wall_s"] / r["wall_s"]
        r["speedup_render"] = ref["render_s"] / r["render_s"]
    with open(res_dir / "speedup.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)

    # ---- part 2: merging ------------------------------------------------------------------------
    merge = []
    for res in cfg["res"]:
        for ranks in (2,):
            cmd = mpi + ["-np", str(ranks), sel, "render", str(ROOT / "scenes/cornell-box/cornell-box.gltf"), "-o",
                         str(tmp / "m.exr"), "--width", str(res), "--height", str(res), "--spp", "1", "--no-progress"]
            ms, mb = [], 0
            for _ in range(cfg["reps"]):
                _, err = run(cmd, base_env)
                p = parse(err)
                ms.append(p["merge_s"])
                mb = p["merge_mb"]
            merge.append({"resolution": res, "ranks": ranks, "pixels": res * res, "merge_mb_per_rank": mb,
                          "merge_s": statistics.median(ms)})
            print("merge %dx%d on %d ranks: %.1f MB per rank in %.3f s" % (res, res, ranks, mb, merge[-1]["merge_s"]),
                  flush=True)
    with open(res_dir / "merge.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(merge[0].keys()))
        w.writeheader()
        w.writerows(merge)
    shutil.rmtree(tmp, ignore_errors=True)
    print("wrote", res_dir)


if __name__ == "__main__":
    main()
