#!/usr/bin/python3
"""Writes a procedural equirectangular sky (a Radiance .hdr, which selmlt --env reads): a
blue gradient brighter towards the horizon, a darker ground below it, and a small sun.
For benches and demos where no HDR photograph of a sky is at hand (none is committed).

Usage: bench/sky_map.py OUT.hdr [--width 512] [--sun-elevation 35] [--sun-azimuth 60]
                        [--sun 20000]
The sun is a disk of 0.53 degrees at the given elevation and azimuth (degrees; azimuth 0
is the map's middle, -Z, and 90 is +X, as kernels/lights/environment.h reads the map).
"""

import argparse
import math
import struct


def rgbe(r, g, b):
    m = max(r, g, b)
    if m < 1e-32:
        return b"\0\0\0\0"
    e = math.frexp(m)[1]
    s = 256.0 / (2.0 ** e) * 0.9999
    return bytes((int(r * s), int(g * s), int(b * s), e + 128))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--width", type=int, default=512)
    p.add_argument("--sun-elevation", type=float, default=35.0)
    p.add_argument("--sun-azimuth", type=float, default=60.0)
    p.add_argument("--sun", type=float, default=20000.0, help="the sun's radiance")
    a = p.parse_args()
    w, h = a.width, a.width // 2
    el, az = math.radians(a.sun_elevation), math.radians(a.sun_azimuth)
    sun = (math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az))
    cos_sun = math.cos(math.radians(0.53 / 2))
    rows = []
    for y in range(h):
        th = math.pi * (y + 0.5) / h
        row = bytearray()
        for x in range(w):
            ph = 2 * math.pi * (x + 0.5) / w - math.pi
            d = (math.sin(th) * math.sin(ph), math.cos(th), -math.sin(th) * math.cos(ph))
            up = d[1]
            if up >= 0:
                t = 1 - up
                c = (0.25 + 0.6 * t ** 3, 0.45 + 0.45 * t ** 3, 0.95 + 0.05 * t)
            else:
                c = (0.18, 0.16, 0.14)
            # A sun disk: the texels whose centre direction is within its radius (at least
            # the one nearest to it, so that small maps keep a sun).
            if sum(d[i] * sun[i] for i in range(3)) >= cos_sun:
                c = (a.sun, 0.95 * a.sun, 0.85 * a.sun)
            row += rgbe(*c)
        rows.append(bytes(row))
    # At least the texel nearest to the sun (the disk is smaller than a texel of most maps).
    sy = min(h - 1, max(0, int((math.pi / 2 - el) / math.pi * h)))
    sx = min(w - 1, max(0, int((az + math.pi) / (2 * math.pi) * w)))
    row = bytearray(rows[sy])
    row[4 * sx:4 * sx + 4] = rgbe(a.sun, 0.95 * a.sun, 0.85 * a.sun)
    rows[sy] = bytes(row)
    with open(a.out, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        f.write(("-Y %d +X %d\n" % (h, w)).encode())
        for r in rows:
            f.write(r)


if __name__ == "__main__":
    main()
