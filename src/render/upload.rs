//! The one upload of a frame: the BVH-ordered primitives, nodes, materials, sources,
//! point lights and the per-face indirect component, as GPU storage buffers.

use crate::bvh::Bvh;
use crate::error::Result;
use crate::gpu::layout::{GpuFrame, GpuMaterial, GpuPointLight, GpuSource};
use crate::gpu::{Buffer, GpuContext};

/// Binding numbers of set 0, as in layout.glsl.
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
    pub const STEP_IRRADIANCE: u32 = 11;
    pub const ESCAPE: u32 = 12;
    pub const FACES: u32 = 13;
    pub const PARTIALS: u32 = 14;
    /// The bindings every ray-tracing kernel reads.
    pub const SCENE: [u32; 7] = [FRAME, NODES, PRIMITIVES, MATERIALS, SOURCES, POINT_LIGHTS, INDIRECT];
}

pub struct SceneBuffers {
    pub frame: Buffer,
    pub nodes: Buffer,
    pub primitives: Buffer,
    pub materials: Buffer,
    pub sources: Buffer,
    pub point_lights: Buffer,
    /// I_i per face (rgba, a unused): zero until pass 1 and the reduction fill it.
    pub indirect: Buffer,
}

impl SceneBuffers {
    pub fn upload(
        ctx: &GpuContext,
        bvh: &Bvh,
        face_count: usize,
        materials: &[GpuMaterial],
        sources: &[GpuSource],
        point_lights: &[GpuPointLight],
        frame: &GpuFrame,
    ) -> Result<SceneBuffers> {
        Ok(SceneBuffers {
            frame: Buffer::storage_with(ctx, "frame", std::slice::from_ref(frame))?,
            nodes: Buffer::storage_with(ctx, "bvh nodes", &bvh.nodes)?,
            primitives: Buffer::storage_with(ctx, "primitives", &bvh.primitives)?,
            materials: Buffer::storage_with(ctx, "materials", materials)?,
            sources: Buffer::storage_with(ctx, "source surfaces", sources)?,
            point_lights: Buffer::storage_with(ctx, "point lights", point_lights)?,
            indirect: Buffer::storage(ctx, "indirect component", (face_count * 16) as u64)?,
        })
    }

    /// (binding, buffer) pairs of the scene bindings.
    pub fn bindings(&self) -> Vec<(u32, &Buffer)> {
        vec![
            (binding::FRAME, &self.frame),
            (binding::NODES, &self.nodes),
            (binding::PRIMITIVES, &self.primitives),
            (binding::MATERIALS, &self.materials),
            (binding::SOURCES, &self.sources),
            (binding::POINT_LIGHTS, &self.point_lights),
            (binding::INDIRECT, &self.indirect),
        ]
    }
}
