//! The constants host and shaders share, written once: build.rs includes this file and
//! writes them as `#define`s into `radioray_constants.glsl` (in OUT_DIR), which
//! `shaders/common/layout.glsl` includes. Plain `const`s only: build.rs compiles this file
//! on its own, without the crate.

/// Primitive kinds of `GpuPrimitive::kind` (`PRIM_*` in the shaders).
pub mod kind {
    /// p0 = vertex a, p1 = b − a, p2 = c − a.
    pub const TRIANGLE: u32 = 0;
    /// p0 = origin, p1 = edge u, p2 = edge v (a quad or a box face).
    pub const PARALLELOGRAM: u32 = 1;
    /// p0.xyz = centre, p0.w = radius.
    pub const SPHERE: u32 = 2;
    /// Open cylinder side: p0.xyz = base centre, p0.w = radius, p1.xyz = top − base.
    pub const CYLINDER: u32 = 3;
    /// Disc (a cylinder cap): p0.xyz = centre, p0.w = radius, p1.xyz = unit front normal.
    pub const DISC: u32 = 4;
    /// Sphere cut by a plane: p0 = sphere, p1.xyz = unit clip normal n, p1.w = offset h;
    /// the part with (x − centre) · n ≤ h is kept.
    pub const CLIPPED_SPHERE: u32 = 5;
}

/// Binding numbers of descriptor set 0 (`BINDING_*` in the shaders).
pub mod binding {
    pub const FRAME: u32 = 0;
    pub const NODES: u32 = 1;
    pub const PRIMITIVES: u32 = 2;
    pub const MATERIALS: u32 = 3;
    pub const SOURCES: u32 = 4;
    pub const POINT_LIGHTS: u32 = 5;
    pub const INDIRECT: u32 = 6;
    pub const OUTPUT: u32 = 7;
    pub const PROBE: u32 = 8;
    pub const SAMPLES: u32 = 9;
    pub const SAMPLE_RADIOSITY: u32 = 10;
    pub const SAMPLE_GATHERED: u32 = 11;
    pub const FACES: u32 = 13;
    pub const PARTIALS: u32 = 14;
    pub const PHOTON_BINS: u32 = 15;
    pub const TEXELS: u32 = 16;
    pub const TEXTURES: u32 = 17;
    pub const UVS: u32 = 18;
    /// `--accel rayquery` kernels only (rayquery.glsl): the scene's TLAS, and the primitive
    /// index of every BLAS entry, per instance from its custom index on.
    pub const TLAS: u32 = 19;
    pub const ACCEL_PRIMS: u32 = 20;
    /// The indirect term on patches (`--indirect patch`, src/radiosity/patches.rs): each
    /// face's patch grid (the photons bin by it) and the per-patch result pass 2 reads.
    pub const FACE_PATCHES: u32 = 21;
    pub const PATCH_INDIRECT: u32 = 22;
    /// Mesh clusters (src/resident/clusters.rs): each cluster triangle's three nodes, and
    /// the term per node and side that pass 2 blends across the triangle.
    pub const TRIANGLE_NODES: u32 = 23;
    pub const NODE_INDIRECT: u32 = 24;
    /// The caustic map (src/radiosity/caustics.rs): pass 1 writes one record per photon
    /// that lands on a diffuse surface straight from a mirror or glass; pass 2 reads the
    /// map built from them (a hash grid of cells, and the photons in cell order).
    pub const CAUSTIC_RECORDS: u32 = 25;
    pub const CAUSTIC_CELLS: u32 = 26;
    pub const CAUSTIC_PHOTONS: u32 = 27;
    /// Pass 2 per pixel: the camera paths' weight its max_depth cut (shaders/pass2_whitted.comp).
    pub const DEPTH_CUT: u32 = 28;
    /// `--indirect adaptive` (shaders/common/adaptive.glsl): per patch and side, the
    /// model's irradiance, the probability of correcting it, and the source radiosity the
    /// form factors already count there (src/radiosity/model.rs).
    pub const PATCH_MODEL: u32 = 29;
    /// The device addresses of the arrays that grow with the scene (shaders/common/
    /// scene_buffers.glsl under SCENE_ADDRESSES): where the device has bufferDeviceAddress,
    /// NODES, PRIMITIVES, UVS, TEXELS, TRIANGLE_NODES and NODE_INDIRECT are read through
    /// these instead of being bound, so no binding's range limits a scene.
    pub const SCENE_ADDRESSES: u32 = 30;
}

