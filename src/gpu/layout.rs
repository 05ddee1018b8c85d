//! The host side of every struct the shaders read or write: one `#[repr(C)]` definition
//! each, mirrored by `shaders/common/layout.glsl`. `tests/layout.rs` reflects the compiled
//! SPIR-V with naga and checks the size and every member offset against these, so the two
//! sides cannot drift apart. std430 rules: a vec3 is 16-byte aligned, so vectors are vec4.

use bytemuck::{Pod, Zeroable};

/// Primitive kinds of `GpuPrimitive::kind` (src/gpu/constants.rs, generated into the shaders).
pub use super::constants::kind;

/// One flattened BVH node, 64 bytes, holding both children's boxes (Aila & Laine 2009):
/// one record read per traversal step tests both children. `xy0` / `xy1` are child 0's /
/// child 1's (min.x, max.x, min.y, max.y), `z01` = (min.z₀, max.z₀, min.z₁, max.z₁).
/// `children[c]` is a child reference: an interior node's index, or with [`bvh_ref::LEAF`]
/// set a leaf of primitives `first .. first + count` (see `bvh_ref`); node 0 is the root.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBvhNode {
    pub xy0: [f32; 4],
    pub xy1: [f32; 4],
    pub z01: [f32; 4],
    pub children: [u32; 2],
    pub _pad: [u32; 2],
}

/// Child references of [`GpuBvhNode::children`] (same values in layout.glsl).
pub mod bvh_ref {
    /// Set for a leaf; clear for an interior node (the rest is the node's index).
    pub const LEAF: u32 = 0x8000_0000;
    /// A leaf's first primitive: bits 0..26.
    pub const FIRST_MASK: u32 = 0x03ff_ffff;
    /// A leaf's primitive count minus one: bits 26..31 (1 to 32 primitives).
    pub const COUNT_SHIFT: u32 = 26;
    pub const COUNT_MASK: u32 = 0x1f;
    /// The child of nothing (an empty scene, or the spare slot of a root that is a leaf):
    /// its box is at +∞, which no ray enters.
    pub const EMPTY: u32 = 0xffff_ffff;

    /// The reference of a leaf of `count` (1 to 32) primitives from `first` (< 2²⁶).
    pub fn leaf(first: u32, count: u32) -> u32 {
        debug_assert!((1..=32).contains(&count) && first <= FIRST_MASK);
        LEAF | ((count - 1) << COUNT_SHIFT) | first
    }

    pub fn is_leaf(r: u32) -> bool {
        r & LEAF != 0
    }

    /// (first, count) of a leaf reference.
    pub fn leaf_range(r: u32) -> (u32, u32) {
        (r & FIRST_MASK, ((r >> COUNT_SHIFT) & COUNT_MASK) + 1)
    }
}

/// `GpuPrimitive::p2[3]` of a primitive whose material emits: the closest-hit tie rule
/// (an emitter wins a coplanar tie) reads it without touching the materials.
pub const EMITTER_FLAG: f32 = 1.0;

/// One intersectable primitive, 64 bytes; see `kind` for the meaning of p0..p2. p2.w is
/// [`EMITTER_FLAG`] for an emitter's primitive, else 0 (no kind uses p2.w otherwise).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPrimitive {
    pub p0: [f32; 4],
    pub p1: [f32; 4],
    pub p2: [f32; 4],
    pub kind: u32,
    pub material: u32,
    /// Index of the face this primitive belongs to (per-face buffers: indirect component).
    pub face: u32,
    /// Index of the scene object, for diagnostics.
    pub object: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Diffuse reflectance ρ (rgb); w = base-colour texture index + 1 (0: none), which
    /// multiplies ρ at hits on triangles with texture coordinates.
    pub diffuse: [f32; 4],
    /// Emitted radiance L_e (rgb), front side only.
    pub emission: [f32; 4],
    /// Mirror weight (rgb).
    pub mirror: [f32; 4],
    /// Dielectric weight (rgb); w = index of refraction.
    pub transmission: [f32; 4],
    /// The mean diffuse reflectance (ρ times the texture's mean), what pass 1 and the
    /// energy reduction use: they work per sample point and per face, not per texel.
    pub albedo: [f32; 4],
}

