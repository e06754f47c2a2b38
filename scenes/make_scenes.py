#!/usr/bin/env python3
"""Writes selmlt's own test scenes as glTF 2.0 (.gltf + external .bin).

Standard library only and deterministic: running it twice gives identical files.

    python3 scenes/make_scenes.py                 # all scenes into scenes/<name>/
    python3 scenes/make_scenes.py --out DIR       # into DIR/<name>/
    python3 scenes/make_scenes.py --only bathroom # one scene (repeatable)
    python3 scenes/make_scenes.py --stress DIR    # the numerical stress scenes into DIR/<name>/

Conventions: metres, +Y up, right-handed, counter-clockwise front faces. Emissive
materials are single-sided (they emit from the front face only); every other material
is doubleSided. All meshes are placed in world space (nodes without transforms); the one
camera node carries translation + rotation. Mesh `extras` carry facts for
check_scenes.py: `closed` (a solid volume: closed and outward), `emitterFacing`
(which way the emitting faces must point) and `hiddenFromCamera` (no part of the mesh
may be directly visible from the camera).
"""

import argparse
import json
import math
import os
import struct

# ----------------------------------------------------------------------------------------
# small vector helpers


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def norm(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def f32(x):
    """Rounds a float to the nearest float32, as the .bin will hold it."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def v32(p):
    return (f32(p[0]), f32(p[1]), f32(p[2]))


def rot_y(p, angle, center=(0.0, 0.0, 0.0)):
    """Rotates p about the vertical axis through center (counter-clockwise seen from +Y)."""
    c, s = math.cos(angle), math.sin(angle)
    x, z = p[0] - center[0], p[2] - center[2]
    return (center[0] + c * x + s * z, p[1], center[2] - s * x + c * z)


def rot_axis(p, axis, angle):
    """Rodrigues rotation of p about a unit axis through the origin."""
    c, s = math.cos(angle), math.sin(angle)
    k = axis
    kxp = cross(k, p)
    kdp = dot(k, p)
    return (p[0] * c + kxp[0] * s + k[0] * kdp * (1 - c),
            p[1] * c + kxp[1] * s + k[1] * kdp * (1 - c),
            p[2] * c + kxp[2] * s + k[2] * kdp * (1 - c))


def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)):
    """Quaternion [x, y, z, w] turning the camera's -Z toward target, +Y toward up."""
    f = norm(sub(target, eye))
    r = norm(cross(f, up))
    u = cross(r, f)
    b = (-f[0], -f[1], -f[2])
    # rotation matrix columns: r, u, b
    m00, m01, m02 = r[0], u[0], b[0]
    m10, m11, m12 = r[1], u[1], b[1]
    m20, m21, m22 = r[2], u[2], b[2]
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    q = [x, y, z, w]
    n = math.sqrt(sum(c * c for c in q))
    return [c / n for c in q]


def rnd(x, digits=6):
    if isinstance(x, (list, tuple)):
        return [rnd(v, digits) for v in x]
    if isinstance(x, float):
        r = round(x, digits)
        return 0.0 if r == 0 else r
    return x


# ----------------------------------------------------------------------------------------
# materials


def lambert(rgb):
    return {"pbrMetallicRoughness": {"baseColorFactor": list(rgb) + [1.0],
                                     "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}


def glossy(rgb, roughness):
    return {"pbrMetallicRoughness": {"baseColorFactor": list(rgb) + [1.0],
                                     "metallicFactor": 0.0, "roughnessFactor": roughness}}


def mirror():
    return {"pbrMetallicRoughness": {"baseColorFactor": [0.95, 0.95, 0.95, 1.0],
                                     "metallicFactor": 1.0, "roughnessFactor": 0.0}}


def dielectric(ior, roughness=0.0, attenuation_color=None, attenuation_distance=None):
    volume = {"thicknessFactor": 1.0}
    if attenuation_color is not None:
        volume["attenuationColor"] = list(attenuation_color)
        volume["attenuationDistance"] = attenuation_distance
    return {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                                     "metallicFactor": 0.0, "roughnessFactor": roughness},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                           "KHR_materials_ior": {"ior": ior},
                           "KHR_materials_volume": volume}}


def glass(roughness=0.0):
    return dielectric(1.5, roughness)


def thin_glass():
    """Smooth glass without KHR_materials_volume: thin-walled in glTF (a pane, a lantern)."""
    return {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                                     "metallicFactor": 0.0, "roughnessFactor": 0.0},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                           "KHR_materials_ior": {"ior": 1.5}}}


def water():
    return dielectric(1.33, 0.0, (0.8, 0.95, 0.97), 2.0)