/// Modes of the probe kernel (shaders/probe.comp; `PROBE_*` in the shaders). Random
/// numbers u of the sampling modes come from the shaders' own generator (`random_float`),
/// seeded by hash(hash(params.seed), query index): independent draws, as a χ² test wants.
pub mod probe_mode {
    /// a = (origin, tmax), b = (direction, –) → (t or −1, primitive index as float, face, –).
    pub const CLOSEST_HIT: u32 = 0;
    /// a = (origin, –), b = (end point, –) → (1 if blocked, 0 if not, –, –).
    pub const ANY_HIT: u32 = 1;
    /// a = (x, –), b = (n_x, –) → (F̂(x → source), visible fraction, –, –), params.source.
    pub const FORM_FACTOR: u32 = 2;
    /// a = (x, –), b = (n_x, –) → irradiance from all point lights (rgb), shadows included.
    pub const POINT_LIGHTS: u32 = 3;
    /// a = (cos θ_i, η = n_i / n_t, –, –) → (Fresnel reflectance, TIR ? 1 : 0, cos θ_t, –).
    pub const FRESNEL: u32 = 4;
    /// a = (x, 2·face + side), b = (n_x, material index) → the diffuse radiosity
    /// ρ·(Σ B_s F̂(x → s) + point lights + the face side's indirect irradiance) (rgb) of a
    /// solved scene.
    pub const RADIOSITY: u32 = 5;
    /// a = (s, m, n, –), b = (pattern index, –) → sample s of the m × n correlated
    /// multi-jittered pattern hash(hash(params.seed), pattern index) (`cmj_sample`), (x, y, –, –).
    pub const SAMPLE_CMJ: u32 = 6;
    /// a = (unit n, –) → cosine-weighted direction about n (`sample_cosine_hemisphere`).
    pub const SAMPLE_COSINE: u32 = 7;
    /// → uniform direction on the unit sphere (`sample_sphere`, the point lights' photons).
    pub const SAMPLE_SPHERE: u32 = 8;
    /// a = (which, –) → a uniform point of source params.source: which = 0 by
    /// `sample_source` (form factors, photon emission), 1 by `sample_source_at` (the path tracer).
    pub const SAMPLE_SOURCE: u32 = 9;
    /// a = (unit d, η = n_i / n_t), b = (unit n facing d's side, –) → `dielectric_scatter`:
    /// (the scattered direction, 1 if it reflected, else 0).
    pub const DIELECTRIC: u32 = 10;
}

/// Binding numbers of the viewer's present kernel (shaders/view_present.comp), a set of its
/// own: the frame just traced, the running sum, the swapchain's bytes.
pub mod present_binding {
    pub const FRAME: u32 = 0;
    pub const SUM: u32 = 1;
    pub const DISPLAY: u32 = 2;
}

/// Specialization constant ids (`SPEC_*` in the shaders): the features of
/// shaders/common/features.glsl (src/resident/features.rs sets them from the scene), and the
/// traversal benchmark's kind (shaders/bench_rays.comp).
pub mod spec_id {
    pub const AREA_LIGHTS: u32 = 0;
    pub const POINT_LIGHTS: u32 = 1;
    pub const REFRACTION: u32 = 2;
    pub const MIRRORS: u32 = 3;
    pub const FORM_FACTOR: u32 = 4;
    pub const INDIRECT_MODE: u32 = 5;
    pub const ADAPTIVE_SHADOW_RAYS: u32 = 6;
    pub const PRIMITIVE_KINDS: u32 = 7;
    pub const TEXTURES: u32 = 8;
    pub const BENCH_KIND: u32 = 20;
}

