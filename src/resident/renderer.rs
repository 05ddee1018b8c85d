//! The device and every pipeline created on it: what each pass dispatches its kernel through.

use std::collections::HashMap;

use crate::error::Result;
use crate::gpu::{shaders, ComputeKernel, DeviceRequest, GpuContext};

/// The device and every pipeline created on it so far.
pub struct Renderer {
    pub ctx: GpuContext,
    pub kernels: KernelCache,
}

impl Renderer {
    pub fn new(request: &DeviceRequest) -> Result<Renderer> {
        Ok(Renderer { ctx: GpuContext::new(request)?, kernels: KernelCache::default() })
    }
}

/// Pipeline creation is slow (LLVM on lavapipe), so kernels are kept by
/// (shader, specialization constants) and reused across frames.
#[derive(Default)]
pub struct KernelCache {
    kernels: HashMap<(&'static str, Vec<(u32, u32)>), ComputeKernel>,
    /// Seconds spent creating pipelines since the last `take_pipeline_seconds`.
    pipeline_seconds: f64,
}

impl KernelCache {
    /// The kernel for `name` with these specialization constants, created on first use. Under
    /// `--accel rayquery` a kernel that traces rays is its ray-query variant (shaders.rs),
    /// whose set also has the TLAS and the primitive map: bind the scene's buffers, which
    /// then hold the map (buffers.rs).
    pub fn get(
        &mut self,
        ctx: &GpuContext,
        name: &'static str,
        spirv: &'static [u8],
        bindings: &[u32],
        push_size: u32,
        specialization: &[(u32, u32)],
    ) -> Result<&ComputeKernel> {
        let (name, spirv, variant) = shaders::variant(name, spirv, ctx.accel(), ctx.scene_addresses());
        let key = (name, specialization.to_vec());
        if !self.kernels.contains_key(&key) {
            let bindings = shaders::variant_bindings(bindings, variant);
            let kernel = ComputeKernel::new(ctx, name, spirv, &bindings, push_size, specialization)?;
            self.pipeline_seconds += kernel.creation_seconds;
            self.kernels.insert(key.clone(), kernel);
        }
        Ok(&self.kernels[&key])
    }

    /// A kernel created earlier by `get` (its variant for the context's traversal).
    pub fn lookup(
        &self,
        ctx: &GpuContext,
        name: &'static str,
        specialization: &[(u32, u32)],
    ) -> Result<&ComputeKernel> {
        let (name, _, _) = shaders::variant(name, &[], ctx.accel(), ctx.scene_addresses());
        self.kernels
            .get(&(name, specialization.to_vec()))
            .ok_or_else(|| crate::Error::Gpu(format!("kernel '{name}' was used before it was created")))
    }

    pub fn take_pipeline_seconds(&mut self) -> f64 {
        std::mem::take(&mut self.pipeline_seconds)
    }
}
