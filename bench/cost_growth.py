#!/usr/bin/python3
"""How cost grows: times `selmlt render` against image resolution, triangle count,
maximum path depth and the number of MMLT chains, and writes one CSV and one plot per
axis.

Usage:
  bench/cost_growth.py [--quick] [--axes res,tris,depth,chains] [--time T] [--reps N]
                       [--selmlt PATH] [--device SPEC] [--results DIR] [--out DIR]
See bench/README.md ("cost_growth.py") for what each axis measures.

Every number is the renderer's own: the stderr summary line (`render X s, N spp, Y M
paths/s`, or for MMLT `... Y M mutations/s`, which leaves the bootstrap out) and the
`program: ... (X s); setup Y s` line (setup = BVH build + upload to the device). The
script adds the whole-process wall time. Before the first timed render of each kernel
variant one tiny render fills the OpenCL program cache; a timed render that still reports
`compiled` is run again, so no point pays for a program build.

The shebang names Debian's python3 on purpose (numpy, matplotlib from Debian packages).
"""

import argparse
import csv
import datetime
import json
import math
import os
import platform
import re
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

# Full run: about 10-12 minutes on the 2-core PoCL machine.
FULL = {
    "time": 3.0,
    "res": [64, 128, 256, 512, 1024],
    "res_methods": ["pt", "ibpt"],
    "tris": [100, 1000, 10000, 100000, 1000000],
    "tri_kinds": ["sphere", "scatter"],
    "tri_size": 256,
    "depth": [1, 2, 4, 8, 16, 32, 64, 128],
    "depth_methods": ["pt", "ibpt"],
    "depth_scenes": ["scenes/bathroom/bathroom.gltf", "scenes/cornell-box/cornell-box.gltf"],
    "depth_size": 256,
    "chains": [256, 1024, 4096, 16384, 65536, 262144],
    "chains_scene": "scenes/cornell-box/cornell-box.gltf",
    "chains_size": 256,
    "chains_bootstrap": 100000,
}
QUICK = {
    "time": 0.5,
    "res": [64, 256],
    "res_methods": ["pt", "ibpt"],
    "tris": [100, 10000],
    "tri_kinds": ["sphere", "scatter"],
    "tri_size": 64,
    "depth": [1, 8],
    "depth_methods": ["pt", "ibpt"],
    "depth_scenes": ["scenes/cornell-box/cornell-box.gltf"],
    "depth_size": 64,
    "chains": [256, 4096],
    "chains_scene": "scenes/cornell-box/cornell-box.gltf",
    "chains_size": 64,
    "chains_bootstrap": 10000,
}

COLUMNS = ["axis", "scene", "method", "width", "height", "triangles", "max_depth", "chains", "rep", "budget_s",
           "wall_s", "overhead_s", "program_s", "setup_s", "render_s", "samples", "rate_M_per_s", "us_per_sample",
           "s_per_spp", "bootstrap_s", "bootstrap_paths", "chains_wanted", "chains_state_MB",
           "mean_chain_length", "device"]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--selmlt", default=str(ROOT / "build/src/app/selmlt"), help="renderer binary")
    p.add_argument("--axes", default="res,tris,depth,chains", help="comma-separated subset of res,tris,depth,chains")
    p.add_argument("--time", type=float, default=None, help="--time per render, s (default 3; --quick 0.5)")
    p.add_argument("--reps", type=int, default=None, help="timed renders per point (default 2; --quick 1)")
    p.add_argument("--device", default=None, help="--device for every render (default: the renderer's choice)")
    p.add_argument("--results", default=str(ROOT / "bench/results/cost_growth"), help="CSV and plot folder")
    p.add_argument("--out", default=str(ROOT / "bench/out/cost_growth"), help="scratch folder (scenes, EXRs)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply image sizes of the tris/depth/chains axes and the chain counts' top by this "
                        "(e.g. 4 on a GPU); resolution axis unchanged")
    p.add_argument("--quick", action="store_true", help="tiny run for smoke-testing (about a minute)")
    p.add_argument("--plot-only", action="store_true", help="redraw the plots from the CSVs in --results")
    return p.parse_args()


# ----------------------------------------------------------------------------------------
# generated scenes: a closed room (box, red and green side walls, ceiling light) with
# either one tessellated sphere or a cloud of small icosahedra, N triangles in all.