/// Vertices of one source polygon (the GPU record holds this many).
pub const MAX_SOURCE_VERTICES: u32 = 8;

/// GpuPatchIndirect.links (radiosity::patches::patch_links): bits 0-8, the 3 × 3 cells
/// around a patch in sight of it; a flag where the patch has no centroid to aim at.
pub mod patch_link {
    pub const ALL: u32 = 0x1ff;
    pub const NO_CENTROID: u32 = 0x200;
}

/// Every constant by its shader name, as build.rs writes them.
pub const GLSL: &[(&str, u32)] = &[
    ("PRIM_TRIANGLE", kind::TRIANGLE),
    ("PRIM_PARALLELOGRAM", kind::PARALLELOGRAM),
    ("PRIM_SPHERE", kind::SPHERE),
    ("PRIM_CYLINDER", kind::CYLINDER),
    ("PRIM_DISC", kind::DISC),
    ("PRIM_CLIPPED_SPHERE", kind::CLIPPED_SPHERE),
    ("BINDING_FRAME", binding::FRAME),
    ("BINDING_NODES", binding::NODES),
    ("BINDING_PRIMITIVES", binding::PRIMITIVES),
    ("BINDING_MATERIALS", binding::MATERIALS),
    ("BINDING_SOURCES", binding::SOURCES),
    ("BINDING_POINT_LIGHTS", binding::POINT_LIGHTS),
    ("BINDING_INDIRECT", binding::INDIRECT),
    ("BINDING_OUTPUT", binding::OUTPUT),
    ("BINDING_PROBE", binding::PROBE),
    ("BINDING_SAMPLES", binding::SAMPLES),
    ("BINDING_SAMPLE_RADIOSITY", binding::SAMPLE_RADIOSITY),
    ("BINDING_SAMPLE_GATHERED", binding::SAMPLE_GATHERED),
    ("BINDING_FACES", binding::FACES),
    ("BINDING_PARTIALS", binding::PARTIALS),
    ("BINDING_PHOTON_BINS", binding::PHOTON_BINS),
    ("BINDING_TEXELS", binding::TEXELS),
    ("BINDING_TEXTURES", binding::TEXTURES),
    ("BINDING_UVS", binding::UVS),
    ("BINDING_TLAS", binding::TLAS),
    ("BINDING_ACCEL_PRIMS", binding::ACCEL_PRIMS),
    ("BINDING_FACE_PATCHES", binding::FACE_PATCHES),
    ("BINDING_PATCH_INDIRECT", binding::PATCH_INDIRECT),
    ("BINDING_TRIANGLE_NODES", binding::TRIANGLE_NODES),
    ("BINDING_NODE_INDIRECT", binding::NODE_INDIRECT),
    ("BINDING_CAUSTIC_RECORDS", binding::CAUSTIC_RECORDS),
    ("BINDING_CAUSTIC_CELLS", binding::CAUSTIC_CELLS),
    ("BINDING_CAUSTIC_PHOTONS", binding::CAUSTIC_PHOTONS),
    ("BINDING_DEPTH_CUT", binding::DEPTH_CUT),
    ("BINDING_PATCH_MODEL", binding::PATCH_MODEL),
    ("BINDING_SCENE_ADDRESSES", binding::SCENE_ADDRESSES),
    ("MAX_SOURCE_VERTICES", MAX_SOURCE_VERTICES),
    ("PATCH_ALL_LINKS", patch_link::ALL),
    ("PATCH_NO_CENTROID", patch_link::NO_CENTROID),
    ("SPEC_AREA_LIGHTS", spec_id::AREA_LIGHTS),
    ("SPEC_POINT_LIGHTS", spec_id::POINT_LIGHTS),
    ("SPEC_REFRACTION", spec_id::REFRACTION),
    ("SPEC_MIRRORS", spec_id::MIRRORS),
    ("SPEC_FORM_FACTOR", spec_id::FORM_FACTOR),
    ("SPEC_INDIRECT_MODE", spec_id::INDIRECT_MODE),
    ("SPEC_ADAPTIVE_SHADOW_RAYS", spec_id::ADAPTIVE_SHADOW_RAYS),
    ("SPEC_PRIMITIVE_KINDS", spec_id::PRIMITIVE_KINDS),
    ("SPEC_TEXTURES", spec_id::TEXTURES),
    ("SPEC_BENCH_KIND", spec_id::BENCH_KIND),
    ("PRESENT_BINDING_FRAME", present_binding::FRAME),
    ("PRESENT_BINDING_SUM", present_binding::SUM),
    ("PRESENT_BINDING_DISPLAY", present_binding::DISPLAY),
    ("PROBE_CLOSEST_HIT", probe_mode::CLOSEST_HIT),
    ("PROBE_ANY_HIT", probe_mode::ANY_HIT),
    ("PROBE_FORM_FACTOR", probe_mode::FORM_FACTOR),
    ("PROBE_POINT_LIGHTS", probe_mode::POINT_LIGHTS),
    ("PROBE_FRESNEL", probe_mode::FRESNEL),
    ("PROBE_RADIOSITY", probe_mode::RADIOSITY),
    ("PROBE_SAMPLE_CMJ", probe_mode::SAMPLE_CMJ),
    ("PROBE_SAMPLE_COSINE", probe_mode::SAMPLE_COSINE),
    ("PROBE_SAMPLE_SPHERE", probe_mode::SAMPLE_SPHERE),
    ("PROBE_SAMPLE_SOURCE", probe_mode::SAMPLE_SOURCE),
    ("PROBE_DIELECTRIC", probe_mode::DIELECTRIC),
];

