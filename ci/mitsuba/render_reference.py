#!/usr/bin/env python3
"""Renders a scene exported by `radioray export-mitsuba` with Mitsuba 3 into a cache.

    render_reference.py SCENE_DIR --spp N [--seed S] [--cache DIR] [--lookup] [--runs K]

SCENE_DIR holds scene.xml and the files it names. The image is rendered with the scene's
own integrator (the exporter writes Mitsuba's `path` with max_depth -1, rr_depth 5, as
radioray's path tracer) at the scene's film size, N samples per pixel, in passes of at
most 2^22 samples (each pass its own seed; the passes are averaged in float64), and
written as linear float32 RGB OpenEXR to

    DIR/<key>.exr   and beside it   DIR/<key>.json

where <key> (radioray_mitsuba.cache_key) hashes scene.xml, every file it references, the
size, N, the seed, Mitsuba's version and the variant. The JSON holds the key, size, spp,
seed, variant, Mitsuba version, the number of passes, `warmup_s` (a first render of one
pass, which includes the JIT compile, discarded) and `wall_s` (the render after it; with
--runs K the median of K renders, all listed in `wall_runs_s`). A reference already in
the cache is not rendered again.

--lookup renders nothing: it prints where the reference would be and whether it exists.

On success stdout is one JSON line: {"key", "exr", "json", "exists" (the EXR is there now),
"rendered" (by this call), "variant", "version", "spp", "seed", "width", "height"}; radioray's
bench and tests read it. Messages go to stderr.
Exit status 1 for bad arguments or a missing scene, 2 when Mitsuba cannot be imported.
"""

import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import radioray_mitsuba as rm  # noqa: E402

# The most samples one pass traces at once (Dr.Jit keeps every lane's state in memory).
PASS_SAMPLES = 1 << 22


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene_dir")
    parser.add_argument("--spp", type=int, required=True, help="samples per pixel")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", default="target/mitsuba-references", help="cache folder")
    parser.add_argument("--lookup", action="store_true", help="only say where the reference is and whether it exists")
    parser.add_argument("--runs", type=int, default=1, help="timed renders after the warm-up (median in wall_s)")
    parser.add_argument("--force", action="store_true", help="render even when the cache has the reference")
    args = parser.parse_args()
    if args.spp < 1 or args.runs < 1:
        parser.error("--spp and --runs must be at least 1")

    try:
        mi, variant = rm.import_mitsuba()
    except SystemExit as e:
        print(e, file=sys.stderr)
        sys.exit(2)
    import numpy as np

    scene = rm.load_scene(mi, args.scene_dir)
    film = scene.sensors()[0].film()
    width, height = (int(v) for v in film.crop_size())
    key = rm.cache_key(args.scene_dir, width, height, args.spp, args.seed, mi.__version__, variant)
    exr = os.path.abspath(os.path.join(args.cache, f"{key}.exr"))
    meta = exr[: -len(".exr")] + ".json"
    cached = os.path.isfile(exr) and os.path.isfile(meta)
    answer = {"key": key, "exr": exr, "json": meta, "exists": cached, "rendered": False, "variant": variant,
              "version": mi.__version__, "spp": args.spp, "seed": args.seed, "width": width, "height": height}
    if args.lookup or (cached and not args.force):
        print(json.dumps(answer))
        return

    # Passes of equal spp, so every pass runs the same compiled kernel.
    passes = max(1, -(-args.spp * width * height // PASS_SAMPLES))
    while args.spp % passes:
        passes += 1
    pass_spp = args.spp // passes

    def render_once():
        total = np.zeros((height, width, 3), dtype=np.float64)
        for k in range(passes):
            image = mi.render(scene, spp=pass_spp, seed=args.seed * passes + k)
            total += np.array(image, dtype=np.float64)[:, :, :3]
        return total / passes

    started = time.perf_counter()
    mi.render(scene, spp=pass_spp, seed=0xFFFFFF)  # warm-up: compiles the kernels
    import drjit as dr
    dr.sync_thread()
    warmup = time.perf_counter() - started
    walls, image = [], None
    for run in range(args.runs):
        started = time.perf_counter()
        result = render_once()
        walls.append(time.perf_counter() - started)
        if image is None:
            image = result
    os.makedirs(args.cache, exist_ok=True)
    partial = exr[: -len(".exr")] + ".partial.exr"
    mi.Bitmap(image.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(partial)
    os.replace(partial, exr)
    answer.update(exists=True, rendered=True)
    info = dict(answer, passes=passes, warmup_s=warmup, wall_s=statistics.median(walls),
                wall_runs_s=walls, scene_dir=os.path.abspath(args.scene_dir))
    with open(meta + ".partial", "w") as f:
        json.dump(info, f, indent=1)
    os.replace(meta + ".partial", meta)
    rm.log(f"{width}x{height}, {args.spp} spp ({passes} passes), {variant}: {statistics.median(walls):.3f} s "
           f"(warm-up {warmup:.3f} s) -> {exr}")
    print(json.dumps(answer))


if __name__ == "__main__":
    main()