/// A base-colour texture in the texel buffer: `width × height` RGBA8 sRGB texels
/// (packed in a u32 each, rows from the top) from `offset`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTexture {
    pub offset: u32,
    pub width: u32,
    pub height: u32,
    pub _pad: u32,
}

/// Texture coordinates of a triangle's vertices a, b, c; a triangle primitive refers to
/// its record through p0.w (the bits of record index + 1; 0 = none).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriangleUv {
    /// (u_a, v_a, u_b, v_b).
    pub ab: [f32; 4],
    /// (u_c, v_c, –, –).
    pub c: [f32; 4],
}

/// Where the arrays that grow with the scene start in device memory, for the kernels'
/// device-address variants (shaders/common/scene_buffers.glsl): each a VkDeviceAddress as
/// (low, high) 32-bit words, as GLSL's uvec2 buffer references read it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSceneAddresses {
    pub nodes: [u32; 2],
    pub primitives: [u32; 2],
    pub uvs: [u32; 2],
    pub texels: [u32; 2],
    pub triangle_nodes: [u32; 2],
    pub node_indirect: [u32; 2],
}

/// A source surface: a planar convex polygon that lights the scene through a
/// ray-traced form factor.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSource {
    /// Vertices, counter-clockwise seen from the front (w unused).
    pub vertices: [[f32; 4]; 8],
    /// Unit front normal; w = area.
    pub normal_area: [f32; 4],
    /// Radiosity B the source shoots (rgb): π·L_e for an emitter.
    pub radiosity: [f32; 4],
    pub vertex_count: u32,
    pub face: u32,
    pub object: u32,
    pub _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPointLight {
    /// xyz = position.
    pub position: [f32; 4],
    /// Radiant intensity I (rgb, W/sr).
    pub intensity: [f32; 4],
}

/// Per-frame constants of pass 2.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFrame {
    /// Camera position (w unused).
    pub eye: [f32; 4],
    /// Direction through the image centre (unit).
    pub forward: [f32; 4],
    /// Half the image width at unit distance along `forward`, as a vector.
    pub right: [f32; 4],
    /// Half the image height at unit distance along `forward`, as a vector (up on screen).
    pub up: [f32; 4],
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u32,
    pub shadow_rays: u32,
    /// Stratification grid of the shadow-ray sample points: m × n = shadow_rays.
    pub shadow_grid_m: u32,
    pub shadow_grid_n: u32,
    /// Stratification grid of the pixel samples: m × n = spp.
    pub pixel_grid_m: u32,
    pub pixel_grid_n: u32,
    pub source_count: u32,
    pub point_light_count: u32,
    /// Final-gathering rays per visible diffuse point (`gather` and `vertex` modes).
    pub gather_rays: u32,
    pub _pad: [u32; 3],
}

/// Push constants of a pass-2 tile dispatch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTile {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

/// Push constants of a path-tracer dispatch: a tile and a batch of samples.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPathParams {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
    pub first_sample: u32,
    pub sample_count: u32,
    pub _pad: [u32; 2],
}

/// Push constants of the viewer's accumulation and display (shaders/view_present.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuViewPresent {
    pub width: u32,
    pub height: u32,
    /// 1: the running sum starts again with this frame (the camera moved).
    pub restart: u32,
    /// 1: the swapchain image's bytes are B, G, R, A (else R, G, B, A).
    pub bgra: u32,
    /// The frame's rgb times this is radiance (1 for RadioRay, 1 / spp for path sums).
    pub frame_scale: f32,
    /// 2^exposure / frames summed: the sum times this is what the screen shows.
    pub display_scale: f32,
    pub _pad: [u32; 2],
}

/// One query of the probe kernel (tests and diagnostics call the shaders' own functions
/// through it): meaning of a and b depends on the probe mode.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuProbeQuery {
    pub a: [f32; 4],
    pub b: [f32; 4],
}