def emitter(strength, rgb=(1.0, 1.0, 1.0)):
    """A one-sided (not doubleSided) diffuse emitter; emits from its front face only."""
    m = lambert((0.8, 0.8, 0.8))
    m["emissiveFactor"] = list(rgb)
    m["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
    m["doubleSided"] = False
    return m


# ----------------------------------------------------------------------------------------
# geometry


class Primitive:
    def __init__(self, material, smooth):
        self.material = material
        self.smooth = smooth  # has NORMAL
        self.positions = []
        self.normals = []
        self.tris = []

    def vertex(self, p, n=None):
        self.positions.append(tuple(float(c) for c in p))
        if self.smooth:
            self.normals.append(norm(n))
        return len(self.positions) - 1

    def tri(self, a, b, c, hint=None):
        """Adds triangle a b c, flipped if needed so its face normal agrees with hint (or
        with the sum of its vertex normals on a smooth primitive)."""
        pa, pb, pc = self.positions[a], self.positions[b], self.positions[c]
        fn = cross(sub(pb, pa), sub(pc, pa))
        if length(fn) < 1e-14:
            raise ValueError("degenerate triangle")
        if hint is None:
            if not self.smooth:
                raise ValueError("hint needed on a flat primitive")
            hint = add(add(self.normals[a], self.normals[b]), self.normals[c])
        if dot(fn, hint) < 0:
            b, c = c, b
        self.tris.append((a, b, c))

    def quad(self, p0, p1, p2, p3, hint):
        """A planar quad p0 p1 p2 p3 (in order around it) facing hint."""
        n = norm(hint)
        ids = [self.vertex(p, n) for p in (p0, p1, p2, p3)]
        self.tri(ids[0], ids[1], ids[2], hint)
        self.tri(ids[0], ids[2], ids[3], hint)


class Mesh:
    def __init__(self, name, extras=None):
        self.name = name
        self.prims = []
        self.extras = extras or {}

    def prim(self, material, smooth=False):
        for p in self.prims:
            if p.material == material and p.smooth == smooth:
                return p
        p = Primitive(material, smooth)
        self.prims.append(p)
        return p

    def triangle_count(self):
        return sum(len(p.tris) for p in self.prims)


def add_box(prim, lo, hi, angle=0.0, center=None, faces="all"):
    """Axis-aligned box lo..hi, then rotated by angle about the vertical axis through
    center (default: the box's own centre). Faces outward. `faces` may drop some faces by
    name (e.g. "-y" for no bottom) when given as a set of names to keep."""
    if center is None:
        center = ((lo[0] + hi[0]) / 2, 0.0, (lo[2] + hi[2]) / 2)

    def P(x, y, z):
        return rot_y((x, y, z), angle, center)

    x0, y0, z0 = lo
    x1, y1, z1 = hi
    c = P((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)
    quads = {
        "-x": [P(x0, y0, z0), P(x0, y0, z1), P(x0, y1, z1), P(x0, y1, z0)],
        "+x": [P(x1, y0, z0), P(x1, y1, z0), P(x1, y1, z1), P(x1, y0, z1)],
        "-y": [P(x0, y0, z0), P(x1, y0, z0), P(x1, y0, z1), P(x0, y0, z1)],
        "+y": [P(x0, y1, z0), P(x0, y1, z1), P(x1, y1, z1), P(x1, y1, z0)],
        "-z": [P(x0, y0, z0), P(x0, y1, z0), P(x1, y1, z0), P(x1, y0, z0)],
        "+z": [P(x0, y0, z1), P(x1, y0, z1), P(x1, y1, z1), P(x0, y1, z1)],
    }
    for name in ("-x", "+x", "-y", "+y", "-z", "+z"):
        if faces != "all" and name not in faces:
            continue
        q = quads[name]
        qc = mul(add(add(q[0], q[1]), add(q[2], q[3])), 0.25)
        prim.quad(q[0], q[1], q[2], q[3], sub(qc, c))


def add_tray(prim, lo, hi, inset, depth):
    """A closed box lo..hi with a rectangular recess `depth` deep in its top, leaving
    walls `inset` thick (a basin or bathtub). Outward throughout."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    a0, a1, b0, b1 = x0 + inset, x1 - inset, z0 + inset, z1 - inset
    yb = y1 - depth
    up = (0, 1, 0)
    # outside
    add_box(prim, lo, hi, faces={"-x", "+x", "-y", "-z", "+z"})
    # rim (top ring between outer and inner rectangles)
    prim.quad((x0, y1, z0), (x1, y1, z0), (a1, y1, b0), (a0, y1, b0), up)
    prim.quad((x1, y1, z0), (x1, y1, z1), (a1, y1, b1), (a1, y1, b0), up)
    prim.quad((x1, y1, z1), (x0, y1, z1), (a0, y1, b1), (a1, y1, b1), up)
    prim.quad((x0, y1, z1), (x0, y1, z0), (a0, y1, b0), (a0, y1, b1), up)
    # recess walls (normals point into the recess: away from the solid)
    prim.quad((a0, yb, b0), (a0, y1, b0), (a0, y1, b1), (a0, yb, b1), (1, 0, 0))
    prim.quad((a1, yb, b0), (a1, yb, b1), (a1, y1, b1), (a1, y1, b0), (-1, 0, 0))
    prim.quad((a0, yb, b0), (a1, yb, b0), (a1, y1, b0), (a0, y1, b0), (0, 0, 1))
    prim.quad((a0, yb, b1), (a0, y1, b1), (a1, y1, b1), (a1, yb, b1), (0, 0, -1))
    # recess floor
    prim.quad((a0, yb, b0), (a0, yb, b1), (a1, yb, b1), (a1, yb, b0), up)
    # (the box's top face is replaced by the rim; the outer walls reach y1)


def add_sphere(prim, center, radius, nu, nv):
    """UV sphere, smooth outward normals, single pole vertices (closed)."""
    top = prim.vertex(add(center, (0, radius, 0)), (0, 1, 0))
    rings = []
    for j in range(1, nv):
        th = math.pi * j / nv
        ring = []
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
            ring.append(prim.vertex(add(center, mul(n, radius)), n))
        rings.append(ring)
    bottom = prim.vertex(add(center, (0, -radius, 0)), (0, -1, 0))
    for i in range(nu):
        i1 = (i + 1) % nu
        prim.tri(top, rings[0][i], rings[0][i1])
        prim.tri(bottom, rings[-1][i1], rings[-1][i])
        for j in range(len(rings) - 1):
            a, b = rings[j][i], rings[j][i1]
            c, d = rings[j + 1][i1], rings[j + 1][i]
            prim.tri(a, d, c)
            prim.tri(a, c, b)


def add_cylinder(prim, base, radius, height, n):
    """Closed vertical cylinder, smooth side normals, flat caps."""
    x, y, z = base
    ring = [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)) for i in range(n)]
    side_lo = [prim.vertex((x + radius * c, y, z + radius * s), (c, 0, s)) for c, s in ring]
    side_hi = [prim.vertex((x + radius * c, y + height, z + radius * s), (c, 0, s))
               for c, s in ring]
    for i in range(n):
        i1 = (i + 1) % n
        prim.tri(side_lo[i], side_hi[i], side_hi[i1])
        prim.tri(side_lo[i], side_hi[i1], side_lo[i1])
    for yy, ny in ((y, -1), (y + height, 1)):
        c = prim.vertex((x, yy, z), (0, ny, 0))
        rim = [prim.vertex((x + radius * cc, yy, z + radius * ss), (0, ny, 0)) for cc, ss in ring]
        for i in range(n):
            prim.tri(c, rim[i], rim[(i + 1) % n])


def add_torus(prim, center, major, minor, nu, nv, axis, tilt):
    """Torus about +Y, then rotated by `tilt` about the unit `axis`, then moved to center.
    Smooth outward normals; vertices shared around both seams (closed)."""
    ids = []
    for i in range(nu):
        u = 2 * math.pi * i / nu
        row = []
        for j in range(nv):
            v = 2 * math.pi * j / nv
            n = (math.cos(v) * math.cos(u), math.sin(v), math.cos(v) * math.sin(u))
            p = ((major + minor * math.cos(v)) * math.cos(u), minor * math.sin(v),
                 (major + minor * math.cos(v)) * math.sin(u))
            p = add(rot_axis(p, axis, tilt), center)
            n = rot_axis(n, axis, tilt)
            row.append(prim.vertex(p, n))
        ids.append(row)
    for i in range(nu):
        i1 = (i + 1) % nu
        for j in range(nv):
            j1 = (j + 1) % nv
            a, b, c, d = ids[i][j], ids[i1][j], ids[i1][j1], ids[i][j1]
            prim.tri(a, b, c)
            prim.tri(a, c, d)


def add_lathe_shell(outer, inner, center, profile, thickness, n):
    """A thin closed shell of revolution about the vertical axis through center: the
    outer surface follows `profile` [(radius, y), ...] (bottom to top), the inner one is
    `thickness` further in; both ends are open rings (annuli close the shell). Outer
    surface and rims go to `outer`, the inside surface to `inner`. Smooth normals."""
    cx, _, cz = center

    def ring_pts(r, y):
        return [(cx + r * math.cos(2 * math.pi * i / n), y, cz + r * math.sin(2 * math.pi * i / n))
                for i in range(n)]

    def surface(prim, prof, sign):
        rows = []
        for k, (r, y) in enumerate(prof):
            k0, k1 = max(k - 1, 0), min(k + 1, len(prof) - 1)
            dr = prof[k1][0] - prof[k0][0]
            dy = prof[k1][1] - prof[k0][1]
            nr, ny = dy, -dr  # outward for a profile going up
            row = []
            for i, p in enumerate(ring_pts(r, y)):
                ph = 2 * math.pi * i / n
                nv = (sign * nr * math.cos(ph), sign * ny, sign * nr * math.sin(ph))
                row.append(prim.vertex(p, nv))
            rows.append(row)
        for k in range(len(rows) - 1):
            for i in range(n):
                i1 = (i + 1) % n
                a, b, c, d = rows[k][i], rows[k][i1], rows[k + 1][i1], rows[k + 1][i]
                prim.tri(a, b, c)
                prim.tri(a, c, d)

    inner_prof = []
    for k, (r, y) in enumerate(profile):
        k0, k1 = max(k - 1, 0), min(k + 1, len(profile) - 1)
        dr = profile[k1][0] - profile[k0][0]
        dy = profile[k1][1] - profile[k0][1]
        nr = dy / math.hypot(dr, dy)
        inner_prof.append((r - thickness / nr, y))
    surface(outer, profile, 1.0)
    surface(inner, inner_prof, -1.0)
    for (ro, y), (ri, _), ny in ((profile[0], inner_prof[0], -1.0),
                                 (profile[-1], inner_prof[-1], 1.0)):
        po, pi = ring_pts(ro, y), ring_pts(ri, y)
        ids_o = [outer.vertex(p, (0, ny, 0)) for p in po]
        ids_i = [outer.vertex(p, (0, ny, 0)) for p in pi]
        for i in range(n):
            i1 = (i + 1) % n
            outer.tri(ids_o[i], ids_o[i1], ids_i[i1], (0, ny, 0))
            outer.tri(ids_o[i], ids_i[i1], ids_i[i], (0, ny, 0))


def add_grid_tiles(prims, origin, du, dv, nu, nv, normal):
    """A tiled rectangle: nu x nv quads origin + i*du + j*dv, alternating between the
    primitives in `prims` like a chequerboard, facing `normal`."""
    for i in range(nu):
        for j in range(nv):
            p0 = add(origin, add(mul(du, i), mul(dv, j)))
            p1 = add(origin, add(mul(du, i + 1), mul(dv, j)))
            p2 = add(origin, add(mul(du, i + 1), mul(dv, j + 1)))
            p3 = add(origin, add(mul(du, i), mul(dv, j + 1)))
            prims[(i + j) % len(prims)].quad(p0, p1, p2, p3, normal)


def add_square_light(prim, center, size, facing):
    """A one-sided square emitter of side `size` centred at center whose front face
    points along `facing`."""
    f = norm(facing)
    helper = (1, 0, 0) if abs(f[0]) < 0.9 else (0, 0, 1)
    a = norm(cross(f, helper))
    b = cross(f, a)
    h = size / 2
    pts = [add(center, add(mul(a, sa * h), mul(b, sb * h)))
           for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    prim.quad(pts[0], pts[1], pts[2], pts[3], f)


# ----------------------------------------------------------------------------------------
# glTF writer


class Scene:
    def __init__(self, name):
        self.name = name
        self.materials = []  # (name, dict)
        self.meshes = []
        self.camera = None
        self.camera_digits = 6  # decimals the camera translation is written with

    def material(self, name, m):
        for i, (n, _) in enumerate(self.materials):
            if n == name:
                return i
        self.materials.append((name, m))
        return len(self.materials) - 1

    def mesh(self, name, **extras):
        m = Mesh(name, extras)
        self.meshes.append(m)
        return m

    def set_camera(self, eye, target, yfov, aspect=1.0, znear=0.01):
        self.camera = (eye, target, yfov, aspect, znear)

    def triangle_count(self):
        return sum(m.triangle_count() for m in self.meshes)

    def write(self, outdir):
        d = os.path.join(outdir, self.name)
        os.makedirs(d, exist_ok=True)
        binary = bytearray()
        views, accessors = [], []

        def blob(data, target):
            while len(binary) % 4:
                binary.append(0)
            views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data),
                          "target": target})
            binary.extend(data)
            return len(views) - 1

        gmeshes = []
        used = set()
        for mesh in self.meshes:
            gprims = []
            for p in mesh.prims:
                if not p.tris:
                    continue
                pos = [v32(q) for q in p.positions]
                data = b"".join(struct.pack("<3f", *q) for q in pos)
                lo = [min(q[k] for q in pos) for k in range(3)]
                hi = [max(q[k] for q in pos) for k in range(3)]
                accessors.append({"bufferView": blob(data, 34962), "componentType": 5126,
                                  "count": len(pos), "type": "VEC3", "min": lo, "max": hi})
                attrs = {"POSITION": len(accessors) - 1}
                if p.smooth:
                    data = b"".join(struct.pack("<3f", *n) for n in p.normals)
                    accessors.append({"bufferView": blob(data, 34962), "componentType": 5126,
                                      "count": len(p.normals), "type": "VEC3"})
                    attrs["NORMAL"] = len(accessors) - 1
                flat = [i for t in p.tris for i in t]
                if len(pos) < 65536:
                    data, ctype = struct.pack("<%dH" % len(flat), *flat), 5123
                else:
                    data, ctype = struct.pack("<%dI" % len(flat), *flat), 5125
                accessors.append({"bufferView": blob(data, 34963), "componentType": ctype,
                                  "count": len(flat), "type": "SCALAR"})
                gprims.append({"attributes": attrs, "indices": len(accessors) - 1,
                               "material": p.material, "mode": 4})
            gm = {"name": mesh.name, "primitives": gprims}
            if mesh.extras:
                gm["extras"] = mesh.extras
            gmeshes.append(gm)

        gmaterials = []
        for name, m in self.materials:
            m = json.loads(json.dumps(m))
            m["name"] = name
            m.setdefault("doubleSided", True)
            used.update(m.get("extensions", {}).keys())
            gmaterials.append(m)

        nodes = [{"name": m.name, "mesh": i} for i, m in enumerate(self.meshes)]
        eye, target, yfov, aspect, znear = self.camera
        nodes.append({"name": "camera", "camera": 0, "translation": rnd(list(eye), self.camera_digits),
                      "rotation": rnd(look_at_quaternion(eye, target), 9)})
        gltf = {
            "asset": {"version": "2.0", "generator": "selmlt scenes/make_scenes.py"},
            "extensionsUsed": sorted(used),
            "scene": 0,
            "scenes": [{"name": self.name, "nodes": list(range(len(nodes)))}],
            "nodes": nodes,
            "cameras": [{"name": "camera", "type": "perspective",
                         "perspective": {"yfov": yfov, "aspectRatio": aspect,
                                         "znear": znear}}],
            "meshes": gmeshes,
            "materials": gmaterials,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"uri": self.name + ".bin", "byteLength": len(binary)}],
        }
        if not used:
            del gltf["extensionsUsed"]
        with open(os.path.join(d, self.name + ".bin"), "wb") as f:
            f.write(bytes(binary))
        with open(os.path.join(d, self.name + ".gltf"), "w") as f:
            json.dump(gltf, f, indent=1)
            f.write("\n")
        return os.path.join(d, self.name + ".gltf")


# ----------------------------------------------------------------------------------------
# scenes


def cornell_box():
    s = Scene("cornell-box")
    white = s.material("white", lambert((0.75, 0.75, 0.75)))
    red = s.material("red", lambert((0.63, 0.065, 0.05)))
    green = s.material("green", lambert((0.14, 0.45, 0.09)))
    light = s.material("light", emitter(17.0))

    # the box: x -0.5..0.5, y 0..1, z -0.5..0.5, open toward +z (the camera)
    x0, x1, y0, y1, z0, z1 = -0.5, 0.5, 0.0, 1.0, -0.5, 0.5
    w = s.mesh("walls").prim(white)
    w.quad((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1), (0, 1, 0))    # floor
    w.quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0), (0, -1, 0))   # ceiling
    w.quad((x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0), (0, 0, 1))    # back
    s.mesh("left-wall").prim(red).quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0),
                                       (1, 0, 0))
    s.mesh("right-wall").prim(green).quad((x1, y0, z0), (x1, y1, z0), (x1, y1, z1),
                                          (x1, y0, z1), (-1, 0, 0))

    add_box(s.mesh("tall-block", closed=True).prim(white),
            (-0.32, 0.0, -0.30), (-0.02, 0.61, 0.0), angle=math.radians(17))
    add_box(s.mesh("short-block", closed=True).prim(white),
            (0.03, 0.0, -0.03), (0.33, 0.3, 0.27), angle=math.radians(-18))

    add_square_light(s.mesh("ceiling-light", emitterFacing={"direction": [0, -1, 0]}).prim(light),
                     (0.0, 0.995, 0.0), 0.25, (0, -1, 0))
    s.set_camera((0.0, 0.5, 1.92), (0.0, 0.5, 0.0), 0.69)
    return s


def glass_torus():
    s = Scene("glass-torus")
    floor_m = s.material("floor", lambert((0.7, 0.7, 0.68)))
    wall_m = s.material("wall", lambert((0.6, 0.62, 0.65)))
    glass_m = s.material("glass", glass())
    lamp_m = s.material("lamp", emitter(1500.0))

    s.mesh("floor").prim(floor_m).quad((-3, 0, -1.5), (-3, 0, 3), (3, 0, 3), (3, 0, -1.5), (0, 1, 0))
    s.mesh("back-wall").prim(wall_m).quad((-3, 0, -1.5), (3, 0, -1.5), (3, 3, -1.5), (-3, 3, -1.5),
                                          (0, 0, 1))

    major, minor = 0.3, 0.1
    tilt = math.radians(28)
    axis = norm((1.0, 0.0, 0.35))  # the ring tips toward -z/+x, facing the lamp a little
    cy = major * math.sin(tilt) + minor + 0.001  # lowest point 1 mm above the floor
    center = (0.0, cy, 0.0)
    add_torus(s.mesh("torus", closed=True).prim(glass_m, smooth=True),
              center, major, minor, 48, 24, axis, tilt)

    lamp_pos = (-0.75, 1.25, -0.55)
    facing = norm(sub(center, lamp_pos))
    add_square_light(s.mesh("lamp", emitterFacing={"direction": list(rnd(facing, 9))}).prim(lamp_m),
                     lamp_pos, 0.04, facing)
    s.set_camera((0.25, 0.95, 1.75), (0.2, 0.12, 0.05), 0.62)
    return s


POOL = dict(x0=-1.0, x1=1.0, z0=-0.6, z1=0.6, bottom=-0.5, surface=-0.06)


def pool_height(x, z):
    """Water surface height (offset from the rest level) and its gradient."""
    waves = [  # amplitude, wavelength, direction angle, phase
        (0.0104, 0.33, 0.35, 0.0),
        (0.0080, 0.23, 2.10, 1.3),
        (0.0064, 0.19, 4.00, 2.2),
        (0.0048, 0.41, 5.30, 0.7),
    ]
    h, hx, hz = 0.0, 0.0, 0.0
    for a, lam, ang, ph in waves:
        k = 2 * math.pi / lam
        kx, kz = k * math.cos(ang), k * math.sin(ang)
        t = kx * x + kz * z + ph
        h += a * math.sin(t)
        hx += a * kx * math.cos(t)
        hz += a * kz * math.cos(t)
    return h, hx, hz


def water_pool():
    s = Scene("water-pool")
    tile_a = s.material("tile-white", lambert((0.82, 0.85, 0.86)))
    tile_b = s.material("tile-blue", lambert((0.45, 0.68, 0.82)))
    ground_m = s.material("ground", lambert((0.62, 0.58, 0.52)))
    water_m = s.material("water", water())
    lamp_m = s.material("lamp", emitter(1000.0))

    x0, x1, z0, z1 = POOL["x0"], POOL["x1"], POOL["z0"], POOL["z1"]
    yb, ys = POOL["bottom"], POOL["surface"]

    # ground around the opening, 6 m x 6 m, four quads
    g = s.mesh("ground").prim(ground_m)
    G = 3.0
    up = (0, 1, 0)
    g.quad((-G, 0, -G), (-G, 0, z0), (G, 0, z0), (G, 0, -G), up)
    g.quad((-G, 0, z1), (-G, 0, G), (G, 0, G), (G, 0, z1), up)
    g.quad((-G, 0, z0), (-G, 0, z1), (x0, 0, z1), (x0, 0, z0), up)
    g.quad((x1, 0, z0), (x1, 0, z1), (G, 0, z1), (G, 0, z0), up)

    # basin: 10 cm tiles, chequered, facing into the pool
    t = 0.1
    nx, nz, ny = round((x1 - x0) / t), round((z1 - z0) / t), round(-yb / t)
    basin = s.mesh("basin")
    prims = [basin.prim(tile_a), basin.prim(tile_b)]
    add_grid_tiles(prims, (x0, yb, z0), (t, 0, 0), (0, 0, t), nx, nz, (0, 1, 0))        # floor
    add_grid_tiles(prims, (x0, yb, z0), (t, 0, 0), (0, t, 0), nx, ny, (0, 0, 1))        # back
    add_grid_tiles(prims, (x0, yb, z1), (t, 0, 0), (0, t, 0), nx, ny, (0, 0, -1))       # front
    add_grid_tiles(prims, (x0, yb, z0), (0, 0, t), (0, t, 0), nz, ny, (1, 0, 0))        # left
    add_grid_tiles(prims, (x1, yb, z0), (0, 0, t), (0, t, 0), nz, ny, (-1, 0, 0))       # right

    # water: a closed body 1 mm inside the basin with a wavy top
    e = 0.001
    wx0, wx1, wz0, wz1, wyb = x0 + e, x1 - e, z0 + e, z1 - e, yb + e
    nu, nv = 96, 60
    wp = s.mesh("water", closed=True).prim(water_m, smooth=True)
    xs = [wx0 + (wx1 - wx0) * i / nu for i in range(nu + 1)]
    zs = [wz0 + (wz1 - wz0) * j / nv for j in range(nv + 1)]
    top = {}
    for i, x in enumerate(xs):
        for j, z in enumerate(zs):
            h, hx, hz = pool_height(x, z)
            top[i, j] = wp.vertex((x, ys + h, z), (-hx, 1.0, -hz))
    for i in range(nu):
        for j in range(nv):
            a, b, c, d = top[i, j], top[i + 1, j], top[i + 1, j + 1], top[i, j + 1]
            wp.tri(a, b, c)
            wp.tri(a, c, d)
    # boundary loop of the top, in order around it
    loop = ([(i, 0) for i in range(nu)] + [(nu, j) for j in range(nv)] +
            [(i, nv) for i in range(nu, 0, -1)] + [(0, j) for j in range(nv, 0, -1)])
    cx, cz = (wx0 + wx1) / 2, (wz0 + wz1) / 2
    bottom_ids = []
    for k in range(len(loop)):
        pa = wp.positions[top[loop[k]]]
        pb = wp.positions[top[loop[(k + 1) % len(loop)]]]
        # outward direction of this side segment
        mid = ((pa[0] + pb[0]) / 2, 0, (pa[2] + pb[2]) / 2)
        if abs(pa[2] - pb[2]) < 1e-12:
            out = (0, 0, 1 if mid[2] > cz else -1)
        else:
            out = (1 if mid[0] > cx else -1, 0, 0)
        ia, ib = wp.vertex(pa, out), wp.vertex(pb, out)
        ja, jb = wp.vertex((pa[0], wyb, pa[2]), out), wp.vertex((pb[0], wyb, pb[2]), out)
        wp.tri(ia, ja, jb, out)
        wp.tri(ia, jb, ib, out)
        bottom_ids.append((pa[0], pa[2]))
    c = wp.vertex((cx, wyb, cz), (0, -1, 0))
    ring = [wp.vertex((x, wyb, z), (0, -1, 0)) for x, z in bottom_ids]
    for k in range(len(ring)):
        wp.tri(c, ring[k], ring[(k + 1) % len(ring)], (0, -1, 0))

    lamp_pos = (0.35, 2.3, -0.25)
    add_square_light(s.mesh("lamp", emitterFacing={"direction": [0, -1, 0]}).prim(lamp_m),
                     lamp_pos, 0.1, (0, -1, 0))
    s.set_camera((0.0, 1.5, 2.0), (0.1, -0.45, -0.15), 0.85)
    return s


def floor_lamps():
    s = Scene("floor-lamps")
    floor_m = s.material("floor", lambert((0.55, 0.42, 0.3)))
    wall_m = s.material("wall", lambert((0.8, 0.78, 0.72)))
    ceil_m = s.material("ceiling", lambert((0.85, 0.85, 0.85)))
    sofa_m = s.material("sofa", lambert((0.3, 0.36, 0.5)))
    table_m = s.material("table", lambert((0.45, 0.32, 0.22)))
    shelf_m = s.material("shelf", lambert((0.7, 0.7, 0.66)))
    shade_out = s.material("shade-outside", lambert((0.75, 0.62, 0.45)))
    shade_in = s.material("shade-inside", lambert((0.85, 0.85, 0.82)))
    metal_m = s.material("lamp-metal", lambert((0.2, 0.2, 0.2)))
    bulb_m = s.material("bulb", emitter(1000.0, (1.0, 0.85, 0.65)))

    X, Z, H = 2.5, 2.0, 2.6
    room = s.mesh("room")
    room.prim(floor_m).quad((-X, 0, -Z), (-X, 0, Z), (X, 0, Z), (X, 0, -Z), (0, 1, 0))
    room.prim(ceil_m).quad((-X, H, -Z), (X, H, -Z), (X, H, Z), (-X, H, Z), (0, -1, 0))
    w = room.prim(wall_m)
    w.quad((-X, 0, -Z), (X, 0, -Z), (X, H, -Z), (-X, H, -Z), (0, 0, 1))
    w.quad((-X, 0, Z), (-X, H, Z), (X, H, Z), (X, 0, Z), (0, 0, -1))
    w.quad((-X, 0, -Z), (-X, H, -Z), (-X, H, Z), (-X, 0, Z), (1, 0, 0))
    w.quad((X, 0, -Z), (X, 0, Z), (X, H, Z), (X, H, -Z), (-1, 0, 0))

    # sofa against the back wall, between the lamps
    sofa = s.mesh("sofa", closed=True)
    sp = sofa.prim(sofa_m)
    add_box(sp, (-1.0, 0.0, -1.95), (1.0, 0.42, -1.1))
    sofa2 = s.mesh("sofa-back", closed=True)
    add_box(sofa2.prim(sofa_m), (-1.0, 0.42, -1.95), (1.0, 0.85, -1.72))
    for i, x in enumerate((-1.18, 1.0)):
        add_box(s.mesh("sofa-arm-%d" % i, closed=True).prim(sofa_m),
                (x, 0.0, -1.95), (x + 0.18, 0.62, -1.1))
    # low table
    add_box(s.mesh("table-top", closed=True).prim(table_m), (-0.55, 0.38, -0.75), (0.55, 0.42, -0.2))
    add_box(s.mesh("table-base", closed=True).prim(table_m), (-0.4, 0.0, -0.6), (0.4, 0.38, -0.35))
    # a bookshelf on the left wall
    add_box(s.mesh("shelf", closed=True).prim(shelf_m), (-2.48, 0.0, -0.2), (-2.15, 1.9, 0.9))

    # floor lamps: base + pole + opaque shade (open top and bottom) around a bulb
    for k, (lx, lz) in enumerate(((-1.5, -1.5), (1.55, -1.35))):
        add_cylinder(s.mesh("lamp%d-base" % k, closed=True).prim(metal_m, smooth=True),
                     (lx, 0.0, lz), 0.16, 0.03, 32)
        add_cylinder(s.mesh("lamp%d-pole" % k, closed=True).prim(metal_m, smooth=True),
                     (lx, 0.03, lz), 0.012, 1.48, 16)
        shade = s.mesh("lamp%d-shade" % k, closed=True)
        profile = [(0.22, 1.36), (0.19, 1.48), (0.16, 1.60), (0.13, 1.72)]
        add_lathe_shell(shade.prim(shade_out, smooth=True), shade.prim(shade_in, smooth=True),
                        (lx, 0, lz), profile, 0.004, 48)
        c = (lx, 1.555, lz)
        add_sphere(s.mesh("lamp%d-bulb" % k, closed=True, hiddenFromCamera=True,
                          emitterFacing={"outwardFrom": list(c)}).prim(bulb_m, smooth=True),
                   c, 0.035, 24, 14)

    s.set_camera((0.0, 1.6, 1.9), (0.0, 1.0, -1.4), 1.1)
    return s


def bathroom():
    s = Scene("bathroom")
    wall_m = s.material("wall-tiles", glossy((0.78, 0.83, 0.84), 0.2))
    floor_m = s.material("floor-tiles", glossy((0.33, 0.34, 0.37), 0.2))
    floor_m2 = s.material("floor-tiles-light", glossy((0.6, 0.6, 0.6), 0.2))
    ceil_m = s.material("ceiling", lambert((0.85, 0.85, 0.85)))
    ceramic = s.material("ceramic", glossy((0.88, 0.88, 0.86), 0.08))
    mirror_m = s.material("mirror", mirror())
    glass_m = s.material("glass", glass())
    frosted = s.material("frosted-glass", glass(0.3))
    housing_m = s.material("housing", lambert((0.85, 0.85, 0.85)))
    lamp_m = s.material("lamp", emitter(100.0))

    R, H = 1.25, 2.5
    room = s.mesh("room")
    fl = [room.prim(floor_m), room.prim(floor_m2)]
    add_grid_tiles(fl, (-R, 0, -R), (0.25, 0, 0), (0, 0, 0.25), 10, 10, (0, 1, 0))
    room.prim(ceil_m).quad((-R, H, -R), (R, H, -R), (R, H, R), (-R, H, R), (0, -1, 0))
    w = room.prim(wall_m)
    w.quad((-R, 0, -R), (R, 0, -R), (R, H, -R), (-R, H, -R), (0, 0, 1))
    w.quad((-R, 0, R), (-R, H, R), (R, H, R), (R, 0, R), (0, 0, -1))
    w.quad((-R, 0, -R), (-R, H, -R), (-R, H, R), (-R, 0, R), (1, 0, 0))
    w.quad((R, 0, -R), (R, 0, R), (R, H, R), (R, H, -R), (-1, 0, 0))

    g = 0.002  # gap between fixtures and the walls they stand against
    # mirror on the back wall, above the basin
    add_box(s.mesh("mirror", closed=True).prim(mirror_m), (-0.65, 1.0, -R + g), (0.25, 1.85, -R + g + 0.008))
    # vanity with a basin recess
    add_tray(s.mesh("vanity", closed=True).prim(ceramic), (-0.6, 0.0, -R + g), (0.2, 0.85, -0.78), 0.07, 0.16)
    # bathtub along the left wall
    add_tray(s.mesh("bathtub", closed=True).prim(ceramic), (-R + g, 0.0, -0.25), (-0.53, 0.56, R - g), 0.07, 0.45)
    # shower tray and two glass screens in the back right corner
    add_box(s.mesh("shower-tray", closed=True).prim(ceramic), (0.552, 0.0, -R + g), (R - g, 0.05, -0.39))
    add_box(s.mesh("shower-screen-front", closed=True).prim(glass_m), (0.567, 0.051, -0.405), (R - 0.005, 2.0, -0.395))
    add_box(s.mesh("shower-screen-side", closed=True).prim(glass_m), (0.555, 0.051, -R + 0.005), (0.565, 2.0, -0.407))

    # ceiling lamp: open-bottomed housing, emitter facing down, frosted diffuser under it
    hw, y_lo = 0.16, 2.43
    hp = s.mesh("lamp-housing").prim(housing_m)
    hp.quad((-hw, y_lo, -hw), (hw, y_lo, -hw), (hw, H, -hw), (-hw, H, -hw), (0, 0, 1))
    hp.quad((-hw, y_lo, hw), (-hw, H, hw), (hw, H, hw), (hw, y_lo, hw), (0, 0, -1))
    hp.quad((-hw, y_lo, -hw), (-hw, H, -hw), (-hw, H, hw), (-hw, y_lo, hw), (1, 0, 0))
    hp.quad((hw, y_lo, -hw), (hw, y_lo, hw), (hw, H, hw), (hw, H, -hw), (-1, 0, 0))
    add_square_light(s.mesh("lamp", emitterFacing={"direction": [0, -1, 0]}).prim(lamp_m),
                     (0.0, 2.485, 0.0), 0.24, (0, -1, 0))
    add_box(s.mesh("diffuser", closed=True).prim(frosted), (-hw + 0.001, 2.432, -hw + 0.001),
            (hw - 0.001, 2.440, hw - 0.001))

    s.set_camera((0.9, 1.5, 1.15), (-0.55, 1.0, -1.0), 1.15)
    return s


def lantern():
    s = Scene("lantern")
    floor_m = s.material("floor", lambert((0.5, 0.45, 0.4)))
    wall_m = s.material("wall", lambert((0.8, 0.78, 0.74)))
    table_m = s.material("table", lambert((0.45, 0.32, 0.22)))
    frame_m = s.material("lantern-frame", lambert((0.12, 0.12, 0.12)))
    glass_m = s.material("lantern-glass", thin_glass())
    bulb_m = s.material("bulb", emitter(2000.0, (1.0, 0.8, 0.55)))

    X, Z, H = 1.6, 1.6, 2.4
    room = s.mesh("room")
    room.prim(floor_m).quad((-X, 0, -Z), (-X, 0, Z), (X, 0, Z), (X, 0, -Z), (0, 1, 0))
    w = room.prim(wall_m)
    w.quad((-X, H, -Z), (X, H, -Z), (X, H, Z), (-X, H, Z), (0, -1, 0))
    w.quad((-X, 0, -Z), (X, 0, -Z), (X, H, -Z), (-X, H, -Z), (0, 0, 1))
    w.quad((-X, 0, Z), (-X, H, Z), (X, H, Z), (X, 0, Z), (0, 0, -1))
    w.quad((-X, 0, -Z), (-X, H, -Z), (-X, H, Z), (-X, 0, Z), (1, 0, 0))
    w.quad((X, 0, -Z), (X, 0, Z), (X, H, Z), (X, H, -Z), (-1, 0, 0))

    # a table, and on it a lantern: four thin glass panes, a dark base and roof
    add_box(s.mesh("table-top", closed=True).prim(table_m), (-0.5, 0.7, -0.9), (0.5, 0.74, -0.3))
    add_box(s.mesh("table-leg", closed=True).prim(table_m), (-0.06, 0.0, -0.66), (0.06, 0.7, -0.54))
    cx, cz, hw, y0, y1 = 0.0, -0.6, 0.1, 0.76, 1.06
    add_box(s.mesh("lantern-base", closed=True).prim(frame_m), (cx - hw - 0.01, 0.74, cz - hw - 0.01),
            (cx + hw + 0.01, y0, cz + hw + 0.01))
    add_box(s.mesh("lantern-roof", closed=True).prim(frame_m), (cx - hw - 0.01, y1, cz - hw - 0.01),
            (cx + hw + 0.01, y1 + 0.02, cz + hw + 0.01))
    panes = s.mesh("lantern-panes").prim(glass_m)
    panes.quad((cx - hw, y0, cz - hw), (cx - hw, y1, cz - hw), (cx + hw, y1, cz - hw), (cx + hw, y0, cz - hw),
               (0, 0, -1))
    panes.quad((cx - hw, y0, cz + hw), (cx + hw, y0, cz + hw), (cx + hw, y1, cz + hw), (cx - hw, y1, cz + hw),
               (0, 0, 1))
    panes.quad((cx - hw, y0, cz - hw), (cx - hw, y0, cz + hw), (cx - hw, y1, cz + hw), (cx - hw, y1, cz - hw),
               (-1, 0, 0))
    panes.quad((cx + hw, y0, cz - hw), (cx + hw, y1, cz - hw), (cx + hw, y1, cz + hw), (cx + hw, y0, cz + hw),
               (1, 0, 0))
    c = (cx, 0.5 * (y0 + y1), cz)
    add_sphere(s.mesh("bulb", closed=True, emitterFacing={"outwardFrom": list(c)}).prim(bulb_m, smooth=True),
               c, 0.02, 24, 14)

    s.set_camera((0.9, 1.45, 1.4), (0.0, 0.8, -0.6), 0.9)
    return s


SCENES = {
    "cornell-box": cornell_box,
    "glass-torus": glass_torus,
    "water-pool": water_pool,
    "floor-lamps": floor_lamps,
    "bathroom": bathroom,
    "lantern": lantern,
}


# ----------------------------------------------------------------------------------------
# numerical stress scenes (--stress DIR; never written into scenes/): issue 6. Every one
# is a closed room (nothing escapes, nothing comes in), so a furnace argument bounds its
# radiance: with emitted radiance at most L and every diffuse albedo at most a (the other
# BSDFs conserve energy), no radiance anywhere exceeds L / (1 - a).

STRESS_ALBEDO = 0.5


def glow(strength, albedo=STRESS_ALBEDO, double_sided=True):
    """A Lambertian emitter of the stress scenes: albedo `albedo`, emitting `strength`."""
    m = lambert((albedo, albedo, albedo))
    m["emissiveFactor"] = [1.0, 1.0, 1.0]
    m["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
    m["doubleSided"] = double_sided
    return m


def metal(roughness):
    return {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1.0],
                                     "metallicFactor": 1.0, "roughnessFactor": roughness}}


def sliver_quad(prim, p0, p1, p2, p3, hint, aspect=1e-6):
    """Quad p0 p1 p2 p3 as a watertight fan of four triangles about a point `aspect` x
    its height inside the edge p0 p1: the triangle on that edge is a sliver of aspect
    ratio `aspect`."""
    h = sub(p3, p0)
    m = add(mul(add(p0, p1), 0.5), mul(h, aspect))
    ids = [prim.vertex(p) for p in (p0, p1, p2, p3, m)]
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
        prim.tri(ids[a], ids[b], ids[4], hint)


def box_quads(lo, hi, inward):
    """The six faces of box lo..hi as (corners, normal), normals in or out."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    c = mul(add(lo, hi), 0.5)
    faces = [
        [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
        [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
        [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
        [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
        [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
    ]
    out = []
    for q in faces:
        qc = mul(add(add(q[0], q[1]), add(q[2], q[3])), 0.25)
        n = norm(sub(qc, c))
        out.append((q, mul(n, -1.0) if inward else n))
    return out


def stress_room(prim, lo=(-0.5, 0.0, -0.5), hi=(0.5, 1.0, 0.5), slivers=False):
    for q, n in box_quads(lo, hi, inward=True):
        (sliver_quad if slivers else Primitive.quad)(prim, q[0], q[1], q[2], q[3], n)


def stress_lamp(s, strength, size=0.2, y=0.999):
    lamp = s.material("lamp", glow(strength, double_sided=False))
    add_square_light(s.mesh("lamp", emitterFacing={"direction": [0, -1, 0]}).prim(lamp),
                     (0.0, y, 0.0), size, (0, -1, 0))


def transform_scene(s, scale, offset=(0.0, 0.0, 0.0)):
    """Every position and the camera to offset + scale p (radiance is scale-invariant)."""
    for m in s.meshes:
        for p in m.prims:
            p.positions = [add(offset, mul(q, scale)) for q in p.positions]
    eye, target, yfov, aspect, znear = s.camera
    s.camera = (add(offset, mul(eye, scale)), add(offset, mul(target, scale)), yfov, aspect,
                znear * scale)
    s.camera_digits = 17
    return s


def stress_furnace():
    """Every surface emits 1 and reflects 1/2 (both sides): the radiance is
    sum_k 0.5^k everywhere, exactly. Walls and the block are fans with a 1e-6 sliver on
    each face. (No coincident emitters here: which of two coincident emitting surfaces
    is seen is ambiguous, and light tracing counts both.)"""
    s = Scene("stress-furnace")
    g = s.material("glow", glow(1.0))
    stress_room(s.mesh("room").prim(g), slivers=True)
    for q, n in box_quads((-0.2, 0.0, -0.25), (0.1, 0.45, 0.05), inward=False):
        sliver_quad(s.mesh("block", closed=True).prim(g), q[0], q[1], q[2], q[3], n)
    s.set_camera((0.3, 0.7, 0.45), (-0.05, 0.2, -0.1), 1.0)
    return s


def stress_inside_box():
    """A lit room with the camera inside a closed opaque box: the image is exactly 0."""
    s = Scene("stress-inside-box")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    stress_room(s.mesh("room").prim(wall))
    for q, n in box_quads((-0.2, 0.2, -0.2), (0.2, 0.6, 0.2), inward=False):
        s.mesh("box", closed=True).prim(wall).quad(q[0], q[1], q[2], q[3], n)
    stress_lamp(s, 10.0)
    s.set_camera((0.0, 0.4, 0.1), (0.0, 0.35, -0.5), 1.2)
    return s


def stress_box(strength=10.0, lamp_size=0.2):
    """The reference room of the scale and radiance variants: Lambertian, albedo <= 0.5,
    a turned block, a square ceiling lamp."""
    s = Scene("stress-box")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    red = s.material("red", lambert((0.5, 0.1, 0.1)))
    room = s.mesh("room")
    for i, (q, n) in enumerate(box_quads((-0.5, 0.0, -0.5), (0.5, 1.0, 0.5), inward=True)):
        room.prim(red if i == 0 else wall).quad(q[0], q[1], q[2], q[3], n)
    add_box(s.mesh("block", closed=True).prim(wall), (-0.3, 0.0, -0.3), (0.0, 0.55, 0.0),
            angle=math.radians(20))
    stress_lamp(s, strength, lamp_size)
    s.set_camera((0.2, 0.5, 0.45), (-0.1, 0.35, -0.5), 1.1)
    return s


def stress_box_variant(name, **kw):
    def make():
        scale, offset = kw.get("scale", 1.0), kw.get("offset", (0.0, 0.0, 0.0))
        if "tiny" in kw:  # the same power from a lamp of 1e-8 the ceiling's area
            side = math.sqrt(1e-8)
            s = stress_box(10.0 * (0.2 / side) ** 2, side)
        else:
            s = stress_box(kw.get("strength", 10.0))
        s.name = name
        if scale != 1.0 or offset != (0.0, 0.0, 0.0):
            transform_scene(s, scale, offset)
        return s
    return make


def stress_materials():
    """Rough and smooth glossy and metal (roughness 0, 1e-4, 1), glass of ior 1 and 3, a
    glass cube turned 45 degrees (total internal reflection) and two coincident patches
    of different albedo on the back wall."""
    s = Scene("stress-materials")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    stress_room(s.mesh("room").prim(wall))
    mats = [("glossy-r0", glossy((0.5, 0.5, 0.5), 0.0)), ("glossy-r1e-4", glossy((0.5, 0.5, 0.5), 1e-4)),
            ("glossy-r1", glossy((0.5, 0.5, 0.5), 1.0)), ("metal-r0", metal(0.0)),
            ("metal-r1e-4", metal(1e-4)), ("metal-r1", metal(1.0)),
            ("glass-ior1", dielectric(1.0)), ("glass-ior3", dielectric(3.0))]
    for i, (name, m) in enumerate(mats):
        c = (-0.35 + 0.23 * (i % 4), 0.12 + 0.3 * (i // 4), -0.3 + 0.1 * (i // 4))
        add_sphere(s.mesh(name, closed=True).prim(s.material(name, m), smooth=True), c, 0.1, 8, 4)
    glass_m = s.material("glass-tir", glass())
    add_box(s.mesh("glass-cube", closed=True).prim(glass_m), (0.15, 0.55, 0.0), (0.35, 0.75, 0.2),
            angle=math.radians(45))
    red = s.material("patch-red", lambert((0.5, 0.1, 0.1)))
    green = s.material("patch-green", lambert((0.1, 0.5, 0.1)))
    for m, name in ((red, "patch-a"), (green, "patch-b")):
        s.mesh(name).prim(m).quad((-0.3, 0.4, -0.5), (0.3, 0.4, -0.5), (0.3, 0.9, -0.5),
                                  (-0.3, 0.9, -0.5), (0, 0, 1))
    stress_lamp(s, 10.0)
    s.set_camera((0.1, 0.5, 0.48), (-0.05, 0.4, -0.5), 1.2)
    return s


def stress_grazing():
    """A corridor seen from 1 mm above its floor, lit by a lamp 0.5-20 mm above the floor
    at its far end: camera rays and light meet the floor at grazing angles. The floor has
    strips of Lambertian, glossy roughness 1e-4 and smooth metal."""
    s = Scene("stress-grazing")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    x0, x1, z0, z1, H = -0.5, 0.5, -4.0, 0.5, 0.5
    room = s.mesh("room").prim(wall)
    for q, n in box_quads((x0, 0.0, z0), (x1, H, z1), inward=True):
        if n[1] <= 0.5:  # all but the floor
            room.quad(q[0], q[1], q[2], q[3], n)
    strips = [s.material("floor-lambert", lambert((0.5, 0.5, 0.5))),
              s.material("floor-glossy-r1e-4", glossy((0.5, 0.5, 0.5), 1e-4)),
              s.material("floor-metal-r0", metal(0.0))]
    for i in range(3):
        a, b = x0 + (x1 - x0) * i / 3, x0 + (x1 - x0) * (i + 1) / 3
        s.mesh("floor-%d" % i).prim(strips[i]).quad((a, 0, z0), (a, 0, z1), (b, 0, z1), (b, 0, z0),
                                                  (0, 1, 0))
    lamp = s.material("lamp", glow(100.0, double_sided=False))
    s.mesh("lamp", emitterFacing={"direction": [0, 0, 1]}).prim(lamp).quad(
        (x0 + 0.01, 0.0005, z0 + 0.001), (x1 - 0.01, 0.0005, z0 + 0.001),
        (x1 - 0.01, 0.0205, z0 + 0.001), (x0 + 0.01, 0.0205, z0 + 0.001), (0, 0, 1))
    s.set_camera((0.0, 0.001, 0.45), (0.0, 0.0, z0), 0.6)
    return s


def stress_lamp_in_glass():
    """The only lamp, a small cube emitting outward, inside a closed glass sphere."""
    s = Scene("stress-lamp-in-glass")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    stress_room(s.mesh("room").prim(wall))
    add_sphere(s.mesh("globe", closed=True).prim(s.material("glass", glass()), smooth=True),
               (0.0, 0.5, 0.0), 0.2, 12, 6)
    lamp = s.material("lamp", glow(100.0, double_sided=False))
    lp = s.mesh("lamp", closed=True, emitterFacing={"outwardFrom": [0.0, 0.5, 0.0]}).prim(lamp)
    for q, n in box_quads((-0.03, 0.47, -0.03), (0.03, 0.53, 0.03), inward=False):
        lp.quad(q[0], q[1], q[2], q[3], n)
    s.set_camera((0.3, 0.6, 0.45), (0.0, 0.45, 0.0), 1.1)
    return s


def stress_hidden_lamp():
    """A small bright lamp inside a closed opaque shade whose top has one 4 cm square
    gap: almost every path carries nothing (MMLT's chains must find the gap)."""
    s = Scene("stress-hidden-lamp")
    wall = s.material("wall", lambert((0.5, 0.5, 0.5)))
    stress_room(s.mesh("room").prim(wall))
    shade = s.mesh("shade").prim(s.material("shade", lambert((0.5, 0.5, 0.5))))
    lo, hi, g = (-0.1, 0.2, -0.1), (0.1, 0.4, 0.1), 0.02
    for q, n in box_quads(lo, hi, inward=False):
        if n[1] < 0.5:
            shade.quad(q[0], q[1], q[2], q[3], n)
    y = hi[1]
    up = (0, 1, 0)  # the top, four quads around the gap |x|, |z| < g
    shade.quad((lo[0], y, lo[2]), (lo[0], y, -g), (hi[0], y, -g), (hi[0], y, lo[2]), up)
    shade.quad((lo[0], y, g), (lo[0], y, hi[2]), (hi[0], y, hi[2]), (hi[0], y, g), up)
    shade.quad((lo[0], y, -g), (lo[0], y, g), (-g, y, g), (-g, y, -g), up)
    shade.quad((g, y, -g), (g, y, g), (hi[0], y, g), (hi[0], y, -g), up)
    lamp = s.material("lamp", glow(1000.0, double_sided=False))
    lp = s.mesh("lamp", closed=True, emitterFacing={"outwardFrom": [0.0, 0.25, 0.0]}).prim(lamp)
    for q, n in box_quads((-0.015, 0.235, -0.015), (0.015, 0.265, 0.015), inward=False):
        lp.quad(q[0], q[1], q[2], q[3], n)
    s.set_camera((0.3, 0.35, 0.45), (0.0, 0.4, -0.3), 1.2)
    return s


STRESS_SCENES = {
    "stress-furnace": stress_furnace,
    "stress-inside-box": stress_inside_box,
    "stress-box": stress_box_variant("stress-box"),
    "stress-box-scale1e-4": stress_box_variant("stress-box-scale1e-4", scale=1e-4),
    "stress-box-scale1e4": stress_box_variant("stress-box-scale1e4", scale=1e4),
    "stress-box-offset1e5": stress_box_variant("stress-box-offset1e5", offset=(1e5, 1e5, 1e5)),
    "stress-box-L1e-6": stress_box_variant("stress-box-L1e-6", strength=1e-6),
    "stress-box-L1e6": stress_box_variant("stress-box-L1e6", strength=1e6),
    "stress-box-tiny-lamp": stress_box_variant("stress-box-tiny-lamp", tiny=True),
    "stress-materials": stress_materials,
    "stress-grazing": stress_grazing,
    "stress-lamp-in-glass": stress_lamp_in_glass,
    "stress-hidden-lamp": stress_hidden_lamp,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)),
                    help="output folder (default: the folder holding this script)")
    ap.add_argument("--only", action="append", choices=sorted(SCENES),
                    help="write only this scene (repeatable)")
    ap.add_argument("--stress", metavar="DIR",
                    help="write the numerical stress scenes (issue 6) into DIR/<name>/ instead")
    args = ap.parse_args()
    table = SCENES
    if args.stress:
        table, args.out, args.only = STRESS_SCENES, args.stress, None
    for name in args.only or list(table):
        scene = table[name]()
        path = scene.write(args.out)
        print("%-12s %6d triangles  %s" % (name, scene.triangle_count(), path))


if __name__ == "__main__":
    main()