def uv_sphere(n_tris, centre, radius):
    """A UV sphere with about n_tris triangles (n_lon = 2 n_lat, 2 n_lon (n_lat - 1) triangles)."""
    n_lat = max(2, int(round(math.sqrt(n_tris / 4.0))))
    n_lon = 2 * n_lat
    th = np.linspace(0, math.pi, n_lat + 1)
    ph = np.linspace(0, 2 * math.pi, n_lon, endpoint=False)
    # interior rings only, poles separately
    t, f = np.meshgrid(th[1:-1], ph, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(f), np.cos(t), -np.sin(t) * np.sin(f)], axis=-1).reshape(-1, 3)
    verts = np.concatenate([[[0, 1, 0]], ring, [[0, -1, 0]]]) * radius + np.asarray(centre)
    idx = []
    r = lambda i, j: 1 + i * n_lon + (j % n_lon)
    j = np.arange(n_lon)
    idx.append(np.stack([np.zeros(n_lon, int), r(0, j), r(0, j + 1)], -1))  # top cap
    for i in range(n_lat - 2):
        a, b, c, d = r(i, j), r(i + 1, j), r(i + 1, j + 1), r(i, j + 1)
        idx.append(np.stack([a, b, c], -1))
        idx.append(np.stack([a, c, d], -1))
    last = len(verts) - 1
    idx.append(np.stack([np.full(n_lon, last), r(n_lat - 2, j + 1), r(n_lat - 2, j)], -1))  # bottom cap
    return verts.astype(np.float32), np.concatenate(idx).astype(np.uint32)


def icosahedron():
    g = (1 + math.sqrt(5)) / 2
    v = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
                  [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], float)
    v /= np.linalg.norm(v[0])
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return v, f