/// Push constants of the probe kernel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuProbeParams {
    pub mode: u32,
    pub count: u32,
    pub source: u32,
    pub seed: u32,
}

/// One ray of the traversal benchmark (shaders/bench_rays.comp, `radioray bench --part rays`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBenchRay {
    /// xyz = origin; w = tmax of a closest-hit query.
    pub origin: [f32; 4],
    /// xyz = unit direction; w = the any-hit segment's length (the segment ends at origin + w·direction).
    pub direction: [f32; 4],
}

/// Push constants of the traversal benchmark: rays `0 .. count`, `row` invocations per
/// workgroup row (the dispatch is two-dimensional: one dimension holds at most 65 535 groups).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuRayBenchParams {
    pub count: u32,
    pub row: u32,
    pub _pad: [u32; 2],
}

/// Probe modes: written once in constants.rs (`PROBE_*` in probe.comp).
pub use crate::gpu::constants::probe_mode;

/// A sample point of pass 1: a face vertex (moved slightly into its face) or, for a
/// sphere or cylinder, the surface point standing for a bounding-box corner. Its received
/// radiosity is kept per side (index 2·point + side, side 0 the front): a wall lit on one
/// side is dark on the other.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSamplePoint {
    /// xyz = position (w unused).
    pub position: [f32; 4],
    /// xyz = unit front normal (w unused).
    pub normal: [f32; 4],
    pub face: u32,
    pub material: u32,
    pub _pad: [u32; 2],
}

/// A face as pass 1 and the energy reduction see it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFace {
    /// rgb = diffuse reflectance ρ_i (texture mean included), w = area A_i.
    pub rho_area: [f32; 4],
    /// Front-side radiosity the face already shot as a source (subtracted from what its
    /// front received to give the unshot U_i); zero for faces that never shot.
    pub shot: [f32; 4],
    /// The face's sample points: `first_sample .. first_sample + sample_count`.
    pub first_sample: u32,
    pub sample_count: u32,
    /// The pass-1 step at which the face shot as a source, `NEVER_SHOT` if it did not: a
    /// photon of an earlier step that lands directly on its front does not go on
    /// diffusely, since the face shoots that light itself (the photons' kill rule).
    pub shoot_step: u32,
    /// The side it shot from (0 front, 1 back: `--sources auto` shoots from the side that
    /// received more).
    pub shoot_side: u32,
}

/// `GpuFace::shoot_step` of a face that never shoots.
pub const NEVER_SHOT: u32 = u32::MAX;

/// The indirect component of one face, per side (index 0 the front, 1 the back), as an
/// irradiance (W/m²): pass 2 multiplies it by the reflectance at the point it shades.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFaceIndirect {
    /// Every bounce after the direct light (`face`, `paper`).
    pub total: [[f32; 4]; 2],
    /// Every bounce but the first one off diffuse surfaces lit directly, which `gather`
    /// and `vertex` trace themselves.
    pub beyond_first: [[f32; 4]; 2],
}

/// A face's patch grid (src/radiosity/patches.rs): cell (i, j) of `cells_u × cells_v` holds
/// the points x with u = (x − origin) · axis_u and v = (x − origin) · axis_v in
/// [i / cells_u, (i + 1) / cells_u) × [j / cells_v, (j + 1) / cells_v), clamped to the grid;
/// a face of one cell has zero axes. Its patches are `first_patch ..` in row order (u fastest).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFacePatches {
    pub origin: [f32; 3],
    pub first_patch: u32,
    pub axis_u: [f32; 3],
    pub cells_u: u32,
    pub axis_v: [f32; 3],
    pub cells_v: u32,
}

/// One patch side as pass 2 reads it (index 2·patch + side): rgb = the indirect power
/// that lands on it (W, every bounce after the direct light, tail included), w = its area
/// (m²). Pass 2 divides the bilinear blend of the powers by that of the areas.
/// `centre`: the centroid of the face's part in the cell, lifted off the surface to this
/// side (radiosity::patches::patch_links); `links`: bit (dj + 1)·3 + (di + 1) set where
/// nothing stands between it and the cell (i + di, j + dj) on this side. Where a cell's
/// links are not all set, pass 2 blends only the cells whose centroid the point sees.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPatchIndirect {
    pub power_area: [f32; 4],
    pub centre: [f32; 3],
    pub links: u32,
}

