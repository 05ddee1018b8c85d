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

/// Every module, by name, for the layout test.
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
