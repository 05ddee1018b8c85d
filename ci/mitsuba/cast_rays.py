#!/usr/bin/env python3
"""Casts a file of rays through Mitsuba 3 in an exported scene and times it.

    cast_rays.py SCENE_DIR RAYS.bin OUT.json [--runs 5] [--maxt L]

SCENE_DIR is a folder written by `radioray export-mitsuba` (scene.xml and its files).

RAYS.bin is a flat array of little-endian float32, six per ray and nothing else (no
header): origin x, y, z, then direction x, y, z; the ray count is the file size / 24.
Directions need not be unit length; every closest-hit ray covers t in [0, inf), every
any-hit ray t in [0, L] with --maxt L (radioray's bench segments), else [0, inf) too.

Each query runs once as a warm-up (Dr.Jit compiles its kernel) and then --runs times, timed
from the call to the evaluated result (dr.eval + dr.sync_thread), the median reported:
- closest hit: `scene.ray_intersect` (the full surface interaction, as a renderer uses it),
  and `scene.ray_intersect_preliminary` (the traversal and hit distance only);
- any hit: `scene.ray_test`.

OUT.json: {"variant", "mitsuba_version", "rays", "runs", "closest_ms", "closest_runs_ms",
"closest_preliminary_ms", "any_ms", "any_runs_ms", "closest_hits", "any_hits",
"closest_mrays_per_s", "any_mrays_per_s", "any_maxt"}. closest_hits and any_hits count the
rays that hit something (equal without --maxt). The variant is llvm_ad_rgb where libLLVM loads, else
scalar_rgb, where every ray is a Python call (slow; the numbers then say little).
Exit status 1 for bad arguments or input, 2 when Mitsuba cannot be imported.
"""

import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import radioray_mitsuba as rm  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene_dir")
    parser.add_argument("rays")
    parser.add_argument("out")
    parser.add_argument("--runs", type=int, default=5, help="timed runs after the warm-up (median)")
    parser.add_argument("--maxt", type=float, default=None, help="any-hit rays end at t = MAXT (default: infinite)")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    import numpy as np

    size = os.path.getsize(args.rays) if os.path.isfile(args.rays) else -1
    if size < 0 or size % 24:
        sys.exit(f"cast_rays.py: {args.rays}: " + ("no such file" if size < 0 else
                 f"{size} bytes is not a whole number of 24-byte rays (6 little-endian float32 each)"))
    data = np.fromfile(args.rays, dtype="<f4").reshape(-1, 6)
    if not np.isfinite(data).all():
        sys.exit(f"cast_rays.py: {args.rays}: holds non-finite values")
    try:
        mi, variant = rm.import_mitsuba()
    except SystemExit as e:
        print(e, file=sys.stderr)
        sys.exit(2)
    import drjit as dr

    scene = rm.load_scene(mi, args.scene_dir)
    n = len(data)

    if variant.startswith("scalar"):
        rays = [mi.Ray3f(mi.Point3f(*map(float, r[:3])), mi.Vector3f(*map(float, r[3:]))) for r in data]

        def closest():
            return sum(bool(scene.ray_intersect(r).is_valid()) for r in rays)

        def preliminary():
            return sum(bool(scene.ray_intersect_preliminary(r).is_valid()) for r in rays)

        if args.maxt is not None:
            for r in rays:
                r.maxt = args.maxt

        def any_hit():
            return sum(bool(scene.ray_test(r)) for r in rays)
    else:
        o = mi.Point3f(*(mi.Float(np.ascontiguousarray(data[:, k])) for k in range(3)))
        d = mi.Vector3f(*(mi.Float(np.ascontiguousarray(data[:, k])) for k in range(3, 6)))
        ray = mi.Ray3f(o, d)
        # The any-hit rays: the same, ending at --maxt (the closest-hit ones stay infinite).
        segment = mi.Ray3f(o, d)
        if args.maxt is not None:
            segment.maxt = dr.full(mi.Float, args.maxt, n)
        dr.eval(ray, segment)
        dr.sync_thread()
        state = {}

        def closest():
            si = scene.ray_intersect(ray)
            dr.eval(si)
            dr.sync_thread()
            state["closest"] = si.is_valid()

        def preliminary():
            pi = scene.ray_intersect_preliminary(ray)
            dr.eval(pi)
            dr.sync_thread()

        def any_hit():
            hit = scene.ray_test(segment)
            dr.eval(hit)
            dr.sync_thread()
            state["any"] = hit

    def timed(query):
        query()  # warm-up: the kernel's compile
        times = []
        for _ in range(args.runs):
            started = time.perf_counter()
            result = query()
            times.append((time.perf_counter() - started) * 1e3)
        return times, result

    closest_runs, closest_hits = timed(closest)
    preliminary_runs, _ = timed(preliminary)
    any_runs, any_hits = timed(any_hit)
    if not variant.startswith("scalar"):
        closest_hits = int(dr.count(state["closest"])[0])
        any_hits = int(dr.count(state["any"])[0])
    closest_ms, any_ms = statistics.median(closest_runs), statistics.median(any_runs)
    result = {
        "variant": variant,
        "mitsuba_version": mi.__version__,
        "rays": n,
        "runs": args.runs,
        "closest_ms": closest_ms,
        "closest_runs_ms": closest_runs,
        "closest_preliminary_ms": statistics.median(preliminary_runs),
        "any_ms": any_ms,
        "any_runs_ms": any_runs,
        "closest_hits": closest_hits,
        "any_hits": any_hits,
        "closest_mrays_per_s": n / closest_ms / 1e3 if closest_ms > 0 else None,
        "any_mrays_per_s": n / any_ms / 1e3 if any_ms > 0 else None,
        "any_maxt": args.maxt,
    }
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    rm.log(f"{n} rays, {variant}: closest {closest_ms:.1f} ms ({closest_hits} hits), any {any_ms:.1f} ms ({any_hits} hits)")


if __name__ == "__main__":
    main()
