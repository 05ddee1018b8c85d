//! Compute pipelines: one descriptor set of storage buffers, push constants and
//! specialization constants, created through a VkPipelineCache kept on disk (lavapipe
//! compiles every pipeline with LLVM, and a desktop driver's compile is not free either).

use std::path::PathBuf;
use std::sync::Arc;

use ash::vk;

use super::accel::{ACCEL_PRIMS_BINDING, TLAS_BINDING};
use super::buffer::Buffer;
use super::context::{DeviceInfo, GpuContext, Shared};
use crate::error::{Error, Result, VkContext};

/// Where the on-disk pipeline cache lives: `$RADIORAY_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/radioray`, else `~/.cache/radioray`; one file per device and driver.
fn pipeline_cache_path(info: &DeviceInfo) -> Option<PathBuf> {
    let dir = crate::cache_dir::user_cache_dir()?;
    let device: String = info.name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    let driver: String = info.driver_info.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    Some(dir.join(format!("pipelines-{device}-{driver}.bin")))
}

pub(crate) fn load_pipeline_cache(device: &ash::Device, info: &DeviceInfo) -> (vk::PipelineCache, Option<PathBuf>) {
    let path = pipeline_cache_path(info);
    let data = path.as_ref().and_then(|p| std::fs::read(p).ok()).unwrap_or_default();
    // The driver validates the header (vendor, device, cache UUID) and ignores a stale file;
    // if it rejects the data outright, start with an empty cache.
    let create = |bytes: &[u8]| unsafe {
        device.create_pipeline_cache(&vk::PipelineCacheCreateInfo::default().initial_data(bytes), None)
    };
    let cache = create(&data).or_else(|_| create(&[])).unwrap_or(vk::PipelineCache::null());
    (cache, path)
}

/// Writes the pipeline cache back to disk; failure only costs compile time next run.
pub(crate) fn save_pipeline_cache(shared: &Shared) {
    let (Some(path), false) = (&shared.pipeline_cache_path, shared.pipeline_cache == vk::PipelineCache::null()) else {
        return;
    };
    let Ok(data) = (unsafe { shared.device.get_pipeline_cache_data(shared.pipeline_cache) }) else { return };
    if let Some(dir) = path.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    // Write to a temporary file and rename, so a concurrent reader never sees half a file.
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    if std::fs::write(&tmp, &data).is_ok() {
        let _ = std::fs::rename(&tmp, path);
    }
}

/// A compute pipeline with its own descriptor set: storage buffers, and at
/// [`TLAS_BINDING`] (if listed) the scene's acceleration structure.
pub struct ComputeKernel {
    shared: Arc<Shared>,
    pub name: String,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    bindings: Vec<u32>,
    push_size: u32,
    /// Seconds spent creating the pipeline (compilation by the driver).
    pub creation_seconds: f64,
}

impl ComputeKernel {
    /// `spirv`: the module's bytes; `bindings`: the bindings of set 0 (storage buffers, but
    /// TLAS_BINDING an acceleration structure);
    /// `specialization`: (constant_id, 32-bit value) pairs.
    pub fn new(
        ctx: &GpuContext,
        name: &str,
        spirv: &[u8],
        bindings: &[u32],
        push_size: u32,
        specialization: &[(u32, u32)],
    ) -> Result<ComputeKernel> {
        let started = std::time::Instant::now();
        let device = ctx.device();
        if !spirv.len().is_multiple_of(4) {
            return Err(Error::Gpu(format!(
                "shader '{name}' is not SPIR-V (size {} is not a multiple of 4)",
                spirv.len()
            )));
        }
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(spirv);
        let module = unsafe { device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None) }
            .vk(&format!("creating shader module '{name}'"))?;
        ctx.shared.name(module, name);

