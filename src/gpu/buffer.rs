//! Storage buffers in device memory, filled and read back through staging copies.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::{GpuContext, Shared};
use crate::error::{Error, Result, VkContext};

/// The largest staging copy of an upload (bytes).
const UPLOAD_CHUNK: usize = 32 << 20;

/// A Vulkan buffer and its memory, freed on Drop.
pub struct Buffer {
    shared: Arc<Shared>,
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    pub size: u64,
    pub name: String,
    /// For the ray-query primitive map: the TLAS it indexes (bound with it; see
    /// ComputeKernel::bind). Null otherwise.
    pub(crate) attached_tlas: vk::AccelerationStructureKHR,
}

impl Buffer {
    fn new(
        ctx: &GpuContext,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let device = ctx.device();
        let info = vk::BufferCreateInfo::default().size(size).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        let raw = unsafe { device.create_buffer(&info, None) }.vk(&format!("creating buffer '{name}'"))?;
        let requirements = unsafe { device.get_buffer_memory_requirements(raw) };
        let allocated =
            ctx.shared.allocator.lock().map_err(|_| Error::Gpu("allocator lock poisoned".into()))?.allocate(
                &AllocationCreateDesc {
                    name,
                    requirements,
                    location,
                    linear: true,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                },
            );
        let allocation = match allocated {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.destroy_buffer(raw, None) };
                return Err(Error::Gpu(format!(
                    "allocating {size} bytes for buffer '{name}' failed: {e}; the scene may be too large for this device"
                )));
            }
        };
        if let Err(e) = unsafe { device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) } {
            // Hand the memory back before reporting.
            if let Ok(mut a) = ctx.shared.allocator.lock() {
                let _ = a.free(allocation);
            }
            unsafe { device.destroy_buffer(raw, None) };
            return Err(Error::Gpu(format!("binding memory of buffer '{name}' failed: {e}")));
        }
        ctx.shared.name(raw, name);
        Ok(Buffer {
            shared: ctx.shared.clone(),
            raw,
            allocation: Some(allocation),
            size,
            name: name.to_string(),
            attached_tlas: vk::AccelerationStructureKHR::null(),
        })
    }

    /// A buffer with the given usage and memory (acceleration-structure inputs and storage).
    pub(crate) fn with_usage(
        ctx: &GpuContext,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        Self::new(ctx, name, size, usage, location)
    }

    /// The buffer's device address (needs SHADER_DEVICE_ADDRESS usage).
    pub(crate) fn device_address(&self, ctx: &GpuContext) -> u64 {
        unsafe { ctx.device().get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(self.raw)) }
    }

    /// Writes `bytes` at the start of a host-visible buffer.
    pub(crate) fn write_mapped(&mut self, bytes: &[u8]) -> Result<()> {
        let slice = self.mapped_mut()?;
        if bytes.len() > slice.len() {
            return Err(Error::Gpu(format!("write of {} bytes past the end of buffer '{}'", bytes.len(), self.name)));
        }
        slice[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// Checks a storage buffer's size against the device limit before creating it, so an
    /// oversized scene is an input error that names the buffer, not a driver failure.
    pub fn check_storage_size(ctx: &GpuContext, name: &str, size: u64) -> Result<()> {
        let limit = ctx.info.max_storage_buffer_range as u64;
        if size > limit {
            return Err(Error::Input(format!(
                "the scene is too large for this device: buffer '{name}' needs {size} bytes, above \
                 maxStorageBufferRange = {limit} bytes of {}; use a smaller scene (fewer primitives or a \
                 smaller image) or a device with a larger limit",
                ctx.info.name
            )));
        }
        Ok(())
    }

    /// An uninitialised device-local storage buffer of at least 16 bytes (Vulkan has no
    /// empty buffers), checked against maxStorageBufferRange first.
    fn new_storage(ctx: &GpuContext, name: &str, size: u64) -> Result<Buffer> {
        let size = size.max(16);
        Self::check_storage_size(ctx, name, size)?;
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::TRANSFER_SRC;
        Self::new(ctx, name, size, usage, MemoryLocation::GpuOnly)
    }

    /// Checks one of the arrays that grow with the scene before creating it: against
    /// maxStorageBufferRange where the kernels bind it, else against the device's
    /// maxBufferSize and its device-local memory (the kernels read it through its address).
    pub fn check_scene_array_size(ctx: &GpuContext, name: &str, size: u64) -> Result<()> {
        if !ctx.scene_addresses() {
            let limit = ctx.info.max_storage_buffer_range as u64;
            if size > limit {
                let why = if ctx.buffer_device_address {
                    "RADIORAY_SCENE_ADDRESSES=0 keeps it a bound storage buffer; unset it".to_string()
                } else {
                    format!(
                        "{} has no bufferDeviceAddress feature to read it past that limit; use a smaller scene \
                         (fewer primitives) or another device",
                        ctx.info.name
                    )
                };
                return Err(Error::Input(format!(
                    "the scene is too large for this device: buffer '{name}' needs {size} bytes, above \
                     maxStorageBufferRange = {limit} bytes of {}; {why}",
                    ctx.info.name
                )));
            }
            return Ok(());
        }
        let info = &ctx.info;
        if let Some(limit) = info.max_buffer_size.filter(|&limit| size > limit) {
            return Err(Error::Input(format!(
                "the scene is too large for this device: buffer '{name}' needs {size} bytes, above maxBufferSize = \
                 {limit} bytes of {}; use a smaller scene (fewer primitives) or a device with a larger limit",
                info.name
            )));
        }
        if info.device_local_bytes > 0 && size > info.device_local_bytes {
            return Err(Error::Input(format!(
                "the scene is too large for this device: buffer '{name}' needs {size} bytes ({} MiB), more than the \
                 {} MiB of device memory of {}; use a smaller scene or a device with more memory",
                size >> 20,
                info.device_local_bytes >> 20,
                info.name
            )));
        }
        Ok(())
    }

    /// One of the arrays that grow with the scene (nodes, primitives, texture coordinates,
    /// texels, mesh-cluster nodes), holding `data`: a storage buffer whose device address
    /// the kernels read it through where [`GpuContext::scene_addresses`], so it may exceed
    /// maxStorageBufferRange.
    pub fn scene_array_with<T: bytemuck::Pod>(ctx: &GpuContext, name: &str, data: &[T]) -> Result<Buffer> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let size = (bytes.len() as u64).max(16);
        Self::check_scene_array_size(ctx, name, size)?;
        let mut usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::TRANSFER_SRC;
        if ctx.buffer_device_address {
            usage |= vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        }
        let buffer = Self::new(ctx, name, size, usage, MemoryLocation::GpuOnly)?;
        buffer.upload(ctx, bytes)?;
        Ok(buffer)
    }

    /// A zero-filled storage buffer of `size` bytes.
    pub fn storage(ctx: &GpuContext, name: &str, size: u64) -> Result<Buffer> {
        let buffer = Self::new_storage(ctx, name, size)?;
        let raw = buffer.raw;
        ctx.submit(&format!("clear {name}"), |device, cmd| unsafe {
            device.cmd_fill_buffer(cmd, raw, 0, vk::WHOLE_SIZE, 0);
            transfer_to_compute(device, cmd);
        })?;
        Ok(buffer)
    }

    /// A storage buffer holding `data` (a slice of layout structs).
    pub fn storage_with<T: bytemuck::Pod>(ctx: &GpuContext, name: &str, data: &[T]) -> Result<Buffer> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let buffer = Self::new_storage(ctx, name, bytes.len() as u64)?;
        buffer.upload(ctx, bytes)?;
        Ok(buffer)
    }

    /// Overwrites the start of the buffer with `bytes`.
    pub fn upload(&self, ctx: &GpuContext, bytes: &[u8]) -> Result<()> {
        self.upload_at(ctx, 0, bytes)
    }

    /// Overwrites `bytes.len()` bytes from byte `offset` on.
    pub fn upload_at(&self, ctx: &GpuContext, offset: u64, bytes: &[u8]) -> Result<()> {
        if offset + bytes.len() as u64 > self.size {
            return Err(Error::Gpu(format!("upload past the end of buffer '{}'", self.name)));
        }
        if bytes.is_empty() {
            return Ok(());
        }
        // Through one staging buffer of at most UPLOAD_CHUNK bytes, so a scene's arrays of
        // hundreds of MiB cost no second whole copy in host-visible memory.
        let chunk = bytes.len().min(UPLOAD_CHUNK);
        let mut staging = Self::new(
            ctx,
            &format!("{} staging", self.name),
            chunk as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        for (i, piece) in bytes.chunks(chunk).enumerate() {
            staging.mapped_mut()?[..piece.len()].copy_from_slice(piece);
            let (src, dst, size) = (staging.raw, self.raw, piece.len() as u64);
            let dst_offset = offset + (i * chunk) as u64;
            ctx.submit(&format!("upload {}", self.name), |device, cmd| unsafe {
                // Earlier dispatches may still read or write the range (write-after-read/-write).
                compute_to_transfer(device, cmd);
                device.cmd_copy_buffer(cmd, src, dst, &[vk::BufferCopy { src_offset: 0, dst_offset, size }]);
                transfer_to_compute(device, cmd);
            })?;
        }
        Ok(())
    }

    /// Copies the whole buffer back to the host.
    pub fn read_back(&self, ctx: &GpuContext) -> Result<Vec<u8>> {
        self.read_range(ctx, 0, self.size)
    }

    /// Copies `size` bytes from byte `offset` back to the host.
    pub fn read_range(&self, ctx: &GpuContext, offset: u64, size: u64) -> Result<Vec<u8>> {
        if offset + size > self.size || size == 0 {
            return Err(Error::Gpu(format!("read of {size} bytes at {offset} outside buffer '{}'", self.name)));
        }
        let staging = Self::new(
            ctx,
            &format!("{} readback", self.name),
            size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let (src, dst) = (self.raw, staging.raw);
        ctx.submit(&format!("read back {}", self.name), |device, cmd| unsafe {
            compute_to_transfer(device, cmd);
            device.cmd_copy_buffer(cmd, src, dst, &[vk::BufferCopy { src_offset: offset, dst_offset: 0, size }]);
            // The copy's writes made visible to the host before the mapped memory is read
            // (the fence wait alone makes them available only with this barrier).
            memory_barrier(
                device,
                cmd,
                (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
        })?;
        let slice = staging
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| Error::Gpu(format!("readback buffer of '{}' is not host-visible", self.name)))?;
        Ok(slice[..size as usize].to_vec())
    }

    /// Reads the buffer back as a vector of layout structs.
    pub fn read_as<T: bytemuck::Pod>(&self, ctx: &GpuContext) -> Result<Vec<T>> {
        let bytes = self.read_back(ctx)?;
        let n = bytes.len() / std::mem::size_of::<T>();
        Ok(bytemuck::pod_collect_to_vec(&bytes[..n * std::mem::size_of::<T>()]))
    }

    fn mapped_mut(&mut self) -> Result<&mut [u8]> {
        let name = self.name.clone();
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| Error::Gpu(format!("staging buffer '{name}' is not host-visible")))
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.shared.is_abandoned() {
            // An unfinished submission may still read or write it: leak it to the OS.
            std::mem::forget(self.allocation.take());
            return;
        }
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        if let Some(allocation) = self.allocation.take() {
            if let Ok(mut a) = self.shared.allocator.lock() {
                let _ = a.free(allocation);
            }
        }
    }
}

/// One global memory barrier: `src` (stage, access) before `dst`.
fn memory_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let barrier = [vk::MemoryBarrier::default().src_access_mask(src.1).dst_access_mask(dst.1)];
    unsafe { device.cmd_pipeline_barrier(cmd, src.0, dst.0, vk::DependencyFlags::empty(), &barrier, &[], &[]) };
}

