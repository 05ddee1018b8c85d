#!/usr/bin/env python3
"""A tessellated mesh for measuring mesh clustering (README, "Mesh clusters").

    ci/mesh/bumpy_ball.py N DIR

writes DIR/ballN.glb, a bumpy ball of 2·(N − 1)·N triangles (an N × N latitude-longitude
grid, radius 62 mm, 4 % bumps: the same ball as `cornell_with_a_bumpy_ball` in
tests/indirect_faces.rs), and DIR/ballN.toml, the built-in Cornell box with the ball
included at (400, 75, 140) mm, 10 mm over the floor by the red wall. N = 447 gives the
README's 398 724 triangles, N = 707 its 998 284. Python's standard library only.
"""
import json
import math
import pathlib
import struct
import sys


def ball(n):
    vertices = []
    for i in range(n):
        theta = math.pi * (i + 0.5) / n
        for j in range(n):
            phi = 2 * math.pi * j / n
            r = 62.0 * (1 + 0.04 * math.sin(9 * theta) * math.sin(9 * phi))
            vertices.append((r * math.sin(theta) * math.cos(phi), r * math.cos(theta), r * math.sin(theta) * math.sin(phi)))
    triangles = []
    for i in range(n - 1):
        for j in range(n):
            a, b = i * n + j, i * n + (j + 1) % n
            c, d = (i + 1) * n + j, (i + 1) * n + (j + 1) % n
            triangles += [(a, b, c), (b, d, c)]  # counter-clockwise seen from outside
    return vertices, triangles


def glb(vertices, triangles, name="ball", colour=(0.7, 0.7, 0.7)):
    vb = b"".join(struct.pack("<3f", *v) for v in vertices)
    ib = b"".join(struct.pack("<3I", *t) for t in triangles)
    lo = [min(v[k] for v in vertices) for k in range(3)]
    hi = [max(v[k] for v in vertices) for k in range(3)]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "materials": [{"name": name, "pbrMetallicRoughness": {"baseColorFactor": [*colour, 1], "metallicFactor": 0, "roughnessFactor": 1}}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "buffers": [{"byteLength": len(vb) + len(ib)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(vb)},
            {"buffer": 0, "byteOffset": len(vb), "byteLength": len(ib)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(vertices), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": 3 * len(triangles), "type": "SCALAR"},
        ],
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    data = vb + ib
    data += b"\0" * (-len(data) % 4)
    header = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(data))
    return header + struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(data), 0x004E4942) + data


def main():
    if len(sys.argv) != 3 or not sys.argv[1].isdigit() or int(sys.argv[1]) < 3:
        sys.exit(__doc__)
    n, out = int(sys.argv[1]), pathlib.Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    vertices, triangles = ball(n)
    (out / f"ball{n}.glb").write_bytes(glb(vertices, triangles))
    cornell = (pathlib.Path(__file__).resolve().parents[2] / "scenes" / "cornell.toml").read_text()
    include = f'\n[[include]]\nfile = "ball{n}.glb"\ntranslate = [400.0, 75.0, 140.0]\n'
    (out / f"ball{n}.toml").write_text(cornell + include)
    print(f"{out / f'ball{n}.toml'}: the Cornell box and a ball of {len(triangles)} triangles")


if __name__ == "__main__":
    main()