/// The GLSL header of [`GLSL`]: a `#define` each. Kinds and bindings are unsigned in the
/// shaders (`0u`), as are probe modes, except where GLSL needs a plain integer: binding
/// numbers and array sizes.
pub fn glsl_header() -> String {
    let mut out = String::from(
        "// Generated by build.rs from src/gpu/constants.rs: edit that file, not this one.\n\
         #ifndef RADIORAY_CONSTANTS_GLSL\n#define RADIORAY_CONSTANTS_GLSL\n",
    );
    for (name, value) in GLSL {
        let suffix = if name.starts_with("PRIM_") || name.starts_with("PROBE_") { "u" } else { "" };
        out.push_str(&format!("#define {name} {value}{suffix}\n"));
    }
    out.push_str("#endif\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_constant_once_in_the_header() {
        let header = glsl_header();
        for (name, value) in GLSL {
            assert_eq!(header.matches(&format!("#define {name} ")).count(), 1, "{name}");
            assert!(header.contains(&format!("#define {name} {value}")), "{name}");
        }
        let mut names: Vec<_> = GLSL.iter().map(|(n, _)| n).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), GLSL.len(), "a shader name twice");
        // Binding numbers are distinct: two buffers on one binding would alias.
        let mut bindings: Vec<u32> = GLSL.iter().filter(|(n, _)| n.starts_with("BINDING_")).map(|(_, v)| *v).collect();
        bindings.sort();
        let count = bindings.len();
        bindings.dedup();
        assert_eq!(bindings.len(), count, "two bindings share a number");
        let mut ids: Vec<u32> = GLSL.iter().filter(|(n, _)| n.starts_with("SPEC_")).map(|(_, v)| *v).collect();
        ids.sort();
        let count = ids.len();
        ids.dedup();
        assert_eq!(ids.len(), count, "two specialization constants share an id");
    }
}
