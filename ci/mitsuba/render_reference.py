#!/usr/bin/env python3
"""Renders a scene exported by `radioray export-mitsuba` with Mitsuba 3 into a cache.

    render_reference.py SCENE_DIR --spp N [--seed S] [--cache DIR] [--lookup] [--runs K] [--light]
                        [--shipped DIR]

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

--light renders the particle-tracer composite instead (for point lights seen through
mirrors or glass, whose caustics no path tracer finds): Mitsuba's `ptracer` where the
camera's ray first meets a surface with a non-delta lobe, plus the scene's `path` times
the fraction of each pixel's rays (8 x 8) that first meet a delta surface (mirror, glass).
Exact for pure materials away from silhouettes; a silhouette pixel mixing both errs by at
most a quarter of the difference of its parts; a mixed material's mirror lobe is missed.

Beside it, DIR/<key>.diffuse.exr: per pixel the fraction of its rays that first meet a
purely diffuse surface (1 where every ray does; a surface that is also part mirror or glass
is left out, its mirror lobe being what the composite misses), the mask of the pixels it
holds every path of (`compare --mask`); its JSON answer names it as "mask".

--shipped DIR answers from DIR/<key>.exr (and .json, .diffuse.exr) where the repository
ships the reference (ci/mitsuba/references: the tests' references, so CI does not render
them again on every clean clone; the bench's timed renders never use it). With
RADIORAY_MITSUBA_KEY_LOG set, each such lookup appends its key to that file.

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
    parser.add_argument("--shipped", metavar="DIR",
                        help="look in DIR (ci/mitsuba/references) first: a reference shipped with the "
                             "repository for this key is answered from there, not rendered")
    parser.add_argument("--light", action="store_true",
                        help="the particle-tracer composite: Mitsuba's ptracer where the camera first sees a "
                             "non-delta surface, the scene's path tracer elsewhere (point lights through mirrors "
                             "or glass, which a path tracer never finds)")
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
    reference = "light" if args.light else "path"
    key = rm.cache_key(args.scene_dir, width, height, args.spp, args.seed, mi.__version__, variant, reference)
    exr = os.path.abspath(os.path.join(args.cache, f"{key}.exr"))
    meta = exr[: -len(".exr")] + ".json"
    mask = exr[: -len(".exr")] + ".diffuse.exr"
    cached = os.path.isfile(exr) and os.path.isfile(meta) and (not args.light or os.path.isfile(mask))
    answer = {"key": key, "exr": exr, "json": meta, "exists": cached, "rendered": False, "reference": reference,
              "mask": mask if args.light else None, "variant": variant,
              "version": mi.__version__, "spp": args.spp, "seed": args.seed, "width": width, "height": height}
    if args.shipped:
        # Every key a shipped-eligible lookup asks for, so ci/test.sh can find shipped
        # references no test reads any more (ci/mitsuba/ship_references.sh).
        log_path = os.environ.get("RADIORAY_MITSUBA_KEY_LOG")
        if log_path:
            with open(log_path, "a") as f:
                f.write(f"{key}\n")
        base = os.path.abspath(os.path.join(args.shipped, key))
        files = [base + ".exr", base + ".json"] + ([base + ".diffuse.exr"] if args.light else [])
        if not args.force and all(os.path.isfile(f) for f in files):
            answer.update(exr=files[0], json=files[1], exists=True, shipped=True)
            if args.light:
                answer.update(mask=files[2])
            print(json.dumps(answer))
            return
    if args.lookup or (cached and not args.force):
        print(json.dumps(answer))
        return

    # Passes of equal spp, so every pass runs the same compiled kernel.
    passes = max(1, -(-args.spp * width * height // PASS_SAMPLES))
    while args.spp % passes:
        passes += 1
    pass_spp = args.spp // passes

    integrators = [None]
    if args.light:
        props = rm.scene_integrator(args.scene_dir)
        integrators.append(mi.load_dict({"type": "ptracer", "max_depth": props.get("max_depth", -1),
                                         "rr_depth": props.get("rr_depth", 5)}))
        # The path tracer counts only where the camera first sees a delta surface (the
        # fraction of each pixel's rays that do); the particle tracer holds the rest.
        path_share = 1.0 - rm.diffuse_first_fraction(mi, scene, width, height)[:, :, None]

    def render_with(integrator, seed):
        image = mi.render(scene, spp=pass_spp, seed=seed) if integrator is None else \
            mi.render(scene, integrator=integrator, spp=pass_spp, seed=seed)
        return np.array(image, dtype=np.float64)[:, :, :3]

    def render_once():
        total = np.zeros((height, width, 3), dtype=np.float64)
        for k in range(passes):
            total += render_with(integrators[0], args.seed * passes + k)
        total /= passes
        if args.light:
            light = np.zeros((height, width, 3), dtype=np.float64)
            for k in range(passes):
                light += render_with(integrators[1], args.seed * passes + k)
            total = light / passes + path_share * total
        return total

    started = time.perf_counter()
    for integrator in integrators:  # warm-up: compiles the kernels
        render_with(integrator, 0xFFFFFF)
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
    if args.light:
        # The pixels this reference holds every path of (compare --mask): 1 where all of a
        # pixel's rays first meet a purely diffuse surface. Where the first surface is also
        # part mirror (or glass), neither integrator holds the paths of that lobe: the
        # particle tracer cannot end on it, and the path tracer counts only where the first
        # surface is delta alone.
        held = rm.diffuse_first_fraction(mi, scene, width, height, without_delta=True)[:, :, None]
        diffuse = np.repeat(held, 3, axis=2).astype(np.float32)
        mi.Bitmap(diffuse, mi.Bitmap.PixelFormat.RGB).write(partial)
        os.replace(partial, mask)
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