/// Per patch and side, what `--indirect adaptive` reads (src/radiosity/model.rs):
/// `irradiance` rgb = the model's irradiance (the photons' direct and indirect arrivals over
/// the area, the caustic map apart; W/m²), w = the probability p of correcting it at a
/// gather hit; `shot` rgb = the radiosity B_s pass 2's form factors count from this side of
/// a source face (zero elsewhere), w unused.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPatchModel {
    pub irradiance: [f32; 4],
    pub shot: [f32; 4],
}

/// A photon that landed on a diffuse surface straight from a mirror or glass (pass 1
/// writes it at its slot; a slot no such photon reached stays zero): where it landed, w =
/// the bits of its normal on the side it landed (octahedral, `pack_unit_normal`); rgb = its
/// power (W), w = the bits of 2·patch + side of the patch it would have been binned in.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCausticRecord {
    pub position_normal: [f32; 4],
    pub power_patch: [f32; 4],
}

/// The caustic map's header, at the start of the cells buffer: the side of a grid cell
/// (m), the hash table's size − 1 (a power of two − 1), and the photons in the map (0:
/// none, pass 2 skips the lookup).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCausticGrid {
    pub cell: f32,
    pub mask: u32,
    pub photons: u32,
    pub _pad: u32,
}

/// One hash-table entry of the caustic map: the grid cell (integer coordinates) and its
/// photons `first .. first + count` in the photon array; count 0 marks an empty entry.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCausticCell {
    pub key: [i32; 4],
    pub first: u32,
    pub count: u32,
    pub _pad: [u32; 2],
}

/// A photon of the caustic map as pass 2 reads it: xyz where it landed, w its kernel
/// radius (m); rgb its power (W), w the bits of its packed normal.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCausticPhoton {
    pub position_radius: [f32; 4],
    pub power_normal: [f32; 4],
}

/// One partial (or the final) result of the energy reduction, per channel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuEnergySums {
    /// rgb = Σ ρ_i A_i, w = Σ A_i.
    pub rho_area: [f32; 4],
    /// rgb = Σ U_i A_i (U = unshot radiosity, both sides).
    pub value_area: [f32; 4],
    /// rgb = Σ ρ_i U_i A_i.
    pub rho_value_area: [f32; 4],
}

/// Push constants of the vertex-radiosity steps (shaders/pass1_vertex_radiosity.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPass1Params {
    /// Source surface that shoots, or (point_light | POINT_LIGHT_BIT).
    pub shooter: u32,
    pub sample_count: u32,
    pub step: u32,
    pub seed: u32,
}

pub mod pass1_mode {
    pub const POINT_LIGHT_BIT: u32 = 0x8000_0000;
}

/// Push constants of one photon dispatch (shaders/pass1_photons.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPhotonParams {
    /// rgb: photon power (W) to fixed-point units, 2^48 / Φ_total per channel (0 for a
    /// channel nothing emits in).
    pub fixed_scale: [f32; 4],
    /// Source record that shoots, or (point_light | POINT_LIGHT_BIT).
    pub shooter: u32,
    /// The shooter's pass-1 step (the kill rule compares faces' shoot steps with it).
    pub step: u32,
    pub seed: u32,
    pub photon_count: u32,
    /// `photon_flag` bits.
    pub flags: u32,
    /// The first photon of this dispatch: a shooter's photons are split into dispatches
    /// within the device's `maxComputeWorkGroupCount[0]`.
    pub first_photon: u32,
    /// The caustic-map slot of this shooter's photon 0 (photon k writes slot
    /// `caustic_first + k`), and how many slots the record buffer has (0: no map; a
    /// photon past the last slot keeps its caustic in the patches).
    pub caustic_first: u32,
    pub caustic_slots: u32,
}

