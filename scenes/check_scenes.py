#!/usr/bin/env python3
"""Self-check for the scenes written by make_scenes.py (standard library only).

    python3 scenes/check_scenes.py              # every scenes/<name>/<name>.gltf
    python3 scenes/check_scenes.py FILE.gltf... # the files named

For each file: the buffer exists and has its declared length; every buffer view fits
its buffer and every accessor its view; index values < vertex count, triangle lists
only, no degenerate triangles; POSITION min/max equal the data; no NaN/Inf; normals
unit length; exactly one perspective camera node with a unit quaternion; extensionsUsed
names exactly the extensions used; emissive materials single-sided, all others
doubleSided. Mesh extras written by make_scenes.py are checked too:
  closed            every edge (positions welded) is shared by exactly two triangles,
                    used once in each direction (consistent orientation), the signed
                    volume is positive (outward), and vertex normals agree with faces;
  emitterFacing     {"direction": d}: every emitting front face normal n has n.d > 0.99;
                    {"outwardFrom": c}: every front face points away from c;
  hiddenFromCamera  every vertex of the mesh is blocked from the camera by other meshes.
Every mesh with an emissive material must carry emitterFacing. Exit status 1 on failure.
"""

import glob
import json
import math
import os
import struct
import sys

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2),
             5125: ("I", 4), 5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
KNOWN_EXT = {"KHR_materials_specular", "KHR_materials_emissive_strength",
             "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"}


# Vector helpers are the generator's own, so both scripts agree on the arithmetic.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_scenes import cross, dot, length, sub  # noqa: E402


def quat_rotate(q, v):
    x, y, z, w = q
    u = (x, y, z)
    t = cross(u, v)
    t = (2 * t[0], 2 * t[1], 2 * t[2])
    c = cross(u, t)
    return (v[0] + w * t[0] + c[0], v[1] + w * t[1] + c[1], v[2] + w * t[2] + c[2])


