//! The one upload of a frame: the BVH-ordered primitives, nodes, materials, sources,
//! point lights and the per-face indirect component, as GPU storage buffers.

use super::arrays::SceneArrays;
use crate::bvh::Bvh;
use crate::error::Result;
use crate::gpu::layout::{GpuFaceIndirect, GpuFacePatches, GpuFrame, GpuPatchIndirect, GpuPatchModel};
use crate::gpu::{AccelKind, AccelStructure, Buffer, GpuContext};
use crate::radiosity::caustics::CausticMap;

/// Binding numbers of set 0 (src/gpu/constants.rs, generated into the shaders).
pub mod binding {
    pub use crate::gpu::constants::binding::*;
    /// The bindings every ray-tracing kernel reads.
    pub const SCENE: [u32; 10] =
        [FRAME, NODES, PRIMITIVES, MATERIALS, SOURCES, POINT_LIGHTS, INDIRECT, TEXELS, TEXTURES, UVS];
}

pub struct SceneBuffers {
    pub frame: Buffer,
    pub nodes: Buffer,
    pub primitives: Buffer,
    pub materials: Buffer,
    pub sources: Buffer,
    pub point_lights: Buffer,
    /// The indirect component per face and side (`GpuFaceIndirect`): zero until pass 1
    /// and the reduction fill it.
    pub indirect: Buffer,
    pub texels: Buffer,
    pub textures: Buffer,
    pub uvs: Buffer,
    /// Pass-1 sample points and faces, and the unshot radiosity per sample point and side
    /// once pass 1 has run: what the `vertex` and `gather` indirect variants read.
    pub samples: Buffer,
    pub faces: Buffer,
    pub sample_unshot: Buffer,
    /// The first-bounce irradiance gathered at each sample point and side (`vertex`).
    pub sample_gathered: Buffer,
    /// `--indirect patch`: every face's patch grid and the per-patch indirect power, as
    /// pass 1 left them (until then every face is one patch of nothing).
    pub face_patches: Buffer,
    pub patch_indirect: Buffer,
    /// `--indirect adaptive`: the model per patch and side (src/radiosity/model.rs).
    pub patch_model: Buffer,
    /// Mesh clusters: every cluster triangle's nodes (with the scene), and the term per
    /// node and side (once pass 1 has run; until then none is read).
    pub triangle_nodes: Buffer,
    pub node_indirect: Buffer,
    /// The caustic map (src/radiosity/caustics.rs): its grid header and hash table, and its
    /// photons; empty (no photon) until pass 1 has run.
    pub caustic_cells: Buffer,
    pub caustic_photons: Buffer,
    /// The driver's acceleration structures of the same primitives, under `--accel rayquery`.
    pub accel: Option<AccelStructure>,
}

impl SceneBuffers {
    /// Also builds the acceleration structures where the context traces with ray queries.
    pub fn upload(ctx: &GpuContext, bvh: &Bvh, arrays: &SceneArrays, frame: &GpuFrame) -> Result<SceneBuffers> {
        let accel = match ctx.accel() {
            AccelKind::RayQuery => Some(AccelStructure::build(ctx, &bvh.primitives)?),
            AccelKind::Bvh => None,
        };
        Ok(SceneBuffers {
            accel,
            frame: Buffer::storage_with(ctx, "frame", std::slice::from_ref(frame))?,
            nodes: Buffer::storage_with(ctx, "bvh nodes", &bvh.nodes)?,
            primitives: Buffer::storage_with(ctx, "primitives", &bvh.primitives)?,
            materials: Buffer::storage_with(ctx, "materials", &arrays.materials)?,
            sources: Buffer::storage_with(ctx, "source surfaces", &arrays.sources)?,
            point_lights: Buffer::storage_with(ctx, "point lights", &arrays.point_lights)?,
            indirect: Buffer::storage(
                ctx,
                "indirect component",
                (arrays.faces.len().max(1) * std::mem::size_of::<GpuFaceIndirect>()) as u64,
            )?,
            texels: Buffer::storage_with(ctx, "texels", &arrays.texels)?,
            textures: Buffer::storage_with(ctx, "textures", &arrays.textures)?,
            uvs: Buffer::storage_with(ctx, "triangle texture coordinates", &arrays.uvs)?,
            samples: Buffer::storage_with(ctx, "sample points", &arrays.samples)?,
            faces: Buffer::storage_with(ctx, "faces", &super::arrays::gpu_faces(arrays))?,
            sample_unshot: Buffer::storage(ctx, "sample unshot radiosity", arrays.samples.len() as u64 * 32)?,
            sample_gathered: Buffer::storage(ctx, "sample gathered irradiance", arrays.samples.len() as u64 * 32)?,
            face_patches: Buffer::storage_with(
                ctx,
                "face patches",
                &vec![GpuFacePatches { cells_u: 1, cells_v: 1, ..Default::default() }; arrays.faces.len().max(1)],
            )?,
            patch_indirect: Buffer::storage_with(ctx, "patch indirect", &[GpuPatchIndirect::default(); 2])?,
            patch_model: Buffer::storage_with(ctx, "patch model", &[GpuPatchModel::default(); 2])?,
            triangle_nodes: Buffer::storage_with(ctx, "triangle nodes", &arrays.triangle_nodes)?,
            node_indirect: Buffer::storage(ctx, "node indirect", (2 * arrays.node_count.max(1)) as u64 * 16)?,
            caustic_cells: Buffer::storage_with(ctx, "caustic cells", &CausticMap::default().cell_bytes())?,
            caustic_photons: Buffer::storage_with(ctx, "caustic photons", &CausticMap::default().photon_records())?,
        })
    }

    /// (binding, buffer) pairs of pass 1's results, as pass 2's indirect variants read them.
    pub fn pass1_result_bindings(&self) -> Vec<(u32, &Buffer)> {
        vec![
            (binding::SAMPLES, &self.samples),
            (binding::SAMPLE_RADIOSITY, &self.sample_unshot),
            (binding::SAMPLE_GATHERED, &self.sample_gathered),
            (binding::FACES, &self.faces),
            (binding::FACE_PATCHES, &self.face_patches),
            (binding::PATCH_INDIRECT, &self.patch_indirect),
            (binding::PATCH_MODEL, &self.patch_model),
            (binding::TRIANGLE_NODES, &self.triangle_nodes),
            (binding::NODE_INDIRECT, &self.node_indirect),
            (binding::CAUSTIC_CELLS, &self.caustic_cells),
            (binding::CAUSTIC_PHOTONS, &self.caustic_photons),
        ]
    }

    /// (binding, buffer) pairs of the scene bindings (with the ray-query primitive map, which
    /// brings its TLAS, where there is one).
    pub fn bindings(&self) -> Vec<(u32, &Buffer)> {
        let mut set = vec![
            (binding::FRAME, &self.frame),
            (binding::NODES, &self.nodes),
            (binding::PRIMITIVES, &self.primitives),
            (binding::MATERIALS, &self.materials),
            (binding::SOURCES, &self.sources),
            (binding::POINT_LIGHTS, &self.point_lights),
            (binding::INDIRECT, &self.indirect),
            (binding::TEXELS, &self.texels),
            (binding::TEXTURES, &self.textures),
            (binding::UVS, &self.uvs),
        ];
        if let Some(accel) = &self.accel {
            set.push((binding::ACCEL_PRIMS, &accel.prims));
        }
        set
    }
}
