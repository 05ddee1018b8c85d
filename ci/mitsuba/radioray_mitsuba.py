"""What the radioray Mitsuba scripts share: choosing the variant, the lobe-sum BSDF the
exporter's mixed materials use, loading an exported scene, and the reference cache key.

Used by render_reference.py and cast_rays.py (same folder); not a script itself.

Variant: ``llvm_ad_rgb`` (Dr.Jit's LLVM backend, vectorised over the machine's cores)
when libLLVM can be loaded, else ``scalar_rgb``. Dr.Jit finds libLLVM through
``DRJIT_LIBLLVM_PATH``; where that is unset, the Debian library paths below are tried
(``libllvm19`` from ``ci/mitsuba_setup.sh``). ``RADIORAY_MITSUBA_VARIANT`` forces one.
"""

import hashlib
import json
import os
import re
import sys
import xml.etree.ElementTree as ET

# Where Debian (and Ubuntu) put libLLVM; the first that exists is given to Dr.Jit.
LLVM_CANDIDATES = [
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
    "/usr/lib/aarch64-linux-gnu/libLLVM-19.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM-18.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM-17.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM-16.so",
]

# Bumped whenever what goes into a reference changes without the inputs of the key
# changing (the lobe-sum BSDF below, how render_reference.py splits and averages passes).
KEY_VERSION = 1
# The particle-tracer reference's mask rule (cache_key, render_reference.py --light).
LIGHT_MASK_VERSION = 2


def log(message):
    print(f"{os.path.basename(sys.argv[0])}: {message}", file=sys.stderr)


def choose_variant(mi):
    """Sets and returns the variant: llvm_ad_rgb if Dr.Jit's LLVM backend works, else
    scalar_rgb (with a message saying why)."""
    forced = os.environ.get("RADIORAY_MITSUBA_VARIANT")
    if forced:
        mi.set_variant(forced)
        return forced
    if "llvm_ad_rgb" in mi.variants():
        try:
            mi.set_variant("llvm_ad_rgb")
            import drjit as dr

            # A JIT kernel that must really run: set_variant alone succeeds without LLVM.
            x = dr.llvm.Float(1.0, 2.0) + 1.0
            dr.eval(x)
            if float(x[1]) == 3.0:
                return "llvm_ad_rgb"
        except Exception as e:  # no libLLVM: Dr.Jit raises at the first kernel
            log(f"llvm_ad_rgb is unavailable ({str(e).splitlines()[0]}); using scalar_rgb")
    mi.set_variant("scalar_rgb")
    return "scalar_rgb"


def import_mitsuba():
    """Imports Mitsuba with libLLVM located; returns (mi, variant)."""
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for path in LLVM_CANDIDATES:
            if os.path.exists(path):
                os.environ["DRJIT_LIBLLVM_PATH"] = path
                break
    try:
        import mitsuba as mi
    except ImportError as e:
        sys.exit(f"{os.path.basename(sys.argv[0])}: cannot import mitsuba ({e}); run ci/mitsuba_setup.sh")
    variant = choose_variant(mi)
    register_lobe_sum(mi)
    return mi, variant


