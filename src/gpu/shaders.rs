//! The SPIR-V modules build.rs compiled from shaders/*.comp.

macro_rules! spirv {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv"))
    };
}

pub const PASS2_WHITTED: &[u8] = spirv!("pass2_whitted");
pub const PROBE: &[u8] = spirv!("probe");
pub const PATH_REFERENCE: &[u8] = spirv!("path_reference");
pub const VERTEX_GATHER: &[u8] = spirv!("vertex_gather");
pub const PASS1_VERTEX_RADIOSITY: &[u8] = spirv!("pass1_vertex_radiosity");
pub const REDUCE_ENERGY: &[u8] = spirv!("reduce_energy");
pub const PASS1_PHOTONS: &[u8] = spirv!("pass1_photons");
pub const BENCH_RAYS: &[u8] = spirv!("bench_rays");
pub const VIEW_PRESENT: &[u8] = spirv!("view_present");

pub const PASS2_WHITTED_RQ: &[u8] = spirv!("pass2_whitted_rq");
pub const PROBE_RQ: &[u8] = spirv!("probe_rq");
pub const PATH_REFERENCE_RQ: &[u8] = spirv!("path_reference_rq");
pub const VERTEX_GATHER_RQ: &[u8] = spirv!("vertex_gather_rq");
pub const PASS1_VERTEX_RADIOSITY_RQ: &[u8] = spirv!("pass1_vertex_radiosity_rq");
pub const PASS1_PHOTONS_RQ: &[u8] = spirv!("pass1_photons_rq");
pub const BENCH_RAYS_RQ: &[u8] = spirv!("bench_rays_rq");

/// The `--accel rayquery` variant of every kernel that traces rays: (kernel, variant name,
/// module). build.rs makes one for each shader that includes bvh.glsl.
pub const RAYQUERY: &[(&str, &str, &[u8])] = &[
    ("pass1_vertex_radiosity", "pass1_vertex_radiosity_rq", PASS1_VERTEX_RADIOSITY_RQ),
    ("pass1_photons", "pass1_photons_rq", PASS1_PHOTONS_RQ),
    ("pass2_whitted", "pass2_whitted_rq", PASS2_WHITTED_RQ),
    ("probe", "probe_rq", PROBE_RQ),
    ("path_reference", "path_reference_rq", PATH_REFERENCE_RQ),
    ("vertex_gather", "vertex_gather_rq", VERTEX_GATHER_RQ),
    ("bench_rays", "bench_rays_rq", BENCH_RAYS_RQ),
];

/// The kernel to create for `name` under this traversal: its ray-query variant where it has
/// one and ray queries are in use, else itself. The bool says whether it is a variant.
pub fn variant(
    name: &'static str,
    spirv: &'static [u8],
    accel: super::AccelKind,
) -> (&'static str, &'static [u8], bool) {
    match RAYQUERY.iter().find(|(base, _, _)| *base == name) {
        Some((_, rq_name, rq)) if accel == super::AccelKind::RayQuery => (rq_name, rq, true),
        _ => (name, spirv, false),
    }
}

/// Every module, by name, for the layout test (naga reads these; it has no ray-query
/// instructions, so RAYQUERY's modules are checked by the validation layers instead).
pub const ALL: &[(&str, &[u8])] = &[
    ("pass1_vertex_radiosity", PASS1_VERTEX_RADIOSITY),
    ("pass1_photons", PASS1_PHOTONS),
    ("reduce_energy", REDUCE_ENERGY),
    ("pass2_whitted", PASS2_WHITTED),
    ("probe", PROBE),
    ("path_reference", PATH_REFERENCE),
    ("vertex_gather", VERTEX_GATHER),
    ("bench_rays", BENCH_RAYS),
    ("view_present", VIEW_PRESENT),
];