def scatter(n_tris, lo, hi, seed=1):
    """n_tris / 20 icosahedra on a jittered grid filling the box lo..hi, radius 0.35 cell."""
    n = max(1, n_tris // 20)
    ext = np.asarray(hi, float) - np.asarray(lo, float)
    cell = (ext.prod() / n) ** (1 / 3)
    dims = np.maximum(1, np.round(ext / cell)).astype(int)
    while dims.prod() < n:
        dims[np.argmin(dims * cell / ext)] += 1
    rng = np.random.default_rng(seed)
    cells = np.stack(np.meshgrid(*[np.arange(k) for k in dims], indexing="ij"), -1).reshape(-1, 3)
    cells = cells[rng.permutation(len(cells))[:n]]
    size = ext / dims
    radius = 0.35 * size.min()
    centres = lo + (cells + 0.5 + rng.uniform(-0.1, 0.1, cells.shape)) * size
    v, f = icosahedron()
    verts = (centres[:, None, :] + radius * v[None]).reshape(-1, 3)
    idx = (f[None] + 12 * np.arange(n)[:, None, None]).reshape(-1, 3)
    return verts.astype(np.float32), idx.astype(np.uint32)


def quad(a, b, c, d):
    return np.array([a, b, c, d], np.float32), np.array([[0, 1, 2], [0, 2, 3]], np.uint32)


def write_room_scene(path, kind, n_tris):
    """Room x in [-1, 1], y in [0, 2], z in [-1, 1]; camera inside at z = 0.95 looking -z."""
    meshes = []  # (name, verts, idx, material)
    # quads wound so the front faces point into the room (all but the light are double-sided anyway)
    meshes.append(("floor", *quad((-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)), 0))
    meshes.append(("ceiling", *quad((-1, 2, -1), (1, 2, -1), (1, 2, 1), (-1, 2, 1)), 0))
    meshes.append(("back", *quad((-1, 0, -1), (1, 0, -1), (1, 2, -1), (-1, 2, -1)), 0))
    meshes.append(("front", *quad((1, 0, 1), (-1, 0, 1), (-1, 2, 1), (1, 2, 1)), 0))
    meshes.append(("left", *quad((-1, 0, 1), (-1, 0, -1), (-1, 2, -1), (-1, 2, 1)), 1))
    meshes.append(("right", *quad((1, 0, -1), (1, 0, 1), (1, 2, 1), (1, 2, -1)), 2))
    # light: faces down (counter-clockwise seen from below)
    meshes.append(("light", *quad((-0.3, 1.99, -0.3), (0.3, 1.99, -0.3), (0.3, 1.99, 0.3), (-0.3, 1.99, 0.3)), 3))
    body = n_tris - 14
    if kind == "sphere":
        v, f = uv_sphere(body, (0, 0.55, -0.3), 0.45)
    else:
        v, f = scatter(body, (-0.9, 0.05, -0.9), (0.9, 1.5, 0.5))
    meshes.append(("objects", v, f, 4))

    blob = bytearray()
    accessors, views, gl_meshes = [], [], []
    for name, v, f, mat in meshes:
        for arr, target, ctype, typ in ((v, 34962, 5126, "VEC3"), (f.reshape(-1), 34963, 5125, "SCALAR")):
            while len(blob) % 4:
                blob.append(0)
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes, "target": target})
            blob += arr.tobytes()
            acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": int(len(arr)), "type": typ}
            if typ == "VEC3":
                acc["min"] = [float(x) for x in v.min(0)]
                acc["max"] = [float(x) for x in v.max(0)]
            accessors.append(acc)
        gl_meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": len(accessors) - 2},
                                                          "indices": len(accessors) - 1, "material": mat,
                                                          "mode": 4}]})

    def diffuse(name, rgb):
        return {"name": name, "doubleSided": True,
                "pbrMetallicRoughness": {"baseColorFactor": list(rgb) + [1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 1.0},
                "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}

    light = diffuse("light", (0.8, 0.8, 0.8))
    light["doubleSided"] = False
    light["emissiveFactor"] = [1.0, 1.0, 1.0]
    light["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": 15.0}
    nodes = [{"name": m["name"], "mesh": i} for i, m in enumerate(gl_meshes)]
    nodes.append({"name": "camera", "camera": 0, "translation": [0.0, 1.0, 0.95], "rotation": [0, 0, 0, 1]})
    gltf = {
        "asset": {"version": "2.0", "generator": "selmlt bench/cost_growth.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"name": path.stem, "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": [{"name": "camera", "type": "perspective",
                     "perspective": {"yfov": 1.2, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": gl_meshes,
        "materials": [diffuse("white", (0.75, 0.75, 0.75)), diffuse("red", (0.63, 0.065, 0.05)),
                      diffuse("green", (0.14, 0.45, 0.09)), light, diffuse("objects", (0.7, 0.7, 0.7))],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": path.stem + ".bin", "byteLength": len(blob)}],
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.parent / (path.stem + ".bin")).write_bytes(bytes(blob))
    path.write_text(json.dumps(gltf, indent=1))
    return sum(len(f) for _, _, f, _ in meshes)


# ----------------------------------------------------------------------------------------
# running the renderer

RE_TRIS = re.compile(r": (\d+) triangles, \d+ lights, (\d+)x(\d+)")
RE_PROG = re.compile(r"program: (from cache|compiled) \(([0-9.]+) s\); setup ([0-9.]+) s")
RE_OMC = re.compile(r"render ([0-9.]+) s, (\d+) spp, ([0-9.]+) M paths/s")
RE_MMLT = re.compile(r"render ([0-9.]+) s, ([0-9.]+) mutations/px, ([0-9.]+) M mutations/s")
RE_LEN = re.compile(r"^length (\d+): b \S+ chains (\d+)", re.M)
RE_BOOT = re.compile(r"bootstrap of (\d+) paths in ([0-9.]+) s.*?; (\d+) chains")


class Runner:
    def __init__(self, args, out):
        self.args = args
        self.out = out
        self.warm = set()

    def command(self, scene, method, width, depth=None, chains=None, bootstrap=None, budget=None, tiny=False):
        exr = self.out / "render.exr"
        cmd = [self.args.selmlt, "render", str(scene), "-o", str(exr), "--method", method, "--width", str(width),
               "--height", str(width), "--no-progress"]
        if tiny:
            cmd += ["--mutations-per-pixel", "1"] if method in ("mmlt", "mis") else ["--spp", "1"]
        else:
            cmd += ["--time", str(budget)]
        if depth is not None:
            cmd += ["--max-depth", str(depth)]
        if chains is not None:
            cmd += ["--chains", str(chains)]
        if bootstrap is not None:
            cmd += ["--bootstrap", str(bootstrap)]
        if self.args.device is not None:
            cmd += ["--device", self.args.device]
        return cmd

    def run(self, cmd):
        t0 = time.monotonic()
        # SELMLT_DEBUG_MMLT: MMLT prints its chains per path length (-> the chains' state bytes)
        env = dict(os.environ, SELMLT_DEBUG_MMLT="1")
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        wall = time.monotonic() - t0
        if p.returncode != 0:
            sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr))
        return p.stderr, wall

    def warm_up(self, scene, method, key=None):
        key = key or (str(scene), method)
        if key in self.warm:
            return
        self.run(self.command(scene, method, 16, tiny=True))
        self.warm.add(key)

    def point(self, axis, scene, method, width, rep, depth=None, chains=None, bootstrap=None, budget=None):
        budget = budget or self.args.time
        cmd = self.command(scene, method, width, depth, chains, bootstrap, budget)
        for attempt in range(2):
            err, wall = self.run(cmd)
            prog = RE_PROG.search(err)
            if prog and prog.group(1) == "from cache":
                break
            print("  (program was compiled: measuring again)", flush=True)
        tris = RE_TRIS.search(err)
        row = {"axis": axis, "scene": Path(scene).stem, "method": method, "width": width, "height": width,
               "triangles": int(tris.group(1)) if tris else "", "max_depth": depth if depth is not None else 64,
               "chains": "", "rep": rep, "budget_s": budget, "wall_s": "%.3f" % wall,
               "program_s": prog.group(2) if prog else "", "setup_s": prog.group(3) if prog else "",
               "bootstrap_s": "", "bootstrap_paths": ""}
        m = RE_MMLT.search(err) if method in ("mmlt", "mis") else RE_OMC.search(err)
        if not m:
            sys.exit("no summary line in the output of %s:\n%s" % (" ".join(cmd), err))
        render_s, samples, rate = float(m.group(1)), float(m.group(2)), float(m.group(3))
        row.update(render_s=render_s, samples=samples, rate_M_per_s=rate, overhead_s="%.3f" % (wall - render_s),
                   us_per_sample="%.5g" % (1.0 / rate if rate > 0 else float("nan")))
        if method in ("mmlt", "mis"):
            b = RE_BOOT.search(err)
            if b:
                row.update(bootstrap_paths=int(b.group(1)), bootstrap_s=float(b.group(2)), chains=int(b.group(3)))
            # chain state on the device: MmltChain (96 bytes) + 3 streams x (4 n + 6) PssCoords
            # (16 bytes) per chain of n segments (include/selmlt/device_types.h)
            per_len = [(int(n), int(c)) for n, c in RE_LEN.findall(err)]
            if per_len:
                row["chains_state_MB"] = "%.4g" % (sum(c * (96 + 3 * (4 * n + 6) * 16) for n, c in per_len) / 1e6)
                row["mean_chain_length"] = "%.3g" % (sum(n * c for n, c in per_len) / max(1, sum(c for _, c in per_len)))
            # seconds per mutation per pixel: the mutating time over mutations/px
            mut_s = render_s - (row["bootstrap_s"] or 0)
            row["s_per_spp"] = "%.5g" % (mut_s / samples if samples > 0 else float("nan"))
        else:
            row["s_per_spp"] = "%.5g" % (render_s / samples if samples > 0 else float("nan"))
        return row


# ----------------------------------------------------------------------------------------
# axes

def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})