/// Dispatches of earlier submissions (their reads and writes) before a transfer: the queue
/// orders submissions, but only a barrier orders their memory accesses.
fn compute_to_transfer(device: &ash::Device, cmd: vk::CommandBuffer) {
    memory_barrier(
        device,
        cmd,
        (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
        (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::TRANSFER_WRITE),
    );
}

/// A fill or copy before the dispatches of later submissions read or overwrite it.
fn transfer_to_compute(device: &ash::Device, cmd: vk::CommandBuffer) {
    memory_barrier(
        device,
        cmd,
        (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
        (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE),
    );
}

/// A deliberate defect for the synchronization validation canary (tests/validation_guard.rs)
/// and nothing else: two transfer writes to one buffer in one command buffer with no barrier
/// between them, a write-after-write hazard. Synchronization validation must report it;
/// without that layer feature the layers see nothing wrong.
#[doc(hidden)]
pub fn write_after_write_hazard(ctx: &GpuContext) -> Result<()> {
    let buffer = Buffer::storage(ctx, "synchronization canary", 256)?;
    let raw = buffer.raw;
    ctx.submit("two fills with no barrier (canary)", |device, cmd| unsafe {
        device.cmd_fill_buffer(cmd, raw, 0, 256, 1);
        device.cmd_fill_buffer(cmd, raw, 0, 256, 2);
    })
}
