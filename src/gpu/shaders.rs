//! The SPIR-V modules build.rs compiled from shaders/*.comp.

use super::constants::binding;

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

/// The variant `suffix` of each kernel that traces rays: (kernel, variant name, module).
/// build.rs makes `NAME_da` and `NAME_rq` of every shader that includes bvh.glsl; one list
/// of those kernels here gives both tables.
macro_rules! traced_variants {
    ($suffix:literal) => {
        traced_variants!(
            $suffix: "pass1_vertex_radiosity", "pass1_photons", "pass2_whitted", "probe", "path_reference",
            "vertex_gather", "bench_rays"
        )
    };
    ($suffix:literal: $($name:literal),*) => {
        &[$(($name, concat!($name, $suffix), include_bytes!(concat!(env!("OUT_DIR"), "/", $name, $suffix, ".spv")))),*]
    };
}

/// The `--accel rayquery` variant of every kernel that traces rays (it reads the scene
/// through device addresses too).
pub const RAYQUERY: &[(&str, &str, &[u8])] = traced_variants!("_rq");

/// The device-address variant of every kernel that traces rays.
pub const ADDRESSES: &[(&str, &str, &[u8])] = traced_variants!("_da");

/// The bindings a device-address variant reads through `binding::SCENE_ADDRESSES` instead
/// (shaders/common/scene_buffers.glsl's SCENE_ARRAY).
pub const ADDRESSED_BINDINGS: [u32; 6] = [
    binding::NODES,
    binding::PRIMITIVES,
    binding::UVS,
    binding::TEXELS,
    binding::TRIANGLE_NODES,
    binding::NODE_INDIRECT,
];

/// A kernel's binding list as its device-address variant declares it: the addressed
/// bindings left out, SCENE_ADDRESSES in their place where there was any.
pub fn addressed_bindings(bindings: &[u32]) -> Vec<u32> {
    let mut out: Vec<u32> = bindings.iter().copied().filter(|b| !ADDRESSED_BINDINGS.contains(b)).collect();
    if out.len() < bindings.len() {
        out.push(binding::SCENE_ADDRESSES);
    }
    out
}

/// The binding list a variant of a kernel is created with, from the kernel's own list
/// (that of its bound build): the device-address variants read the addressed arrays through
/// SCENE_ADDRESSES, the ray-query variants also bind the TLAS and the primitive map.
pub fn variant_bindings(bindings: &[u32], variant: Variant) -> Vec<u32> {
    match variant {
        Variant::Bound => bindings.to_vec(),
        Variant::Addresses => addressed_bindings(bindings),
        Variant::RayQuery => {
            let mut out = addressed_bindings(bindings);
            out.extend([binding::TLAS, binding::ACCEL_PRIMS]);
            out
        }
    }
}

/// Which build of a kernel to create (see [`variant`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The module as named: the scene's arrays bound as storage buffers.
    Bound,
    /// `_da`: the scene's arrays read through device addresses.
    Addresses,
    /// `_rq`: ray queries, and device addresses.
    RayQuery,
}

/// The kernel to create for `name` under this traversal: its ray-query variant where it has
/// one and ray queries are in use, else its device-address variant where it has one and
/// `addresses`, else itself.
pub fn variant(
    name: &'static str,
    spirv: &'static [u8],
    accel: super::AccelKind,
    addresses: bool,
) -> (&'static str, &'static [u8], Variant) {
    let find = |table: &'static [(&'static str, &'static str, &'static [u8])]| {
        table.iter().find(|(base, _, _)| *base == name).map(|(_, n, m)| (*n, *m))
    };
    if accel == super::AccelKind::RayQuery {
        if let Some((n, m)) = find(RAYQUERY) {
            return (n, m, Variant::RayQuery);
        }
    }
    if addresses {
        if let Some((n, m)) = find(ADDRESSES) {
            return (n, m, Variant::Addresses);
        }
    }
    (name, spirv, Variant::Bound)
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