def log(row, extra=""):
    print("  %-6s %-22s %-5s %5dx%-5d tris %-8s depth %-4s chains %-7s  %8.3f M/s  %.3g s/spp  wall %.1f s%s" % (
        row["axis"], row["scene"], row["method"], row["width"], row["height"], row["triangles"], row["max_depth"],
        row["chains"], row["rate_M_per_s"], float(row["s_per_spp"]), float(row["wall_s"]), extra), flush=True)


def axis_res(cfg, run, reps):
    scene = ROOT / "scenes/cornell-box/cornell-box.gltf"
    rows = []
    for method in cfg["res_methods"]:
        run.warm_up(scene, method)
        for w in cfg["res"]:
            for rep in range(reps):
                r = run.point("res", scene, method, w, rep)
                rows.append(r)
                log(r)
    return rows


def axis_tris(cfg, run, reps, out):
    rows = []
    for kind in cfg["tri_kinds"]:
        for n in cfg["tris"]:
            path = out / "scenes" / ("%s-%d" % (kind, n)) / ("%s-%d.gltf" % (kind, n))
            t0 = time.monotonic()
            actual = write_room_scene(path, kind, n)
            gen = time.monotonic() - t0
            # every generated scene has the same features, so one warm-up serves all
            run.warm_up(path, "pt", key=("room", "pt"))
            for rep in range(reps):
                r = run.point("tris", path, "pt", cfg["tri_size"], rep)
                r["scene"] = "room-" + kind
                rows.append(r)
                log(r, "  setup %s s (generated %d in %.1f s)" % (r["setup_s"], actual, gen))
    return rows