/// The photons' bins (a u32 buffer): for every face and side `photon::CLASSES` classes of
/// arrival, then `photon::SPECIALS` totals; each per channel a 64-bit fixed-point sum as
/// (low, high) u32 words, added with integer atomics, so the sums are exact and do not
/// depend on the order the photons arrive in (bit-identical run to run).
pub mod photon {
    /// Arrivals straight from the shooter (pass 2 computes this light itself).
    pub const DIRECT: u32 = 0;
    /// Arrivals after one diffuse bounce off a surface lit straight from a shooter of a
    /// vertex-radiosity step (what `gather` and `vertex` trace themselves).
    pub const FIRST_BOUNCE: u32 = 1;
    /// Every other arrival after a bounce (specular chains, later diffuse flights).
    pub const LATER: u32 = 2;
    /// Arrivals of the last flight traced, `MAX_FLIGHTS` (also in LATER): the tail's basis.
    pub const LAST_FLIGHT: u32 = 3;
    pub const CLASSES: u32 = 4;
    /// Power the photons started with (the shooters' power, as the bins quantise it).
    pub const EMITTED: u32 = 0;
    /// Power that left the scene.
    pub const ESCAPED: u32 = 1;
    /// Power the surfaces absorbed: (1 − k_d − k_s − k_t) of every arrival.
    pub const ABSORBED: u32 = 2;
    /// Power a source surface shoots itself later (the kill rule).
    pub const PASSED: u32 = 3;
    /// Power still travelling after the last flight: what the tail stands for.
    pub const IN_FLIGHT: u32 = 4;
    /// Power of photons stopped by the segment cap (specular loops).
    pub const CAPPED: u32 = 5;
    /// All arrivals of flights `FLIGHTS` − 1 and `FLIGHTS`, the last ones every photon
    /// travels: their ratio is the tail's q (measured where the roulette adds no noise).
    pub const FLIGHT_BEFORE_LAST: u32 = 6;
    pub const FLIGHT_LAST: u32 = 7;
    /// Russian roulette after `FLIGHTS`: the power of the photons it ended, and what it
    /// added to the survivors (equal in expectation; both measured, so the balance is exact).
    pub const ROULETTE_LOST: u32 = 8;
    pub const ROULETTE_GAINED: u32 = 9;
    pub const SPECIALS: u32 = 10;
    /// Diffuse flights every photon travels (flight 1 is the light's own); after them a
    /// photon goes on by Russian roulette (survival by its reflectance, power kept) up to
    /// `MAX_FLIGHTS`, and what is still travelling then is the tail's. Measured on the
    /// Cornell box against an independent gatherer: a tail after 4 flights put face means
    /// 3-7 % off (the 5th+ bounces are not spread like the 4th); the roulette is unbiased.
    pub const FLIGHTS: u32 = 4;
    pub const MAX_FLIGHTS: u32 = 32;
    /// Segments a photon may travel (specular bounces do not start a new flight).
    pub const MAX_SEGMENTS: u32 = 48;
    /// 2^48: one photon's share of Φ_total is ~2^-16, so a deposit keeps ~2^32 levels and
    /// every sum stays below 2^52.
    pub const FIXED_ONE: f64 = 281_474_976_710_656.0;

    /// u32 words of the bins of `faces` faces.
    pub fn bin_words(faces: u32) -> u64 {
        (faces as u64 * 2 * CLASSES as u64 + SPECIALS as u64) * 6
    }

    /// First word of (face, side, class)'s three (low, high) pairs.
    pub fn bin_index(face: u32, side: u32, class: u32) -> usize {
        (((face as usize * 2 + side as usize) * CLASSES as usize) + class as usize) * 6
    }

    /// First word of a special total's three (low, high) pairs.
    pub fn special_index(faces: u32, special: u32) -> usize {
        (faces as usize * 2 * CLASSES as usize + special as usize) * 6
    }

