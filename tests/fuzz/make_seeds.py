#!/usr/bin/env python3
"""Writes the fuzz target's seed corpus into OUT from the glTF scenes under the given
folders: each .glb as it is, each .gltf made self-contained (external buffers and images
inlined as data URIs; an image too large for the budget is replaced by a 1x1 PNG), each
at most --max-bytes. The fuzz target reads no external file, hence the inlining."""
import argparse
import base64
import json
import os
import struct
import sys
import urllib.parse
import zlib


def tiny_png():
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xffffffff)
    ihdr = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
            chunk(b"IDAT", zlib.compress(b"\x00\x80\x80\x80")) + chunk(b"IEND", b""))


def data_uri(mime, data):
    return "data:%s;base64,%s" % (mime, base64.b64encode(data).decode())


def inline_gltf(path, max_bytes):
    with open(path, "rb") as f:
        doc = json.load(f)
    base = os.path.dirname(path)
    for buf in doc.get("buffers", []):
        uri = buf.get("uri")
        if uri and not uri.startswith("data:"):
            with open(os.path.join(base, urllib.parse.unquote(uri)), "rb") as f:
                buf["uri"] = data_uri("application/octet-stream", f.read())
    budget = max_bytes - len(json.dumps(doc, separators=(",", ":")))
    for img in doc.get("images", []):
        uri = img.get("uri")
        if uri and not uri.startswith("data:"):
            p = os.path.join(base, urllib.parse.unquote(uri))
            data = open(p, "rb").read() if os.path.isfile(p) else b""
            if not data or len(data) * 4 // 3 + 64 > budget // 2:
                data = tiny_png()
            budget -= len(data) * 4 // 3 + 64
            mime = "image/png" if data[:4] == b"\x89PNG" else "image/jpeg"
            img["uri"] = data_uri(mime, data)
    return json.dumps(doc, separators=(",", ":")).encode()


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out")
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--max-bytes", type=int, default=512 * 1024)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    written = 0
    for folder in args.folders:
        for root, _, files in sorted(os.walk(folder)):
            for name in sorted(files):
                path = os.path.join(root, name)
                try:
                    if name.endswith(".glb"):
                        data = open(path, "rb").read()
                    elif name.endswith(".gltf"):
                        data = inline_gltf(path, args.max_bytes)
                    else:
                        continue
                except (OSError, ValueError) as e:
                    print("make_seeds: skipped %s (%s)" % (path, e), file=sys.stderr)
                    continue
                if len(data) > args.max_bytes:
                    print("make_seeds: skipped %s (%d bytes)" % (path, len(data)), file=sys.stderr)
                    continue
                with open(os.path.join(args.out, "seed-%s-%s" % (os.path.basename(root), name)), "wb") as f:
                    f.write(data)
                written += 1
    print("make_seeds: %d seeds in %s" % (written, args.out))
    return 0 if written else 1


if __name__ == "__main__":
    sys.exit(main())
