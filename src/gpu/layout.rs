//! The host side of every struct the shaders read or write: one `#[repr(C)]` definition
//! each, mirrored by `shaders/common/layout.glsl`. `tests/layout.rs` reflects the compiled
//! SPIR-V with naga and checks the size and every member offset against these, so the two
//! sides cannot drift apart. std430 rules: a vec3 is 16-byte aligned, so vectors are vec4.

use bytemuck::{Pod, Zeroable};

/// Primitive kinds of `GpuPrimitive::kind` (same values in layout.glsl).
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
    /// rgb: `vertex` mode: the energy scale k of the interpolated unshot radiosity;
    /// `gather` mode: the ambient beyond the first bounce, (R − 1)·Σ U_i A_i / Σ A_i.
    pub indirect_scale: [f32; 4],
    /// Final-gathering rays per visible diffuse point (`gather` mode).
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

/// Probe modes (same values in probe.comp).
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
    /// a = (x, face index), b = (n_x, material index) → the diffuse radiosity
    /// ρ·Σ B_s F̂(x → s) + point lights + I_face (rgb) of a solved scene.
    pub const RADIOSITY: u32 = 5;
}

/// A sample point of pass 1: a face vertex (moved slightly into its face) or, for a
/// sphere or cylinder, the surface point standing for a bounding-box corner.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSamplePoint {
    /// xyz = position (w unused).
    pub position: [f32; 4],
    /// xyz = unit front normal (w unused); the point receives on both sides.
    pub normal: [f32; 4],
    pub face: u32,
    pub material: u32,
    pub _pad: [u32; 2],
}

/// A face as the energy reduction sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFace {
    /// rgb = diffuse reflectance ρ_i, w = area A_i.
    pub rho_area: [f32; 4],
    /// Radiosity the face already shot as a source (subtracted from its received radiosity
    /// to give the unshot U_i); zero for faces that never shot.
    pub shot: [f32; 4],
    /// The face's sample points: `first_sample .. first_sample + sample_count`.
    pub first_sample: u32,
    pub sample_count: u32,
    pub _pad: [u32; 2],
}

/// One partial (or the final) result of the energy reduction, per channel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuEnergySums {
    /// rgb = Σ ρ_i A_i, w = Σ A_i.
    pub rho_area: [f32; 4],
    /// rgb = Σ X_i A_i (X = unshot radiosity U, or a step's irradiance H).
    pub value_area: [f32; 4],
    /// rgb = Σ ρ_i X_i A_i.
    pub rho_value_area: [f32; 4],
}

/// Push constants of pass 1 (shaders/pass1_vertex_radiosity.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPass1Params {
    /// rgb = the scale of the accumulate mode (the step's energy normalisation).
    pub scale: [f32; 4],
    pub mode: u32,
    /// Source surface that shoots, or (point_light | POINT_LIGHT_BIT).
    pub shooter: u32,
    pub sample_count: u32,
    /// Rays from the shooter that measure the fraction of its power landing on a surface.
    pub escape_rays: u32,
    pub step: u32,
    pub seed: u32,
    pub _pad: [u32; 2],
}

/// Pass 1 modes (same values in pass1_vertex_radiosity.comp).
pub mod pass1_mode {
    /// Irradiance H(p) = B_s F(p → s) at every sample point into the step buffer, and the
    /// landing rays' results into the escape buffer.
    pub const SHOOT: u32 = 0;
    /// sample_radiosity[p] += scale · ρ(p) · H(p).
    pub const ACCUMULATE: u32 = 1;
    pub const POINT_LIGHT_BIT: u32 = 0x8000_0000;
}

/// Push constants of the energy reduction (shaders/reduce_energy.comp).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuReduceParams {
    /// rgb = R · Σ U_i A_i / Σ A_i, the ambient radiosity (INDIRECT mode).
    pub ambient: [f32; 4],
    pub mode: u32,
    /// Faces (FACES, INDIRECT) or partials (PARTIALS) to reduce.
    pub count: u32,
    /// FACES mode: 0 = reduce the unshot radiosity U, 1 = reduce the step irradiance H.
    pub field: u32,
    /// Where this level reads its partials in the partials buffer (PARTIALS mode).
    pub in_offset: u32,
    /// Where this level writes its partials.
    pub out_offset: u32,
    pub _pad: [u32; 3],
}

/// Energy-reduction modes (same values in reduce_energy.comp).
pub mod reduce_mode {
    /// One partial sum per workgroup of faces.
    pub const FACES: u32 = 0;
    /// One partial sum per workgroup of partials, until one is left.
    pub const PARTIALS: u32 = 1;
    /// indirect_component[i] = ρ_i · ambient.
    pub const INDIRECT: u32 = 2;
    pub const FIELD_UNSHOT: u32 = 0;
    pub const FIELD_STEP: u32 = 1;
    /// Workgroup size: the fixed shape of the tree.
    pub const WORKGROUP: u32 = 256;
}
