#!/usr/bin/python3
"""Run time against error: renders each scene with each method for several time budgets,
measures the error against a reference with `selmlt compare`, writes one CSV row per
render and one log-log plot (relMSE against wall time) per scene, with Tungsten's figures
from ../shared/refs/peers.csv for the shared scenes.

Usage:
  bench/time_vs_error.py [--methods pt,lt,ibpt] [--budgets 5,10,30,60] [--scenes F.gltf ...]
                         [--size WxH] [--out DIR] [--selmlt PATH] [--quick]
See bench/README.md ("time_vs_error.py") for what it measures and how the reference is
chosen.

The shebang names Debian's python3 on purpose: numpy and matplotlib come from the Debian
packages (python3-numpy, python3-matplotlib), which another python3 on PATH (pyenv, a
venv) does not see.
"""

import argparse
import csv
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Same leading columns as ../shared/refs/peers.csv, so both can be read by one reader.
COLUMNS = ["scene", "renderer", "integrator", "budget_s", "wall_s", "spp", "relMSE", "MSE", "LDR_MSE",
           "mean_ratio", "reference", "width", "height", "paths_per_s", "efficiency"]

# The size every peers.csv row was rendered at (refs/README.md). Error depends on the
# image size (fewer pixels = more samples each at equal time), so peers are drawn only
# next to our renders of the same size.
PEERS_SIZE = (256, 256)

# The shared scenes with a Tungsten reference, rendered at the reference's size by default.
SHARED_DEFAULT_SCENES = ["conv-CornellBox-Sphere/CornellBox-Sphere.gltf",
                         "conv-cornell-box-measured/cornell-box.gltf"]
SHARED_DEFAULT_SIZE = (256, 256)
# The project's own scenes are slower per path (long paths in closed rooms) and have no
# independent reference, so they default to a smaller image.
PROJECT_DEFAULT_SIZE = (128, 128)

# selmlt's exit code for bad input; with "--method" in its message it means the build
# does not know the method (CLI11: "--method: ibpt not in {pt}").
EXIT_INPUT = 2

# A reference must not share its random numbers with the renders it judges: with the
# same seed a short render is a prefix of the reference and its error comes out too low.
DEFAULT_REF_SEED = 1000003


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--selmlt", default=str(ROOT / "build/src/app/selmlt"), help="renderer binary")
    p.add_argument("--methods", default="pt", help="comma-separated methods, passed to --method as they are")
    p.add_argument("--budgets", default=None, help="comma-separated time budgets in seconds (default 5,10,30,60)")
    p.add_argument("--scenes", nargs="+", default=None,
                   help="glTF files (default: the two shared scenes with references, then scenes/*/*.gltf)")
    p.add_argument("--size", default=None,
                   help="WxH (or N for NxN) for every scene; default 256x256 for scenes with a Tungsten "
                        "reference, 128x128 for the others")
    p.add_argument("--seed", type=int, default=None, help="--seed for the timed renders (default: the renderer's)")
    p.add_argument("--ref-method", default="ibpt", help="method for references we make (falls back to pt)")
    p.add_argument("--ref-time", type=float, default=None, help="budget of references we make, s (default 600)")
    p.add_argument("--ref-seed", type=int, default=DEFAULT_REF_SEED, help="--seed for references we make")
    p.add_argument("--refs", default=None,
                   help="folder of references made beforehand (bench/refs/, made by bench/make_refs.sh, their noise in "
                        "bench/refs/NOISE.md): NAME-WxH.exr is used for scene NAME at WxH, before Tungsten's")
    p.add_argument("--shared", default=os.environ.get("SELMLT_SHARED_DIR", str(ROOT.parent / "shared")),
                   help="shared folder with scenes/ and refs/ (default $SELMLT_SHARED_DIR or ../shared)")
    p.add_argument("--out", default=str(ROOT / "bench/out/time_vs_error"), help="output folder")
    p.add_argument("--keep-renders", action="store_true", help="keep every render's EXR under OUT/renders")
    p.add_argument("--pictures", action="store_true",
                   help="write every timed render's PNG (and the selective method's mask picture) under OUT/pictures")
    p.add_argument("--quick", action="store_true",
                   help="smoke test: budgets 2,4 s, 128x128, the project Cornell box and CornellBox-Sphere, "
                        "15 s references (each of these unless given explicitly)")
    a = p.parse_args()

    if a.quick:
        a.budgets = a.budgets or "2,4"
        a.size = a.size or "128x128"
        a.ref_time = a.ref_time or 15.0
        if a.scenes is None:
            a.scenes = [str(ROOT / "scenes/cornell-box/cornell-box.gltf"),
                        str(Path(a.shared) / "scenes" / SHARED_DEFAULT_SCENES[0])]
    a.budgets = [float(b) for b in (a.budgets or "5,10,30,60").split(",") if b]
    a.methods = [m for m in a.methods.split(",") if m]
    a.ref_time = a.ref_time or 600.0
    if a.size:
        w, _, h = a.size.lower().partition("x")
        a.size = (int(w), int(h or w))
    if a.seed is not None and a.seed == a.ref_seed:
        p.error("--seed and --ref-seed must differ (a reference must be independent of the renders)")
    # Scenes may be given comma-separated as well as space-separated.
    if a.scenes is not None:
        a.scenes = [s for arg in a.scenes for s in arg.split(",") if s]
    return a