def axis_depth(cfg, run, reps):
    rows = []
    for s in cfg["depth_scenes"]:
        scene = ROOT / s
        for method in cfg["depth_methods"]:
            run.warm_up(scene, method)
            for d in cfg["depth"]:
                for rep in range(reps):
                    r = run.point("depth", scene, method, cfg["depth_size"], rep, depth=d)
                    rows.append(r)
                    log(r)
    return rows


def axis_chains(cfg, run, reps):
    scene = ROOT / cfg["chains_scene"]
    rows = []
    run.warm_up(scene, "mmlt")
    for c in cfg["chains"]:
        for rep in range(reps):
            r = run.point("chains", scene, "mmlt", cfg["chains_size"], rep, chains=c,
                          bootstrap=cfg["chains_bootstrap"])
            r["chains_wanted"] = c
            rows.append(r)
            log(r, "  bootstrap %s paths %s s; state %s MB" % (r["bootstrap_paths"], r["bootstrap_s"],
                                                              r.get("chains_state_MB")))
    return rows


# ----------------------------------------------------------------------------------------
# plots

def plots(results, axis, rows, device):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plot for %s" % axis)
        return

    def groups(keys):
        g = {}
        for r in rows:
            g.setdefault(tuple(r[k] for k in keys), []).append(r)
        return g

    def mean_by(rs, x, y):
        """y of the fastest rep at each x: the one least slowed by other load on the machine."""
        d = {}
        for r in rs:
            k = float(r[x])
            if k not in d or float(r["rate_M_per_s"]) > float(d[k]["rate_M_per_s"]):
                d[k] = r
        xs = sorted(d)
        return xs, [float(d[k][y]) for k in xs]

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    if axis == "res":
        for (m,), rs in groups(["method"]).items():
            for r in rs:
                r["pixels"] = r["width"] * r["height"]
            xs, ys = mean_by(rs, "pixels", "s_per_spp")
            axs[0].loglog(xs, ys, "o-", label=m)
            xs, ys = mean_by(rs, "pixels", "rate_M_per_s")
            axs[1].semilogx(xs, ys, "o-", label=m)
        axs[0].set(xlabel="pixels (square image)", ylabel="seconds per sample per pixel",
                   title="time of one spp over the image (cornell-box)")
        axs[1].set(xlabel="pixels", ylabel="M paths/s", title="throughput")
    elif axis == "tris":
        for (s,), rs in groups(["scene"]).items():
            xs, ys = mean_by(rs, "triangles", "us_per_sample")
            axs[0].loglog(xs, ys, "o-", label=s)
            xs, ys = mean_by(rs, "triangles", "setup_s")
            axs[1].loglog(xs, ys, "o-", label=s + " setup (BVH+upload)")
            xs, ys = mean_by(rs, "triangles", "overhead_s")
            axs[1].loglog(xs, ys, "s--", label=s + " wall - render (load, setup, program, write)")
        axs[0].set(xlabel="triangles", ylabel="microseconds per path (pt, depth 64)", title="path cost")
        axs[1].set(xlabel="triangles", ylabel="seconds", title="setup and load")
    elif axis == "depth":
        for (s, m), rs in groups(["scene", "method"]).items():
            xs, ys = mean_by(rs, "max_depth", "us_per_sample")
            axs[0].loglog(xs, ys, "o-", label="%s %s" % (s, m), base=2)
            xs, ys = mean_by(rs, "max_depth", "rate_M_per_s")
            axs[1].semilogx(xs, ys, "o-", label="%s %s" % (s, m), base=2)
        axs[0].set(xlabel="--max-depth", ylabel="microseconds per path", title="path cost against max depth")
        axs[1].set(xlabel="--max-depth", ylabel="M paths/s", title="throughput")
    elif axis == "chains":
        xs, ys = mean_by(rows, "chains", "rate_M_per_s")
        axs[0].semilogx(xs, ys, "o-", label="mmlt mutations/s", base=2)
        xs, ys = mean_by(rows, "chains", "bootstrap_s")
        axs[1].loglog(xs, ys, "o-", label="bootstrap + chain start, s", base=2)
        if all(r.get("chains_state_MB") for r in rows):
            xs, ys = mean_by(rows, "chains", "chains_state_MB")
            axs[1].loglog(xs, ys, "s--", label="chain state, MB", base=2)
        axs[0].set(xlabel="chains (as placed)", ylabel="M mutations/s", title="MMLT throughput (cornell-box)")
        axs[1].set(xlabel="chains (as placed)", ylabel="s / MB", title="bootstrap time and chain memory")
    for a in axs:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("selmlt cost growth: %s  [%s]" % (axis, device[:90]), fontsize=9)
    fig.tight_layout()
    fig.savefig(results / ("%s.png" % axis), dpi=110)
    plt.close(fig)


