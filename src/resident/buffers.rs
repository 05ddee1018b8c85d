//! The one upload of a frame: the BVH-ordered primitives, nodes, materials, sources,
//! point lights and the per-face indirect component, as GPU storage buffers.

use super::arrays::SceneArrays;
use crate::bvh::Bvh;
use crate::error::Result;
use crate::gpu::layout::{
    GpuFaceIndirect, GpuFacePatches, GpuFrame, GpuPatchIndirect, GpuPatchModel, GpuSceneAddresses,
};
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
    /// The device addresses of nodes, primitives, uvs, texels, triangle_nodes and
    /// node_indirect (`GpuSceneAddresses`), which the device-address kernels read them
    /// through; written whenever one of them is replaced (`set_node_indirect`).
    pub addresses: Buffer,
}

impl SceneBuffers {
    /// Also builds the acceleration structures where the context traces with ray queries.
    pub fn upload(ctx: &GpuContext, bvh: &Bvh, arrays: &SceneArrays, frame: &GpuFrame) -> Result<SceneBuffers> {
        let accel = match ctx.accel() {
            AccelKind::RayQuery => Some(AccelStructure::build(ctx, &bvh.primitives)?),
            AccelKind::Bvh => None,
        };
        let nodes = Buffer::scene_array_with(ctx, "bvh nodes", &bvh.nodes)?;
        let primitives = Buffer::scene_array_with(ctx, "primitives", &bvh.primitives)?;
        let uvs = Buffer::scene_array_with(ctx, "triangle texture coordinates", &arrays.uvs)?;
        let texels = Buffer::scene_array_with(ctx, "texels", &arrays.texels)?;
        let triangle_nodes = Buffer::scene_array_with(ctx, "triangle nodes", &arrays.triangle_nodes)?;
        let node_indirect =
            Buffer::scene_array_with(ctx, "node indirect", &vec![[0f32; 4]; 2 * arrays.node_count.max(1) as usize])?;
        let addresses = Buffer::storage(ctx, "scene addresses", std::mem::size_of::<GpuSceneAddresses>() as u64)?;
        let buffers = SceneBuffers {
            nodes,
            primitives,
            uvs,
            texels,
            triangle_nodes,
            node_indirect,
            addresses,
            accel,
            frame: Buffer::storage_with(ctx, "frame", std::slice::from_ref(frame))?,
            materials: Buffer::storage_with(ctx, "materials", &arrays.materials)?,
            sources: Buffer::storage_with(ctx, "source surfaces", &arrays.sources)?,
            point_lights: Buffer::storage_with(ctx, "point lights", &arrays.point_lights)?,
            indirect: Buffer::storage(
                ctx,
                "indirect component",
                (arrays.faces.len().max(1) * std::mem::size_of::<GpuFaceIndirect>()) as u64,
            )?,
            textures: Buffer::storage_with(ctx, "textures", &arrays.textures)?,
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
            caustic_cells: Buffer::storage_with(ctx, "caustic cells", &CausticMap::default().cell_bytes())?,
            caustic_photons: Buffer::storage_with(ctx, "caustic photons", &CausticMap::default().photon_records())?,
        };
        buffers.write_addresses(ctx)?;
        Ok(buffers)
    }

    /// Writes where the addressed arrays live now (nothing to write on a device without
    /// bufferDeviceAddress: its kernels bind them).
    fn write_addresses(&self, ctx: &GpuContext) -> Result<()> {
        if !ctx.buffer_device_address {
            return Ok(());
        }
        let split = |b: &Buffer| {
            let a = b.device_address(ctx);
            [a as u32, (a >> 32) as u32]
        };
        let addresses = GpuSceneAddresses {
            nodes: split(&self.nodes),
            primitives: split(&self.primitives),
            uvs: split(&self.uvs),
            texels: split(&self.texels),
            triangle_nodes: split(&self.triangle_nodes),
            node_indirect: split(&self.node_indirect),
        };
        self.addresses.upload(ctx, bytemuck::bytes_of(&addresses))
    }

    /// Replaces the mesh clusters' term per node and side (pass 1's result), in place where
    /// it has the size of the last one, else in a new buffer whose address is written.
    pub fn set_node_indirect(&mut self, ctx: &GpuContext, values: &[[f32; 4]]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(values);
        if bytes.len() as u64 == self.node_indirect.size {
            return self.node_indirect.upload(ctx, bytes);
        }
        self.node_indirect = Buffer::scene_array_with(ctx, "node indirect", values)?;
        self.write_addresses(ctx)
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
            (binding::SCENE_ADDRESSES, &self.addresses),
        ];
        if let Some(accel) = &self.accel {
            set.push((binding::ACCEL_PRIMS, &accel.prims));
        }
        set
    }
}