def fmt_num(x):
    """5.0 -> '5', 2.5 -> '2.5': budgets as peers.csv writes them, and in file names."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def is_under(path, folder):
    try:
        Path(path).resolve().relative_to(Path(folder).resolve())
        return True
    except ValueError:
        return False


class Scene:
    def __init__(self, path, name, size, tungsten_ref):
        self.path = path
        self.name = name
        self.width, self.height = size
        self.tungsten_ref = tungsten_ref  # Path of the shared reference, or None
        self.reference = None             # Path of the reference in use
        self.reference_label = None       # what the CSV's reference column says


def tungsten_reference(scene_path, size, shared):
    """The shared Tungsten reference for this scene at this size, if there is one. Only
    files under the shared scenes folder qualify: the project has a scene of its own called
    cornell-box, which is not the scene cornell-box-tungsten-*.exr shows."""
    if size[0] != size[1] or not is_under(scene_path, Path(shared) / "scenes"):
        return None
    ref = Path(shared) / "refs" / f"{Path(scene_path).stem}-tungsten-{size[0]}.exr"
    return ref if ref.exists() else None


def build_scene_list(a):
    shared_scenes = Path(a.shared) / "scenes"
    paths = a.scenes
    if paths is None:
        paths = [str(shared_scenes / s) for s in SHARED_DEFAULT_SCENES]
        paths += sorted(str(p) for p in (ROOT / "scenes").glob("*/*.gltf"))
    # Names of the shared scenes that have references (and peers): a project scene with
    # the same stem gets "project-" in front, so that its rows and plot are never taken
    # for the shared scene's or compared with Tungsten's.
    shared_names = {p.name.split("-tungsten-")[0] for p in (Path(a.shared) / "refs").glob("*-tungsten-*.exr")}
    scenes = []
    for p in paths:
        if not Path(p).is_file():
            sys.exit(f"error: scene {p} not found")
        shared = is_under(p, shared_scenes)
        name = Path(p).stem
        if not shared and name in shared_names:
            name = "project-" + name
        if a.size:
            size = a.size
        else:
            ref = tungsten_reference(p, SHARED_DEFAULT_SIZE, a.shared)
            size = SHARED_DEFAULT_SIZE if ref else PROJECT_DEFAULT_SIZE
        scenes.append(Scene(p, name, size, tungsten_reference(p, size, a.shared)))
    if len({s.name for s in scenes}) != len(scenes):
        sys.exit("error: two scenes with the same name (glTF file stem); give them distinct file names")
    return scenes


class RenderRun:
    def __init__(self, rc, wall_s, stderr):
        self.rc = rc
        self.wall_s = wall_s
        self.stderr = stderr
        self.spp = None
        self.paths_per_s = None

    def method_rejected(self):
        return self.rc == EXIT_INPUT and "--method" in self.stderr

    def last_error(self):
        lines = [l for l in self.stderr.strip().splitlines() if l.strip()]
        return lines[-1] if lines else f"exit code {self.rc}"


# Method names of --methods that stand for a method with options (the CSV's integrator
# column keeps the name given).
METHOD_VARIANTS = {
    "selective-lt": ("selective", ["--omc", "lt"]),
    "selective-binary": ("selective", ["--composite", "binary"]),
    "selective-lt-binary": ("selective", ["--omc", "lt", "--composite", "binary"]),
    "selective-auto": ("selective", ["--mcmc-share", "auto"]),
    "selective-omcnorm": ("selective", ["--mmlt-normalisation", "omc"]),
    "selective-lt-omcnorm": ("selective", ["--omc", "lt", "--mmlt-normalisation", "omc"]),
    "selective-lt-auto": ("selective", ["--omc", "lt", "--mcmc-share", "auto"]),
    "selective-paper": ("selective", ["--mask", "paper"]),
    # MMLT wherever the mask says, without the measured trial (--mmlt-gate measured).
    "selective-ungated": ("selective", ["--mmlt-gate", "mask"]),
    "selective-omcauto": ("selective", ["--omc", "auto"]),
    "selective-ibpt": ("selective", ["--omc", "ibpt"]),
    "selective-binary-omcnorm": ("selective", ["--composite", "binary", "--mmlt-normalisation", "omc"]),
    "selective-lt-paper": ("selective", ["--omc", "lt", "--mask", "paper"]),
    # The independent hashed numbers the OMC methods used before Sobol became the default.
    "pt-hash": ("pt", ["--sampler", "hash"]),
    "lt-hash": ("lt", ["--sampler", "hash"]),
    "ibpt-hash": ("ibpt", ["--sampler", "hash"]),
    "selective-hash": ("selective", ["--sampler", "hash"]),
}


def render(a, scene, out, method, seconds=None, spp=None, width=None, height=None, seed=None, pictures=None):
    base, extra = METHOD_VARIANTS.get(method, (method, []))
    if pictures is not None:
        stem = Path(out).with_suffix("").name
        extra = extra + ["--png", str(pictures / f"{stem}.png")]
        if base == "selective":
            extra += ["--mask-png", str(pictures / f"{stem}-mask.png")]
    cmd = [a.selmlt, "render", scene.path, "-o", str(out), "--method", base,
           "--width", str(width or scene.width), "--height", str(height or scene.height), "--no-progress"] + extra
    if seconds is not None:
        cmd += ["--time", fmt_num(seconds)]
    elif base in ("mmlt", "mis"):
        cmd += ["--mutations-per-pixel", str(spp)]
    elif base == "selective":
        # At least the mask's 16 samples per pixel.
        cmd += ["--spp", str(max(16, spp)), "--mutations-per-pixel", str(spp)]
    else:
        cmd += ["--spp", str(spp)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    # Whole-process wall time, like peers.csv's wall_s: loading, BVH, program and EXR
    # writing included, not only the renderer's sampling time.
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    run = RenderRun(p.returncode, time.monotonic() - t0, p.stderr)
    if run.rc == 0:
        # The summary line: "... render 5.01 s, 123 spp, 1.210 M paths/s". spp also sits
        # in the EXR's selmlt:spp attribute, which a method with another summary may
        # still write; paths/s only in the summary.
        m = re.search(r"render [0-9.]+ s, (\d+) spp, ([0-9.eE+-]+) M paths/s", run.stderr)
        # MMLT has no samples per pixel: its spp column holds mutations per pixel and its
        # paths/s the mutations per second, from its own summary line.
        mm = re.search(r"([0-9.]+) mutations/px, ([0-9.eE+-]+) M mutations/s", run.stderr)
        # The selective method's: its OMC method's samples per pixel (MMLT's may be none).
        ms = re.search(r"render [0-9.]+ s: \w+ (\d+) spp in", run.stderr)
        if ms:
            run.spp = int(ms.group(1))
        elif mm:
            run.spp = float(mm.group(1))
            run.paths_per_s = float(mm.group(2)) * 1e6
        elif m:
            run.spp = int(m.group(1))
            run.paths_per_s = float(m.group(2)) * 1e6
        else:
            run.spp = exr_attributes(out).get("selmlt:spp")
    return run


def exr_attributes(path):
    """String attributes of an OpenEXR file's (first) header, e.g. selmlt:spp. Reads the
    header by hand: the stdlib has no EXR reader and this avoids another package."""
    attrs = {}
    try:
        with open(path, "rb") as f:
            data = f.read(1 << 16)
    except OSError:
        return attrs
    if data[:4] != b"\x76\x2f\x31\x01":
        return attrs
    pos = 8  # magic number, version and flags
    while pos < len(data) and data[pos] != 0:
        name_end = data.index(b"\0", pos)
        type_end = data.index(b"\0", name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        value = data[type_end + 5:type_end + 5 + size]
        if data[name_end + 1:type_end] == b"string":
            attrs[data[pos:name_end].decode()] = value.decode(errors="replace")
        pos = type_end + 5 + size
    return attrs


def compare(a, test, ref):
    """Error of `test` against `ref` as `selmlt compare` prints it, so that the metrics are
    the project's one implementation (the same definitions as peers.csv)."""
    p = subprocess.run([a.selmlt, "compare", str(test), str(ref)], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    vals = dict(re.findall(r"^(relMSE|MSE|LDR_MSE|mean_ratio) (\S+)$", p.stdout, re.M))
    if p.returncode != 0 or len(vals) != 4:
        raise RuntimeError(f"selmlt compare {test} {ref}: {(p.stderr or p.stdout).strip()}")
    return vals


class Warmups:
    """One tiny render per (scene, method) before any timed one, so that every timed run
    finds the OpenCL program in the renderer's cache (a first build takes seconds and would
    land in the smallest budget's wall time). It also tells whether the build knows the
    method, in about a second instead of a whole budget."""

    def __init__(self, a, tmp):
        self.a, self.tmp, self.done = a, tmp, {}

    def run(self, scene, method):
        key = (scene.path, method)
        if key not in self.done:
            self.done[key] = render(self.a, scene, Path(self.tmp) / "warmup.exr", method, spp=1, width=16, height=16)
        return self.done[key]


def ensure_reference(a, scene, warm):
    """Sets scene.reference: the shared Tungsten one where it exists, else one of ours made
    with the best method at a long budget and cached under OUT/refs. Returns False when
    there is none."""
    # A reference made beforehand comes first: Tungsten's (1.2e-4 and 2.0e-4 relMSE of
    # their own at 256x256) cannot judge renders of 60 s, whose errors are a few times that;
    # bench/refs/NOISE.md has the noise of ours.
    if a.refs:
        given = Path(a.refs) / f"{scene.name}-{scene.width}x{scene.height}.exr"
        if given.exists():
            scene.reference = given
            scene.reference_label = f"refs/{given.name}"
            return True
    if scene.tungsten_ref:
        scene.reference = scene.tungsten_ref
        scene.reference_label = f"tungsten-{scene.width}"
        return True
    method = a.ref_method
    w = warm.run(scene, method)
    if w.method_rejected() and method != "pt":
        print(f"  reference: this selmlt rejects --method {method}; using pt", flush=True)
        method = "pt"
        w = warm.run(scene, method)
    if w.rc != 0:
        print(f"  reference for {scene.name}: {method} fails: {w.last_error()}", flush=True)
        return False
    label = f"selmlt-{method}-{fmt_num(a.ref_time)}s"
    refs = Path(a.out) / "refs"
    refs.mkdir(parents=True, exist_ok=True)
    # Size, method, budget and seed in the name: a quick-mode or other-size reference is
    # never taken for another. Delete the file to make it again (e.g. after a fix).
    path = refs / f"{scene.name}-{scene.width}x{scene.height}-{label}-seed{a.ref_seed}.exr"
    if not path.exists():
        print(f"  reference: rendering {scene.name} {scene.width}x{scene.height} with {method} for "
              f"{fmt_num(a.ref_time)} s -> {path}", flush=True)
        # Written under another name and renamed when complete, so that an interrupted or
        # failed render is never cached as a reference.
        tmp = path.with_suffix(".partial.exr")
        r = render(a, scene, tmp, method, seconds=a.ref_time, seed=a.ref_seed)
        if r.rc != 0:
            print(f"  reference for {scene.name} failed: {r.last_error()}", flush=True)
            tmp.unlink(missing_ok=True)
            return False
        tmp.rename(path)
        print(f"  reference: {r.spp} spp in {r.wall_s:.1f} s", flush=True)
    scene.reference = path
    scene.reference_label = label
    return True


def read_peers(shared):
    path = Path(shared) / "refs" / "peers.csv"
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def plot_scene(scene, rows, peers, out_png):
    import matplotlib
    matplotlib.use("Agg")  # no display on the benchmark machine
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(7, 5))
    markers = "osD^v<>p*h"
    ours = [r for r in rows if r["scene"] == scene.name]
    for i, method in enumerate(dict.fromkeys(r["integrator"] for r in ours)):
        pts = sorted((float(r["wall_s"]), float(r["relMSE"])) for r in ours if r["integrator"] == method)
        ax.plot(*zip(*pts), "-", marker=markers[i % len(markers)], color=f"C{i % 5}", label=f"selmlt/{method}")
    # Tungsten's rows are for the shared scene at 256x256 against the same reference; at
    # another size or on a project scene of the same stem they would not be comparable.
    note = ""
    if scene.tungsten_ref and (scene.width, scene.height) == PEERS_SIZE:
        mine = [p for p in peers if p["scene"] == Path(scene.path).stem]
        # Colours C5-C9 for the five peers, C0-C4 for our methods: no peer takes the colour
        # of one of ours.
        for j, integ in enumerate(dict.fromkeys(p["integrator"] for p in mine)):
            pts = sorted((float(p["wall_s"]), float(p["relMSE"])) for p in mine if p["integrator"] == integ)
            ax.plot(*zip(*pts), "--", marker="x", color=f"C{5 + j % 5}", alpha=0.8,
                    label=f"{mine[0]['renderer']}/{integ}")
    elif scene.tungsten_ref:
        note = f"\n(peers.csv is at {PEERS_SIZE[0]}x{PEERS_SIZE[1]}: Tungsten not drawn)"
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Seconds read better as plain numbers than as powers of ten over one decade or two.
    # Minor ticks only at 2 and 5 times a power of ten, so that labels do not crowd.
    def seconds(v, _):
        lead = v / 10 ** math.floor(math.log10(v))
        return f"{v:g}" if min(abs(lead - d) for d in (1, 2, 5)) < 1e-6 else ""
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(seconds))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(seconds))
    ax.set_xlabel("wall time, whole process (s)")
    ax.set_ylabel("relMSE")
    ax.set_title(f"{scene.name} {scene.width}x{scene.height}: relMSE against reference "
                 f"{scene.reference_label}{note}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, title=f"reference: {scene.reference_label}", title_fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def main():
    a = parse_args()
    if not os.access(a.selmlt, os.X_OK):
        sys.exit(f"error: renderer {a.selmlt} not found or not executable (build it, or give --selmlt PATH)")
    scenes = build_scene_list(a)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "time_vs_error.csv"
    peers = read_peers(a.shared)

    total = len(scenes) * len(a.methods) * len(a.budgets)
    print(f"{total} renders ({len(scenes)} scenes x {len(a.methods)} methods x {len(a.budgets)} budgets), "
          f"about {sum(a.budgets) * len(scenes) * len(a.methods) / 60:.1f} min of sampling plus references; "
          f"CSV {csv_path}", flush=True)

    tmp = tempfile.mkdtemp(prefix="selmlt-tve-")
    renders_dir = out / "renders"
    if a.keep_renders:
        renders_dir.mkdir(exist_ok=True)
    pictures_dir = out / "pictures"
    if a.pictures:
        pictures_dir.mkdir(exist_ok=True)
    warm = Warmups(a, tmp)
    rows, failures, n = [], 0, 0
    try:
        with open(csv_path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COLUMNS)
            writer.writeheader()
            for scene in scenes:
                print(f"{scene.name} ({scene.path}) {scene.width}x{scene.height}", flush=True)
                if not ensure_reference(a, scene, warm):
                    failures += 1
                    n += len(a.methods) * len(a.budgets)
                    continue
                for method in a.methods:
                    w = warm.run(scene, method)
                    if w.rc != 0:
                        why = "this selmlt rejects the method" if w.method_rejected() else w.last_error()
                        print(f"  {method}: skipped ({why})", flush=True)
                        failures += 1
                        n += len(a.budgets)
                        continue
                    for budget in a.budgets:
                        n += 1
                        name = f"{scene.name}-{scene.width}x{scene.height}-{method}-{fmt_num(budget)}s.exr"
                        exr = (renders_dir if a.keep_renders else Path(tmp)) / name
                        r = render(a, scene, exr, method, seconds=budget, seed=a.seed,
                                   pictures=pictures_dir if a.pictures else None)
                        if r.rc != 0:
                            print(f"[{n}/{total}] {scene.name} {method} {fmt_num(budget)} s: failed: "
                                  f"{r.last_error()}", flush=True)
                            failures += 1
                            continue
                        err = compare(a, exr, scene.reference)
                        row = {"scene": scene.name, "renderer": "selmlt", "integrator": method,
                               "budget_s": fmt_num(budget), "wall_s": f"{r.wall_s:.2f}",
                               "spp": "" if r.spp is None else r.spp,
                               "relMSE": err["relMSE"], "MSE": err["MSE"], "LDR_MSE": err["LDR_MSE"],
                               "mean_ratio": err["mean_ratio"], "reference": scene.reference_label,
                               "width": scene.width, "height": scene.height,
                               "paths_per_s": "" if r.paths_per_s is None else f"{r.paths_per_s:.0f}",
                               # 1 / (relMSE x wall seconds): what a user gets per second of waiting.
                               "efficiency": f"{1.0 / (float(err['relMSE']) * r.wall_s):.4g}" if float(err["relMSE"]) > 0 else ""}
                        writer.writerow(row)
                        f.flush()  # a long run that is stopped keeps its rows
                        rows.append(row)
                        print(f"[{n}/{total}] {scene.name} {scene.width}x{scene.height} {method} "
                              f"{fmt_num(budget)} s: wall {r.wall_s:.2f} s, {row['spp']} spp, "
                              f"relMSE {err['relMSE']}, efficiency {row['efficiency']} (mean ratio {err['mean_ratio']}, "
                              f"ref {scene.reference_label})", flush=True)
                        if not a.keep_renders:
                            exr.unlink(missing_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    for scene in scenes:
        if any(r["scene"] == scene.name for r in rows):
            png = out / f"{scene.name}.png"
            plot_scene(scene, rows, peers, png)
            print(f"plot {png}", flush=True)
    print(f"CSV {csv_path}: {len(rows)} rows" + (f"; {failures} failures (see above)" if failures else ""))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
