#!/usr/bin/env python3
"""The tessellated meshes of the shipped scenes, written again from their definitions.

    ci/mesh/shipped.py [--check]

scenes/models/bumpy_ball.glb (scenes/bumpy_ball.toml): bumpy_ball.py's ball on a 96 x 96
grid, 18 240 triangles. scenes/stress/models/divider.glb (scenes/stress/tessellated_divider.toml):
a closed slab 2 cm thick, 1 m tall and 2 m long, each side a grid of 3.1 cm squares (8 576
triangles: small enough to be clustered). --check fails if a file differs from what this script writes (the files are
committed so a clean clone renders them without Python). Python's standard library only.
"""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bumpy_ball import ball, glb  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def divider(x0=0.05, x1=0.07, height=1.0, z0=-1.0, z1=1.0, n_z=64, n_y=32):
    """A closed box x0..x1, 0..height, z0..z1, its faces outward, its long sides cut into
    n_z x n_y squares (each two triangles), the rest into strips as long."""
    vertices, triangles = [], []

    def grid(corner, u, v, nu, nv):
        # corner + i/nu·u + j/nv·v; counter-clockwise seen from u × v.
        first = len(vertices)
        for j in range(nv + 1):
            for i in range(nu + 1):
                vertices.append(tuple(corner[k] + u[k] * i / nu + v[k] * j / nv for k in range(3)))
        for j in range(nv):
            for i in range(nu):
                a = first + j * (nu + 1) + i
                b, c, d = a + 1, a + nu + 1, a + nu + 2
                triangles.extend([(a, b, d), (a, d, c)])

    t = x1 - x0
    grid((x0, 0, z0), (0, 0, z1 - z0), (0, height, 0), n_z, n_y)  # -x side
    grid((x1, 0, z1), (0, 0, z0 - z1), (0, height, 0), n_z, n_y)  # +x side
    grid((x0, height, z0), (0, 0, z1 - z0), (t, 0, 0), n_z, 1)  # top
    grid((x0, 0, z0), (t, 0, 0), (0, 0, z1 - z0), 1, n_z)  # bottom, on the floor
    grid((x0, 0, z0), (0, height, 0), (t, 0, 0), n_y, 1)  # z0 end
    grid((x1, 0, z1), (0, height, 0), (-t, 0, 0), n_y, 1)  # z1 end
    return vertices, triangles


def files():
    v, t = ball(96)
    yield ROOT / "scenes" / "models" / "bumpy_ball.glb", glb(v, t)
    v, t = divider()
    yield ROOT / "scenes" / "stress" / "models" / "divider.glb", glb(v, t, "divider", (0.7, 0.7, 0.7))


def main():
    check = sys.argv[1:] == ["--check"]
    if sys.argv[1:] not in ([], ["--check"]):
        sys.exit(__doc__)
    stale = []
    for path, data in files():
        if check:
            if not path.is_file() or path.read_bytes() != data:
                stale.append(str(path.relative_to(ROOT)))
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
            print(f"{path.relative_to(ROOT)}: {len(data)} bytes")
    if stale:
        sys.exit(f"ci/mesh/shipped.py: out of date (run it again): {', '.join(stale)}")


if __name__ == "__main__":
    main()