def register_lobe_sum(mi):
    """Registers ``radioray_lobes``: the sum f = f_0 + f_1 + ... of nested BSDFs
    ``lobe_0``, ``lobe_1``, ... (each with its own, true reflectance), lobe i sampled with
    probability ``p_i``.

    Why not ``blendbsdf``: in Mitsuba 3.9.1 its sample() combines the two lobes' densities
    even when one is a delta lobe (whose "pdf" is 1, not a density), which is biased
    wherever a diffuse lobe is blended with a mirror or a dielectric. Measured: a 50/50
    blend of diffuse 0.2 and mirror 0.8 has directional albedo 0.452 through sample(), not
    0.5. Here a delta sample is weighted by its lobe alone (no other lobe has a density at
    a delta direction) and a non-delta sample by the one-sample MIS estimate over all lobes
    (eval over the summed density), which is exact. The lobes themselves are Mitsuba's own
    (twosided diffuse, twosided conductor, dielectric)."""
    import drjit as dr

    # The largest float32 below 1: a rescaled lobe sample stays in [0, 1).
    ONE_MINUS_EPSILON = 1.0 - 2.0**-24

    class LobeSum(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.lobes, self.p = [], []
            while props.has_property(f"lobe_{len(self.lobes)}"):
                i = len(self.lobes)
                self.lobes.append(props[f"lobe_{i}"])
                self.p.append(float(props.get(f"p_{i}", 1.0)))
            if len(self.lobes) < 2:
                raise ValueError("radioray_lobes: needs at least two nested BSDFs lobe_0, lobe_1, ...")
            total = sum(self.p)
            self.p = [p / total for p in self.p]
            flags, components = mi.BSDFFlags.Empty, []
            for lobe in self.lobes:
                flags = flags | lobe.flags()
                components += [lobe.flags(j) for j in range(lobe.component_count())]
            self.m_flags = flags
            self.m_components = components

        def sample(self, ctx, si, sample1, sample2, active=True):
            bs = dr.zeros(mi.BSDFSample3f)
            weight = mi.Spectrum(0.0)
            low = 0.0
            for i, (lobe, p) in enumerate(zip(self.lobes, self.p)):
                last = i == len(self.lobes) - 1
                chosen = active & (sample1 >= low) & (True if last else sample1 < low + p)
                u = dr.minimum((sample1 - low) / p, ONE_MINUS_EPSILON)
                bs_i, w_i = lobe.sample(ctx, si, u, sample2, chosen)
                delta = mi.has_flag(bs_i.sampled_type, mi.BSDFFlags.Delta)
                # (dr.select rather than ~: in scalar variants the masks are Python bools.)
                value, pdf = self.eval_pdf(ctx, si, bs_i.wo, dr.select(delta, False, chosen))
                w_mis = dr.select(pdf > 0.0, value / dr.select(pdf > 0.0, pdf, 1.0), 0.0)
                bs_i.pdf = dr.select(delta, bs_i.pdf * p, pdf)
                w_i = dr.select(delta, w_i / p, w_mis)
                bs = dr.select(chosen, bs_i, bs)
                weight = dr.select(chosen, w_i, weight)
                low += p
            return bs, weight

        def eval(self, ctx, si, wo, active=True):
            return sum((lobe.eval(ctx, si, wo, active) for lobe in self.lobes[1:]), self.lobes[0].eval(ctx, si, wo, active))

        def pdf(self, ctx, si, wo, active=True):
            total = mi.Float(0.0)
            for lobe, p in zip(self.lobes, self.p):
                total += p * lobe.pdf(ctx, si, wo, active)
            return total

        def eval_pdf(self, ctx, si, wo, active=True):
            value, density = mi.Spectrum(0.0), mi.Float(0.0)
            for lobe, p in zip(self.lobes, self.p):
                v, d = lobe.eval_pdf(ctx, si, wo, active)
                value += v
                density += p * d
            return value, density

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"radioray_lobes[p = {self.p}, lobes = {[str(l) for l in self.lobes]}]"

    mi.register_bsdf("radioray_lobes", lambda props: LobeSum(props))


def load_scene(mi, scene_dir):
    """The exported scene (SCENE_DIR/scene.xml); its mesh and texture files are found
    relative to it."""
    path = os.path.join(scene_dir, "scene.xml")
    if not os.path.isfile(path):
        sys.exit(f"{os.path.basename(sys.argv[0])}: {path}: no such file (export it with `radioray export-mitsuba SCENE -o {scene_dir}`)")
    return mi.load_file(path)


def referenced_files(scene_dir):
    """The files scene.xml names (``<string name="filename">``), in document order."""
    root = ET.parse(os.path.join(scene_dir, "scene.xml")).getroot()
    return [e.get("value") for e in root.iter("string") if e.get("name") == "filename"]


def cache_key(scene_dir, width, height, spp, seed, version, variant, reference="path"):
    """The reference's cache key: SHA-256 (first 16 hex digits) over scene.xml's bytes
    but its comments,
    the bytes of every file it references (with their names), the image size, spp, seed,
    Mitsuba's version, the variant, the kind of reference (`path`, or `light` for the
    particle-tracer composite) and KEY_VERSION. This is the only place the key is
    computed; radioray's bench asks render_reference.py for it (--lookup)."""
    h = hashlib.sha256()

    def put(tag, data):
        h.update(tag.encode() + b"\0" + len(data).to_bytes(8, "little") + data)

    put("key_version", str(KEY_VERSION).encode())
    with open(os.path.join(scene_dir, "scene.xml"), "rb") as f:
        # Without its comments: they name the source scene's path, which differs between
        # checkouts (a shipped reference must keep its key in any clone) and renders nothing.
        put("scene.xml", re.sub(rb"<!--.*?-->", b"", f.read(), flags=re.S))
    for name in referenced_files(scene_dir):
        with open(os.path.join(scene_dir, name), "rb") as f:
            put(f"file {name}", f.read())
    settings = {"width": width, "height": height, "spp": spp, "seed": seed, "version": version, "variant": variant}
    if reference != "path":
        # Only another kind of reference adds to the key: the path references keep theirs.
        settings["reference"] = reference
    if reference == "light":
        # The mask's rule: 2 leaves out surfaces with a mirror or glass lobe beside their
        # diffuse one (render_reference.py), which 1 counted as held.
        settings["mask"] = LIGHT_MASK_VERSION
    put("settings", json.dumps(settings, sort_keys=True).encode())
    return h.hexdigest()[:16]


def scene_integrator(scene_dir):
    """The exported integrator's integer properties (max_depth, rr_depth), as a dict."""
    root = ET.parse(os.path.join(scene_dir, "scene.xml")).getroot()
    integrator = root.find("integrator")
    props = {}
    if integrator is not None:
        for e in integrator.findall("integer"):
            props[e.get("name")] = int(e.get("value"))
    return props


def diffuse_first_fraction(mi, scene, width, height, n=8, without_delta=False):
    """Per pixel (rows from the top), the fraction of n x n stratified camera rays whose
    first hit is a surface with a non-delta lobe: where Mitsuba's particle tracer can
    connect the path to the camera. With `without_delta`, only those whose first hit has
    no delta lobe besides (a diffuse surface that is also part mirror is left out: the
    particle tracer cannot connect its mirror lobe to the camera, nor does the path
    tracer count there)."""
    import drjit as dr
    import numpy as np
    sensor = scene.sensors()[0]
    count = width * height * n * n
    idx = dr.arange(mi.UInt32, count)
    pixel, sub = idx // (n * n), idx % (n * n)
    px, py = pixel % width, pixel // width
    sx, sy = sub % n, sub // n
    pos = mi.Point2f((mi.Float(px) + (mi.Float(sx) + 0.5) / n) / width,
                     (mi.Float(py) + (mi.Float(sy) + 0.5) / n) / height)
    ray, _ = sensor.sample_ray(0.0, 0.0, pos, mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    bsdf = si.bsdf(ray)
    smooth = mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
    hit = si.is_valid() & smooth
    if without_delta:
        hit &= ~mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)
    values = np.array(mi.Float(dr.select(hit, 1.0, 0.0)), dtype=np.float64)
    return values.reshape(height, width, n * n).mean(axis=2)