        let mut kernel = ComputeKernel {
            shared: ctx.shared.clone(),
            name: name.to_string(),
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            bindings: bindings.to_vec(),
            push_size,
            creation_seconds: 0.0,
        };
        // Drop of `kernel` destroys whatever was created if a later step fails.
        let result = kernel.create(ctx, module, specialization);
        unsafe { device.destroy_shader_module(module, None) };
        result?;
        kernel.creation_seconds = started.elapsed().as_secs_f64();
        Ok(kernel)
    }

    fn create(&mut self, ctx: &GpuContext, module: vk::ShaderModule, specialization: &[(u32, u32)]) -> Result<()> {
        let device = ctx.device();
        let name = &self.name;
        let layout_bindings: Vec<_> = self
            .bindings
            .iter()
            .map(|&b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(descriptor_type(b))
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        self.set_layout = unsafe {
            device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout")?;
        ctx.shared.name(self.set_layout, name);

        let set_layouts = [self.set_layout];
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(self.push_size)];
        let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if self.push_size > 0 {
            layout_info = layout_info.push_constant_ranges(&ranges);
        }
        self.layout = unsafe { device.create_pipeline_layout(&layout_info, None) }.vk("vkCreatePipelineLayout")?;
        ctx.shared.name(self.layout, name);

        let entries: Vec<_> = specialization
            .iter()
            .enumerate()
            .map(|(i, &(id, _))| vk::SpecializationMapEntry { constant_id: id, offset: (i * 4) as u32, size: 4 })
            .collect();
        let data: Vec<u8> = specialization.iter().flat_map(|&(_, v)| v.to_le_bytes()).collect();
        let spec = vk::SpecializationInfo::default().map_entries(&entries).data(&data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec);
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(self.layout)];
        self.pipeline = unsafe { device.create_compute_pipelines(ctx.shared.pipeline_cache, &info, None) }
            .map_err(|(_, e)| Error::Gpu(format!("creating compute pipeline '{name}' failed: {e}; the driver could not compile the shader (try another device with --device)")))?[0];
        ctx.shared.name(self.pipeline, name);

        let tlas = self.bindings.iter().filter(|&&b| b == TLAS_BINDING).count() as u32;
        let mut sizes = vec![vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: (self.bindings.len() as u32 - tlas).max(1),
        }];
        if tlas > 0 {
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
                descriptor_count: tlas,
            });
        }
        self.pool = unsafe {
            device.create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)
        }
        .vk("vkCreateDescriptorPool")?;
        ctx.shared.name(self.pool, name);
        self.set = unsafe {
            device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&set_layouts),
            )
        }
        .vk("vkAllocateDescriptorSets")?[0];
        ctx.shared.name(self.set, name);
        Ok(())
    }

    /// Whether the kernel's set has the acceleration-structure binding (a ray-query variant).
    pub fn uses_tlas(&self) -> bool {
        self.bindings.contains(&TLAS_BINDING)
    }

    /// Points the TLAS binding at an acceleration structure.
    fn write_tlas(&self, ctx: &GpuContext, tlas: vk::AccelerationStructureKHR) {
        let structures = [tlas];
        let mut info = vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(&structures);
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.set)
            .dst_binding(TLAS_BINDING)
            .descriptor_type(vk::DescriptorType::ACCELERATION_STRUCTURE_KHR)
            .descriptor_count(1)
            .push_next(&mut info);
        unsafe { ctx.device().update_descriptor_sets(&[write], &[]) };
    }

    /// Points every storage-buffer binding of the kernel's set at a buffer; each must be
    /// given. The primitive map (ACCEL_PRIMS_BINDING) also binds the TLAS it belongs to.
    pub fn bind(&self, ctx: &GpuContext, buffers: &[(u32, &Buffer)]) -> Result<()> {
        for b in self.bindings.iter().filter(|&&b| b != TLAS_BINDING) {
            if !buffers.iter().any(|(binding, _)| binding == b) {
                if *b == ACCEL_PRIMS_BINDING {
                    return Err(Error::Gpu(format!(
                        "kernel '{}' traces with ray queries, but the scene was uploaded without acceleration \
                         structures (prepare it after choosing the traversal)",
                        self.name
                    )));
                }
                return Err(Error::Gpu(format!("kernel '{}': binding {b} was not given a buffer", self.name)));
            }
        }
        // Buffers for bindings the set does not have (the primitive map, for a kernel of the
        // compute traversal) are left out; the map brings its TLAS along.
        let buffers: Vec<(u32, &Buffer)> = buffers.iter().copied().filter(|(b, _)| self.bindings.contains(b)).collect();
        // A scene's array past the limit is read through its device address; binding it would
        // be invalid usage (src/gpu/context.rs, choose_scene_addresses).
        let limit = ctx.info.max_storage_buffer_range as u64;
        if let Some((_, big)) = buffers.iter().find(|(_, buf)| buf.size > limit) {
            return Err(Error::Gpu(format!(
                "kernel '{}' binds buffer '{}' of {} bytes, above maxStorageBufferRange = {limit}; the scene was \
                 prepared for another kernel variant (prepare it again before rendering)",
                self.name, big.name, big.size
            )));
        }
        if let Some((_, map)) = buffers.iter().find(|(b, _)| *b == ACCEL_PRIMS_BINDING) {
            if map.attached_tlas == vk::AccelerationStructureKHR::null() {
                return Err(Error::Gpu(format!(
                    "kernel '{}': the buffer at binding {ACCEL_PRIMS_BINDING} is no primitive map",
                    self.name
                )));
            }
            self.write_tlas(ctx, map.attached_tlas);
        }
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = buffers
            .iter()
            .map(|(_, buf)| [vk::DescriptorBufferInfo { buffer: buf.raw, offset: 0, range: vk::WHOLE_SIZE }])
            .collect();
        let writes: Vec<_> = buffers
            .iter()
            .zip(&infos)
            .map(|((binding, _), info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(*binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(info)
            })
            .collect();
        unsafe { ctx.device().update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Records a dispatch of `groups` workgroups with the given push constants.
    pub fn record_dispatch(&self, device: &ash::Device, cmd: vk::CommandBuffer, groups: [u32; 3], push: &[u8]) {
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipeline);
            device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, self.layout, 0, &[self.set], &[]);
            if !push.is_empty() {
                device.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::COMPUTE, 0, push);
            }
            device.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}

fn descriptor_type(binding: u32) -> vk::DescriptorType {
    if binding == TLAS_BINDING {
        vk::DescriptorType::ACCELERATION_STRUCTURE_KHR
    } else {
        vk::DescriptorType::STORAGE_BUFFER
    }
}

/// Makes the writes of one dispatch visible to the next (and to transfers).
pub fn record_compute_barrier(device: &ash::Device, cmd: vk::CommandBuffer) {
    let barrier = [vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::SHADER_WRITE).dst_access_mask(
        vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_READ,
    )];
    unsafe {
        device.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        )
    };
}

impl Drop for ComputeKernel {
    fn drop(&mut self) {
        if self.shared.is_abandoned() {
            return; // an unfinished submission may still run it
        }
        let device = &self.shared.device;
        unsafe {
            device.destroy_pipeline(self.pipeline, None);
            device.destroy_descriptor_pool(self.pool, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