    /// The per-patch bins, after the specials: every arrival after the direct light, and
    /// the last flight's (the tail's basis), per patch and side, as the face bins hold them.
    pub const PATCH_INDIRECT: u32 = 0;
    pub const PATCH_LAST_FLIGHT: u32 = 1;
    /// Σ v² · PATCH_SQUARE_SCALE over the PATCH_INDIRECT deposits v (fixed-point units):
    /// the second moment behind each patch's predicted error.
    pub const PATCH_SQUARES: u32 = 2;
    /// The direct light's arrivals per patch, and their second moment (the model of
    /// `--indirect adaptive`, src/radiosity/model.rs).
    pub const PATCH_DIRECT: u32 = 3;
    pub const PATCH_DIRECT_SQUARES: u32 = 4;
    /// Σ v² · PATCH_SQUARE_SCALE over the PATCH_LAST_FLIGHT deposits: the tail multiplies
    /// the last flight, and with it that flight's noise (patches::smooth_faces).
    pub const PATCH_LAST_SQUARES: u32 = 5;
    pub const PATCH_CLASSES: u32 = 6;
    /// 2^-48 (the shader's literal): a deposit of 2^32 units (one photon of 2^16) adds 2^16.
    pub const PATCH_SQUARE_SCALE: f64 = 1.0 / 281_474_976_710_656.0;

    /// u32 words of the bins of `faces` faces and `patches` patches.
    pub fn all_bin_words(faces: u32, patches: u32) -> u64 {
        bin_words(faces) + patches as u64 * 2 * PATCH_CLASSES as u64 * 6
    }

    /// Channel `c` of the 64-bit fixed-point sum whose three (low, high) pairs start at word
    /// `w` of the bins, in fixed-point units.
    #[inline]
    pub fn units(words: &[u32], w: usize, c: usize) -> f64 {
        (words[w + 2 * c] as u64 | (words[w + 2 * c + 1] as u64) << 32) as f64
    }

    /// First word of (patch, side, class)'s three (low, high) pairs.
    pub fn patch_bin_index(faces: u32, patch: u32, side: u32, class: u32) -> usize {
        bin_words(faces) as usize
            + (((patch as usize * 2 + side as usize) * PATCH_CLASSES as usize) + class as usize) * 6
    }
}

/// `GpuPhotonParams::flags`.
pub mod photon_flag {
    /// The shooter had a vertex-radiosity step (its first bounce is in the sample points'
    /// unshot radiosity, so it is FIRST_BOUNCE, not LATER).
    pub const VERTEX_STEP: u32 = 1;
    /// Test builds only (fault injection): photon 0 vanishes without a trace.
    pub const DROP_ONE: u32 = 2;
}

/// Push constants of the energy reduction (shaders/reduce_energy.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuReduceParams {
    /// INDIRECT (`paper`): rgb = R · Σ U_i A_i / Σ A_i, the ambient radiosity.
    /// PHOTON_INDIRECT: rgb = the tail factor q / (1 − q).
    pub ambient: [f32; 4],
    /// PHOTON_INDIRECT: rgb = W per fixed-point unit (Φ_total / 2^48).
    pub photon_unit: [f32; 4],
    pub mode: u32,
    /// Faces (FACES, INDIRECT, PHOTON_INDIRECT) or partials (PARTIALS) to reduce.
    pub count: u32,
    /// Where this level reads its partials in the partials buffer (PARTIALS mode).
    pub in_offset: u32,
    /// Where this level writes its partials.
    pub out_offset: u32,
}

/// Energy-reduction modes (same values in reduce_energy.comp).
pub mod reduce_mode {
    /// One partial sum per workgroup of faces (of ρA, A, UA, ρUA).
    pub const FACES: u32 = 0;
    /// One partial sum per workgroup of partials, until one is left.
    pub const PARTIALS: u32 = 1;
    /// The paper's indirect component: ambient on both sides of every face.
    pub const INDIRECT: u32 = 2;
    /// The photons' bins to every face's indirect irradiance per side, tail included.
    pub const PHOTON_INDIRECT: u32 = 3;
    /// Workgroup size: the fixed shape of the tree.
    pub const WORKGROUP: u32 = 256;
}
