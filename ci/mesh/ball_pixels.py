#!/usr/bin/env python3
"""The ball's pixels of a bumpy_ball.py render against a reference (README, "Mesh clusters").

    target/mitsuba-venv/bin/python ci/mesh/ball_pixels.py REFERENCE.exr IMAGE.exr ...

For each image: the mean of the pixels inside 92 % of the ball's projected radius (from the
Cornell box's camera) over the reference's, less one, and their relMSE (ε = 0.01); then the
same over the whole image. Reads EXR with Mitsuba's Bitmap (ci/mitsuba_setup.sh's venv).
"""
import math
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")


def load(path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    ref = load(sys.argv[1])
    h, w = ref.shape[:2]
    f = 0.5 * h / math.tan(math.radians(39.30764811610662 / 2))
    c = np.array([400.0 - 278.0, 75.0 - 273.0, 140.0 + 800.0])
    x, y, r = 0.5 * w - f * c[0] / c[2], 0.5 * h - f * c[1] / c[2], f * 62.0 / c[2]
    rows, cols = np.mgrid[0:h, 0:w]
    disc = (cols + 0.5 - x) ** 2 + (rows + 0.5 - y) ** 2 < (0.92 * r) ** 2
    for path in sys.argv[2:]:
        img = load(path)
        a, b = img[disc], ref[disc]
        print(
            f"{path}: ball ({disc.sum()} px) mean {a.mean() / b.mean() - 1:+.2%} relMSE {np.mean((a - b) ** 2 / (b ** 2 + 0.01)):.5f}"
            f" | image mean {img.mean() / ref.mean() - 1:+.2%} relMSE {np.mean((img - ref) ** 2 / (ref ** 2 + 0.01)):.5f}"
        )


if __name__ == "__main__":
    main()