class Checker:
    def __init__(self, path):
        self.path = path
        self.errors = []
        self.info = {}

    def fail(self, msg):
        self.errors.append(msg)

    def run(self):
        with open(self.path) as f:
            g = json.load(f)
        self.g = g
        if g.get("asset", {}).get("version") != "2.0":
            self.fail("asset.version is not 2.0")
        self.load_buffers()
        self.check_views_accessors()
        self.check_materials()
        self.check_camera()
        self.check_meshes()
        return not self.errors

    # -- buffers -------------------------------------------------------------------------
    def load_buffers(self):
        self.buffers = []
        for i, b in enumerate(self.g.get("buffers", [])):
            uri = b.get("uri")
            if not uri or uri.startswith("data:"):
                self.fail("buffer %d is not an external file" % i)
                self.buffers.append(b"")
                continue
            p = os.path.join(os.path.dirname(self.path), uri)
            if not os.path.exists(p):
                self.fail("buffer file %s missing" % uri)
                self.buffers.append(b"")
                continue
            data = open(p, "rb").read()
            if len(data) != b["byteLength"]:
                self.fail("buffer %s: %d bytes, byteLength says %d" % (uri, len(data), b["byteLength"]))
            self.buffers.append(data)

    def check_views_accessors(self):
        g = self.g
        for i, v in enumerate(g.get("bufferViews", [])):
            off = v.get("byteOffset", 0)
            if v["buffer"] >= len(self.buffers) or off + v["byteLength"] > g["buffers"][v["buffer"]]["byteLength"]:
                self.fail("bufferView %d exceeds its buffer" % i)
        self.acc_cache = {}
        for i, a in enumerate(g.get("accessors", [])):
            v = g["bufferViews"][a["bufferView"]]
            fmt, size = COMPONENT[a["componentType"]]
            n = NCOMP[a["type"]]
            elem = size * n
            stride = v.get("byteStride", elem)
            need = a.get("byteOffset", 0) + stride * (a["count"] - 1) + elem
            if need > v["byteLength"]:
                self.fail("accessor %d needs %d bytes, its view has %d" % (i, need, v["byteLength"]))
                continue
            if (v.get("byteOffset", 0) + a.get("byteOffset", 0)) % size:
                self.fail("accessor %d misaligned" % i)

    def accessor(self, i):
        if i in self.acc_cache:
            return self.acc_cache[i]
        a = self.g["accessors"][i]
        v = self.g["bufferViews"][a["bufferView"]]
        fmt, size = COMPONENT[a["componentType"]]
        n = NCOMP[a["type"]]
        stride = v.get("byteStride", size * n)
        base = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        buf = self.buffers[v["buffer"]]
        out = []
        for k in range(a["count"]):
            vals = struct.unpack_from("<%d%s" % (n, fmt), buf, base + k * stride)
            out.append(vals if n > 1 else vals[0])
        self.acc_cache[i] = out
        return out

    # -- materials -----------------------------------------------------------------------
    def check_materials(self):
        g = self.g
        used = set()
        self.emissive = set()
        for i, m in enumerate(g.get("materials", [])):
            ext = m.get("extensions", {})
            used.update(ext.keys())
            e = m.get("emissiveFactor", [0, 0, 0])
            strength = ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
            if max(e) > 1.0 or min(e) < 0.0:
                self.fail("material %s: emissiveFactor outside 0..1" % m.get("name"))
            if max(e) * strength > 0:
                self.emissive.add(i)
                if m.get("doubleSided", False):
                    self.fail("emissive material %s is doubleSided" % m.get("name"))
            elif not m.get("doubleSided", False):
                self.fail("material %s is not doubleSided" % m.get("name"))
            pbr = m.get("pbrMetallicRoughness", {})
            for k in ("baseColorFactor", "metallicFactor", "roughnessFactor"):
                if k not in pbr:
                    self.fail("material %s lacks %s" % (m.get("name"), k))
        for e in used - KNOWN_EXT:
            self.fail("unexpected extension %s" % e)
        declared = set(g.get("extensionsUsed", []))
        if declared != used:
            self.fail("extensionsUsed %s != used %s" % (sorted(declared), sorted(used)))
        if "KHR_lights_punctual" in declared:
            self.fail("punctual lights are not wanted in these scenes")

    # -- camera --------------------------------------------------------------------------
    def check_camera(self):
        g = self.g
        nodes = g["scenes"][g.get("scene", 0)]["nodes"]
        cams = [g["nodes"][n] for n in nodes if "camera" in g["nodes"][n]]
        if len(cams) != 1:
            self.fail("%d camera nodes (want 1)" % len(cams))
            self.eye = None
            return
        node = cams[0]
        cam = g["cameras"][node["camera"]]
        if cam.get("type") != "perspective" or not (0 < cam["perspective"]["yfov"] < math.pi):
            self.fail("camera is not a sane perspective camera")
        q = node.get("rotation", [0, 0, 0, 1])
        if abs(math.sqrt(sum(c * c for c in q)) - 1) > 1e-6:
            self.fail("camera quaternion not unit")
        self.eye = tuple(node.get("translation", [0, 0, 0]))
        self.info["camera"] = "eye %s forward %s yfov %.3g" % (
            [round(c, 3) for c in self.eye],
            [round(c, 3) for c in quat_rotate(q, (0, 0, -1))], cam["perspective"]["yfov"])
        for n in nodes:
            nd = g["nodes"][n]
            if "mesh" in nd and any(k in nd for k in ("matrix", "translation", "rotation", "scale")):
                self.fail("mesh node %s has a transform (the checks assume world space)" % nd.get("name"))

    # -- meshes --------------------------------------------------------------------------
    def check_meshes(self):
        g = self.g
        self.mesh_tris = []  # per mesh: list of (p0, p1, p2)
        tri_total = 0
        for mi, mesh in enumerate(g.get("meshes", [])):
            name = mesh.get("name", "mesh%d" % mi)
            tris, tri_normals, emissive_tris = [], [], []
            for pi, prim in enumerate(mesh["primitives"]):
                if prim.get("mode", 4) != 4:
                    self.fail("%s: primitive %d is not a triangle list" % (name, pi))
                ai = prim["attributes"]["POSITION"]
                acc = g["accessors"][ai]
                pos = self.accessor(ai)
                if "min" not in acc or "max" not in acc:
                    self.fail("%s: POSITION lacks min/max" % name)
                else:
                    lo = [min(p[k] for p in pos) for k in range(3)]
                    hi = [max(p[k] for p in pos) for k in range(3)]
                    if any(abs(lo[k] - acc["min"][k]) > 1e-6 or abs(hi[k] - acc["max"][k]) > 1e-6
                           for k in range(3)):
                        self.fail("%s: POSITION min/max wrong" % name)
                for p in pos:
                    if not all(math.isfinite(c) for c in p):
                        self.fail("%s: non-finite position" % name)
                        break
                nrm = None
                if "NORMAL" in prim["attributes"]:
                    nrm = self.accessor(prim["attributes"]["NORMAL"])
                    if len(nrm) != len(pos):
                        self.fail("%s: NORMAL count != POSITION count" % name)
                    for n in nrm:
                        if not all(math.isfinite(c) for c in n) or abs(length(n) - 1) > 1e-4:
                            self.fail("%s: bad normal %s" % (name, n))
                            break
                if "indices" not in prim:
                    self.fail("%s: no indices" % name)
                    continue
                ia = g["accessors"][prim["indices"]]
                if ia["componentType"] not in (5123, 5125):
                    self.fail("%s: indices neither UNSIGNED_SHORT nor UNSIGNED_INT" % name)
                idx = self.accessor(prim["indices"])
                if len(idx) % 3:
                    self.fail("%s: index count not a multiple of 3" % name)
                if idx and max(idx) >= len(pos):
                    self.fail("%s: index %d >= vertex count %d" % (name, max(idx), len(pos)))
                    continue
                emits = prim.get("material") in self.emissive
                for t in range(0, len(idx) - 2, 3):
                    a, b, c = idx[t], idx[t + 1], idx[t + 2]
                    p = (pos[a], pos[b], pos[c])
                    fn = cross(sub(p[1], p[0]), sub(p[2], p[0]))
                    if length(fn) < 1e-12:
                        self.fail("%s: degenerate triangle %d" % (name, t // 3))
                    tris.append(p)
                    tri_normals.append(None if nrm is None else (nrm[a], nrm[b], nrm[c]))
                    if emits:
                        emissive_tris.append(p)
            tri_total += len(tris)
            self.mesh_tris.append(tris)
            extras = mesh.get("extras", {})
            if extras.get("closed"):
                self.check_closed(name, tris, tri_normals)
            if emissive_tris:
                self.check_emitter(name, emissive_tris, extras.get("emitterFacing"))
        self.info["triangles"] = tri_total
        for mi, mesh in enumerate(g.get("meshes", [])):
            if mesh.get("extras", {}).get("hiddenFromCamera") and self.eye is not None:
                self.check_hidden(mi)

    def check_closed(self, name, tris, tri_normals):
        def key(p):
            return p  # positions are float32 values: identical corners compare equal

        directed = {}
        for p in tris:
            for k in range(3):
                e = (key(p[k]), key(p[(k + 1) % 3]))
                directed[e] = directed.get(e, 0) + 1
        bad_open = bad_dir = 0
        for (a, b), n in directed.items():
            if n != 1:
                bad_dir += 1
            if directed.get((b, a), 0) != 1:
                bad_open += 1
        if bad_open or bad_dir:
            self.fail("%s: not closed/consistent (%d unmatched edges, %d repeated directed edges)"
                      % (name, bad_open, bad_dir))
        vol = sum(dot(p[0], cross(p[1], p[2])) for p in tris) / 6.0
        if vol <= 0:
            self.fail("%s: signed volume %.3g <= 0 (inward-facing)" % (name, vol))
        disagree = 0
        for p, ns in zip(tris, tri_normals):
            if ns is None:
                continue
            fn = cross(sub(p[1], p[0]), sub(p[2], p[0]))
            if any(dot(fn, n) <= 0 for n in ns):
                disagree += 1
        if disagree:
            self.fail("%s: %d triangles whose vertex normals oppose the face" % (name, disagree))

    def check_emitter(self, name, tris, facing):
        if not facing:
            self.fail("%s: emissive mesh without emitterFacing in extras" % name)
            return
        for p in tris:
            fn = cross(sub(p[1], p[0]), sub(p[2], p[0]))
            fn = tuple(c / length(fn) for c in fn)
            if "direction" in facing:
                d = facing["direction"]
                ok = dot(fn, d) / length(d) > 0.99
            else:
                cen = tuple((p[0][k] + p[1][k] + p[2][k]) / 3 for k in range(3))
                ok = dot(fn, sub(cen, facing["outwardFrom"])) > 0
            if not ok:
                self.fail("%s: an emitting front face points the wrong way" % name)
                return

    def check_hidden(self, hidden_mesh):
        eye = self.eye
        blockers = []
        for mi, tris in enumerate(self.mesh_tris):
            if mi == hidden_mesh:
                continue
            for p in tris:
                blockers.append(p)
        verts = sorted(set(v for p in self.mesh_tris[hidden_mesh] for v in p))
        visible = 0
        for v in verts:
            d = sub(v, eye)
            if not any(segment_hits(eye, d, p) for p in blockers):
                visible += 1
        name = self.g["meshes"][hidden_mesh].get("name")
        if visible:
            self.fail("%s: %d of %d vertices visible from the camera" % (name, visible, len(verts)))


def segment_hits(o, d, p, eps=1e-7):
    """Does o + t d, 0 < t < 1, cross triangle p? (Moller-Trumbore)"""
    e1 = sub(p[1], p[0])
    e2 = sub(p[2], p[0])
    h = cross(d, e2)
    a = dot(e1, h)
    if abs(a) < 1e-14:
        return False
    f = 1.0 / a
    s = sub(o, p[0])
    u = f * dot(s, h)
    if u < 0 or u > 1:
        return False
    q = cross(s, e1)
    v = f * dot(d, q)
    if v < 0 or u + v > 1:
        return False
    t = f * dot(e2, q)
    return eps < t < 1 - 1e-6


def main():
    paths = sys.argv[1:]
    if not paths:
        here = os.path.dirname(os.path.abspath(__file__))
        paths = sorted(glob.glob(os.path.join(here, "*", "*.gltf")))
    ok_all = True
    for p in paths:
        c = Checker(p)
        try:
            ok = c.run()
        except Exception as e:  # a malformed file: report, keep going
            c.fail("exception: %r" % e)
            ok = False
        ok_all &= ok
        print("%s %s: %s triangles; %s" % ("PASS" if ok else "FAIL", os.path.basename(p),
                                           c.info.get("triangles", "?"), c.info.get("camera", "")))
        for e in c.errors:
            print("    " + e)
    sys.exit(0 if ok_all else 1)


if __name__ == "__main__":
    main()