def main():
    args = parse_args()
    cfg = dict(QUICK if args.quick else FULL)
    if args.time is None:
        args.time = cfg["time"]
    if args.reps is None:
        args.reps = 1 if args.quick else 2
    if args.scale != 1.0:
        for k in ("tri_size", "depth_size", "chains_size"):
            cfg[k] = int(cfg[k] * args.scale)
        cfg["chains"] = list(cfg["chains"])
        top = cfg["chains"][-1]
        limit = min(top * args.scale, 16777216)
        while top * 4 <= limit:
            top *= 4
            cfg["chains"].append(top)
    results = Path(args.results)
    out = Path(args.out)
    results.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    run = Runner(args, out)
    axes = [a for a in args.axes.split(",") if a]
    if args.plot_only:
        for axis in axes:
            path = results / ("%s.csv" % axis)
            if path.exists():
                with open(path) as f:
                    rows = list(csv.DictReader(f))
                for r in rows:
                    for k in ("width", "height", "triangles", "max_depth", "chains"):
                        r[k] = int(r[k]) if r[k] else r[k]
                    r["budget_s"] = float(r["budget_s"])
                    if not r.get("overhead_s"):
                        r["overhead_s"] = float(r["wall_s"]) - float(r["render_s"])
                plots(results, axis, rows, rows[0].get("device", "?") if rows else "?")
        return
    start = time.monotonic()
    with open("/proc/loadavg") as f:
        load0 = f.read().split()[:3]
    # the device each render ran on, from a tiny render's summary
    err, _ = run.run(run.command(ROOT / "scenes/cornell-box/cornell-box.gltf", "pt", 8, tiny=True))
    dev = re.search(r"device: (.*)", err)
    device = dev.group(1) if dev else "?"
    print("device: %s\nload average at start: %s" % (device, " ".join(load0)), flush=True)
    for axis in axes:
        print("axis %s" % axis, flush=True)
        if axis == "res":
            rows = axis_res(cfg, run, args.reps)
        elif axis == "tris":
            rows = axis_tris(cfg, run, args.reps, out)
        elif axis == "depth":
            rows = axis_depth(cfg, run, args.reps)
        elif axis == "chains":
            rows = axis_chains(cfg, run, args.reps)
        else:
            sys.exit("unknown axis %r (res, tris, depth, chains)" % axis)
        for r in rows:
            r["device"] = device
        write_csv(results / ("%s.csv" % axis), rows)
        plots(results, axis, rows, device)
    with open("/proc/loadavg") as f:
        load1 = f.read().split()[:3]
    meta = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "device": device,
            "host": platform.node(), "cpus": os.cpu_count(), "load_start": " ".join(load0),
            "load_end": " ".join(load1), "command": " ".join(sys.argv), "seconds": round(time.monotonic() - start, 1),
            "time_per_point": args.time, "reps": args.reps, "quick": args.quick, "axes": axes}
    # one entry per axis: a later run of some axes keeps the others' record
    path = results / "run.json"
    try:
        runs = json.loads(path.read_text())
        if "axes" in runs:  # the older format: one record for all axes
            runs = {a: runs for a in runs["axes"]}
    except (OSError, ValueError):
        runs = {}
    for a in axes:
        runs[a] = meta
    path.write_text(json.dumps(runs, indent=1) + "\n")
    print("done in %.0f s; load average at end: %s; results in %s" % (meta["seconds"], meta["load_end"], results))


if __name__ == "__main__":
    main()
