//! `--accel`: the compute BVH traversal (shaders/common/bvh.glsl) or VK_KHR_ray_query
//! (shaders/common/rayquery.glsl) over acceleration structures the driver builds from the
//! same BVH-ordered primitive records, so a hit's primitive index means the same in both.
//!
//! The structures (see rayquery.glsl for why three): one BLAS of the non-emitting
//! triangles and parallelograms (two triangles each) as triangle geometry, one of the other
//! non-emitting primitives (spheres, clipped spheres, cylinders, discs) as AABBs, one of
//! every emitting primitive as AABBs; a TLAS with one identity instance of each non-empty
//! BLAS. `accel_prims` maps instance custom index + primitive index to the record.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::context::{DeviceInfo, GpuContext, Shared};
use crate::bvh::primitive_bounds;
use crate::error::{Error, Result, VkContext};
use crate::gpu::layout::{kind, GpuPrimitive};

/// What the user asks for (`--accel`, `RADIORAY_ACCEL`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Accel {
    /// Ray queries where a GPU has them, else the compute BVH. A CPU device (lavapipe)
    /// emulates ray queries in software, measured 2.4–2.8× slower than the compute BVH
    /// (README, "Performance"), so there `auto` is `bvh` and `rayquery` must be asked for.
    #[default]
    Auto,
    /// The compute BVH traversal (any Vulkan 1.2 device).
    Bvh,
    /// VK_KHR_ray_query with driver-built acceleration structures; an error where the device lacks it.
    Rayquery,
}

/// The traversal kernels use, once resolved against the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AccelKind {
    Bvh,
    RayQuery,
}

impl AccelKind {
    /// The name in `--accel`, `rays.csv` and the render summary.
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Bvh => "bvh",
            AccelKind::RayQuery => "rayquery",
        }
    }
}

/// BINDING_TLAS and BINDING_ACCEL_PRIMS of the shaders (src/gpu/constants.rs).
pub const TLAS_BINDING: u32 = super::constants::binding::TLAS;
pub const ACCEL_PRIMS_BINDING: u32 = super::constants::binding::ACCEL_PRIMS;

/// Masks of rayquery.glsl's instances.
const MASK_SURFACES: u32 = 0x01;
const MASK_EMITTERS: u32 = 0x02;
/// Instance custom indices have 24 bits.
const MAX_CUSTOM_INDEX: usize = 1 << 24;

/// `--accel` (or `RADIORAY_ACCEL`, else `auto`) against what the device has (see [`Accel::Auto`]).
pub fn resolve(request: Option<Accel>, info: &DeviceInfo) -> Result<AccelKind> {
    let requested = match request {
        Some(a) => a,
        None => match std::env::var("RADIORAY_ACCEL").ok().filter(|s| !s.is_empty()) {
            None => Accel::Auto,
            Some(v) => <Accel as clap::ValueEnum>::from_str(&v, true)
                .map_err(|_| Error::Input(format!("RADIORAY_ACCEL={v}: expected auto, bvh or rayquery")))?,
        },
    };
    let cpu = info.device_type == vk::PhysicalDeviceType::CPU;
    Ok(match (requested, &info.ray_query_missing) {
        (Accel::Bvh, _) | (Accel::Auto, Some(_)) => AccelKind::Bvh,
        (Accel::Auto, None) if cpu => AccelKind::Bvh,
        (Accel::Auto | Accel::Rayquery, None) => AccelKind::RayQuery,
        (Accel::Rayquery, Some(missing)) => {
            return Err(Error::NoDevice(format!(
                "--accel rayquery: device '{}' ({} {}) lacks {missing}; use --accel bvh (or auto, which falls back to \
                 it), or a driver with ray queries: Mesa 25's lavapipe (ci/setup.sh installs it from Debian's \
                 bookworm-backports) or a desktop GPU's driver",
                info.name, info.driver_name, info.driver_info
            )))
        }
    })
}

/// Whether the device is created with ray queries: where it has them, unless `bvh` was
/// asked for (`auto` on a CPU device traces with `bvh` but may switch, see
/// GpuContext::set_accel).
pub(crate) fn enable_ray_query(request: Option<Accel>, info: &DeviceInfo) -> bool {
    let bvh = request == Some(Accel::Bvh)
        || (request.is_none() && std::env::var("RADIORAY_ACCEL").is_ok_and(|v| v.eq_ignore_ascii_case("bvh")));
    info.ray_query_missing.is_none() && !bvh
}

/// One BLAS's input: its geometry and the record index of each of its primitives.
enum Geometry {
    /// Three vertices per triangle.
    Triangles(Vec<[f32; 9]>),
    Aabbs(Vec<vk::AabbPositionsKHR>),
}

struct BlasInput {
    geometry: Geometry,
    prims: Vec<u32>,
    mask: u32,
}

/// Sorts the records into the three BLAS inputs (empty ones dropped).
fn blas_inputs(primitives: &[GpuPrimitive]) -> Vec<BlasInput> {
    let (mut tris, mut tri_prims) = (Vec::new(), Vec::new());
    let (mut boxes, mut box_prims) = (Vec::new(), Vec::new());
    let (mut emitters, mut emitter_prims) = (Vec::new(), Vec::new());
    for (i, p) in primitives.iter().enumerate() {
        let i = i as u32;
        let b = primitive_bounds(p);
        if !(b.min.cmple(b.max).all()) {
            continue; // an unknown kind: never hit, as in the compute traversal
        }
        let aabb = vk::AabbPositionsKHR {
            min_x: b.min.x,
            min_y: b.min.y,
            min_z: b.min.z,
            max_x: b.max.x,
            max_y: b.max.y,
            max_z: b.max.z,
        };
        let a = glam::Vec3::from_slice(&p.p0[..3]);
        let (e1, e2) = (glam::Vec3::from_slice(&p.p1[..3]), glam::Vec3::from_slice(&p.p2[..3]));
        let tri = |x: glam::Vec3, y: glam::Vec3, z: glam::Vec3| [x.x, x.y, x.z, y.x, y.y, y.z, z.x, z.y, z.z];
        if p.p2[3] != 0.0 {
            emitters.push(aabb);
            emitter_prims.push(i);
        } else if p.kind == kind::TRIANGLE {
            tris.push(tri(a, a + e1, a + e2));
            tri_prims.push(i);
        } else if p.kind == kind::PARALLELOGRAM {
            tris.push(tri(a, a + e1, a + e1 + e2));
            tris.push(tri(a, a + e1 + e2, a + e2));
            tri_prims.extend([i, i]);
        } else {
            boxes.push(aabb);
            box_prims.push(i);
        }
    }
    [
        BlasInput { geometry: Geometry::Triangles(tris), prims: tri_prims, mask: MASK_SURFACES },
        BlasInput { geometry: Geometry::Aabbs(boxes), prims: box_prims, mask: MASK_SURFACES },
        BlasInput { geometry: Geometry::Aabbs(emitters), prims: emitter_prims, mask: MASK_EMITTERS },
    ]
    .into_iter()
    .filter(|b| !b.prims.is_empty())
    .collect()
}

/// A scene's acceleration structures and the index map; destroyed on drop.
pub struct AccelStructure {
    shared: Arc<Shared>,
    structures: Vec<vk::AccelerationStructureKHR>,
    /// The TLAS (also the last of `structures`).
    pub(crate) tlas: vk::AccelerationStructureKHR,
    /// Backing storage of the structures (kept alive with them), and its size.
    _storage: Vec<Buffer>,
    sizes: Vec<u64>,
    /// `accel_prims` of rayquery.glsl.
    pub prims: Buffer,
    /// Bytes of acceleration-structure storage (BLASes and TLAS), the BLASes compacted.
    pub bytes: u64,
    /// The same before the BLASes were compacted (their build's sizes).
    pub uncompacted_bytes: u64,
    /// Wall time of the build (inputs, driver build, wait).
    pub build_ms: f64,
}

impl AccelStructure {
    /// Builds the structures of `primitives` (the BVH-ordered records the shaders index) on
    /// the device. Needs a context created with ray queries.
    pub fn build(ctx: &GpuContext, primitives: &[GpuPrimitive]) -> Result<AccelStructure> {
        let started = std::time::Instant::now();
        let loader = ctx.shared.accel_loader.as_ref().ok_or_else(|| {
            Error::Gpu(format!(
                "{}: acceleration structures need a context created with --accel rayquery",
                ctx.info.name
            ))
        })?;
        let inputs = blas_inputs(primitives);
        let map: Vec<u32> = inputs.iter().flat_map(|b| b.prims.iter().copied()).collect();
        if map.len() >= MAX_CUSTOM_INDEX {
            return Err(Error::Input(format!(
                "the scene has {} ray-query primitives, above the {MAX_CUSTOM_INDEX} an instance's custom index can \
                 address; use --accel bvh",
                map.len()
            )));
        }
        let scratch_align = scratch_alignment(ctx);
        let mut accel = AccelStructure {
            shared: ctx.shared.clone(),
            structures: Vec::new(),
            tlas: vk::AccelerationStructureKHR::null(),
            _storage: Vec::new(),
            sizes: Vec::new(),
            prims: Buffer::storage_with(ctx, "ray-query primitive map", &map)?,
            bytes: 0,
            uncompacted_bytes: 0,
            build_ms: 0.0,
        };

        // Inputs and scratch live until the build has run.
        let mut keep: Vec<Buffer> = Vec::new();
        let mut geometries: Vec<vk::AccelerationStructureGeometryKHR> = Vec::new();
        let mut counts: Vec<u32> = Vec::new();
        let mut scratch_sizes: Vec<u64> = Vec::new();
        let mut blases = Vec::new();
        let mut built_sizes = Vec::new();
        for (k, input) in inputs.iter().enumerate() {
            let (geometry, count) = match &input.geometry {
                Geometry::Triangles(t) => {
                    let buffer = input_buffer(ctx, "ray-query triangles", bytemuck::cast_slice(t))?;
                    let data = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
                        .vertex_format(vk::Format::R32G32B32_SFLOAT)
                        .vertex_data(vk::DeviceOrHostAddressConstKHR { device_address: buffer.device_address(ctx) })
                        .vertex_stride(12)
                        .max_vertex((t.len() * 3 - 1) as u32)
                        .index_type(vk::IndexType::NONE_KHR);
                    keep.push(buffer);
                    let g = vk::AccelerationStructureGeometryKHR::default()
                        .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
                        .geometry(vk::AccelerationStructureGeometryDataKHR { triangles: data })
                        .flags(vk::GeometryFlagsKHR::OPAQUE);
                    (g, t.len() as u32)
                }
                Geometry::Aabbs(b) => {
                    let bytes: Vec<u8> = b
                        .iter()
                        .flat_map(|a| [a.min_x, a.min_y, a.min_z, a.max_x, a.max_y, a.max_z])
                        .flat_map(f32::to_le_bytes)
                        .collect();
                    let buffer = input_buffer(ctx, "ray-query boxes", &bytes)?;
                    let data = vk::AccelerationStructureGeometryAabbsDataKHR::default()
                        .data(vk::DeviceOrHostAddressConstKHR { device_address: buffer.device_address(ctx) })
                        .stride(24);
                    keep.push(buffer);
                    // Our exact test runs once per candidate either way; no duplicates keeps the count down.
                    let g = vk::AccelerationStructureGeometryKHR::default()
                        .geometry_type(vk::GeometryTypeKHR::AABBS)
                        .geometry(vk::AccelerationStructureGeometryDataKHR { aabbs: data })
                        .flags(vk::GeometryFlagsKHR::OPAQUE | vk::GeometryFlagsKHR::NO_DUPLICATE_ANY_HIT_INVOCATION);
                    (g, b.len() as u32)
                }
            };
            let before = accel.bytes;
            let (handle, scratch) = accel.create(
                ctx,
                loader,
                vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
                geometry,
                count,
                &format!("BLAS {k} (as built)"),
            )?;
            built_sizes.push(accel.bytes - before);
            geometries.push(geometry);
            counts.push(count);
            scratch_sizes.push(scratch);
            blases.push(handle);
        }

        // The BLASes are built first, their compacted sizes written after the build; each that
        // is smaller than built (the build's size is the driver's worst case for the input)
        // is copied into a structure of that size, and the TLAS is built over the result.
        // Lavapipe's builds are exact (no copy); desktop drivers' are not.
        let mut scratch_addresses = Vec::new();
        for (k, &size) in scratch_sizes.iter().enumerate() {
            scratch_addresses.push(scratch(ctx, &mut keep, &format!("BLAS {k} scratch"), size, scratch_align)?);
        }
        let blas_infos: Vec<vk::AccelerationStructureBuildGeometryInfoKHR> = blases
            .iter()
            .enumerate()
            .map(|(k, handle)| {
                build_info(vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL, std::slice::from_ref(&geometries[k]))
                    .dst_acceleration_structure(*handle)
                    .scratch_data(vk::DeviceOrHostAddressKHR { device_address: scratch_addresses[k] })
            })
            .collect();
        let blas_ranges: Vec<[vk::AccelerationStructureBuildRangeInfoKHR; 1]> = counts
            .iter()
            .map(|&c| [vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(c)])
            .collect();
        let blas_range_refs: Vec<&[vk::AccelerationStructureBuildRangeInfoKHR]> =
            blas_ranges.iter().map(|r| &r[..]).collect();
        let compacted_sizes = accel.build_blases(ctx, loader, &blases, &blas_infos, &blas_range_refs)?;

        // The compacted copies replace the BLASes as built, where they are smaller (or always,
        // under RADIORAY_COMPACT_BLAS=always: the copy's test on a driver with exact builds).
        let always = std::env::var("RADIORAY_COMPACT_BLAS").is_ok_and(|v| v == "always");
        let mut compacted = blases.clone();
        let mut copies = Vec::new();
        for (k, (&size, &built)) in compacted_sizes.iter().zip(&built_sizes).enumerate() {
            if size > 0 && (size < built || always) {
                let copy = accel.allocate(
                    ctx,
                    loader,
                    vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
                    size,
                    &format!("BLAS {k}"),
                )?;
                copies.push((blases[k], copy));
                compacted[k] = copy;
            }
        }

        // The instances: identity transforms, the map's offset as custom index.
        let mut instance_bytes = Vec::new();
        let mut offset = 0u32;
        for (input, handle) in inputs.iter().zip(&compacted) {
            let address = unsafe {
                loader.get_acceleration_structure_device_address(
                    &vk::AccelerationStructureDeviceAddressInfoKHR::default().acceleration_structure(*handle),
                )
            };
            let identity: [f32; 12] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
            instance_bytes.extend(identity.iter().flat_map(|v| v.to_le_bytes()));
            instance_bytes.extend((offset | (input.mask << 24)).to_le_bytes());
            let flags = vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE.as_raw();
            instance_bytes.extend((flags << 24).to_le_bytes());
            instance_bytes.extend(address.to_le_bytes());
            offset += input.prims.len() as u32;
        }
        let instances = input_buffer(ctx, "ray-query instances", &instance_bytes)?;
        let tlas_geometry = tlas_geometry_of(instances.device_address(ctx));
        keep.push(instances);
        let instance_count = compacted.len() as u32;
        let (tlas, tlas_scratch) = accel.create(
            ctx,
            loader,
            vk::AccelerationStructureTypeKHR::TOP_LEVEL,
            tlas_geometry,
            instance_count,
            "TLAS",
        )?;
        accel.tlas = tlas;
        accel.prims.attached_tlas = tlas;
        let tlas_scratch = scratch(ctx, &mut keep, "TLAS scratch", tlas_scratch, scratch_align)?;
        let tlas_info = [build_info(vk::AccelerationStructureTypeKHR::TOP_LEVEL, std::slice::from_ref(&tlas_geometry))
            .dst_acceleration_structure(tlas)
            .scratch_data(vk::DeviceOrHostAddressKHR { device_address: tlas_scratch })];
        let tlas_range = [vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(instance_count)];
        let uncompacted = accel.bytes - copies.iter().map(|(_, c)| accel.size_of(*c)).sum::<u64>();
        ctx.submit("compact the BLASes and build the TLAS", |device, cmd| unsafe {
            for &(src, dst) in &copies {
                let copy = vk::CopyAccelerationStructureInfoKHR::default()
                    .src(src)
                    .dst(dst)
                    .mode(vk::CopyAccelerationStructureModeKHR::COMPACT);
                loader.cmd_copy_acceleration_structure(cmd, &copy);
            }
            // The TLAS build reads the BLASes; the kernels read the TLAS.
            as_barrier(device, cmd, vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR);
            loader.cmd_build_acceleration_structures(cmd, &tlas_info, &[&tlas_range]);
            as_barrier(device, cmd, vk::PipelineStageFlags::COMPUTE_SHADER);
        })?;
        accel.uncompacted_bytes = uncompacted;
        accel.release(loader, &copies.iter().map(|(built, _)| *built).collect::<Vec<_>>());
        drop(keep);
        accel.build_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(accel)
    }

    /// Creates one structure (its storage sized by the driver, kept in `_storage`) and
    /// returns it and the scratch size its build needs.
    fn create(
        &mut self,
        ctx: &GpuContext,
        loader: &ash::khr::acceleration_structure::Device,
        ty: vk::AccelerationStructureTypeKHR,
        geometry: vk::AccelerationStructureGeometryKHR,
        count: u32,
        name: &str,
    ) -> Result<(vk::AccelerationStructureKHR, u64)> {
        let info = build_info(ty, std::slice::from_ref(&geometry));
        let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
        unsafe {
            loader.get_acceleration_structure_build_sizes(
                vk::AccelerationStructureBuildTypeKHR::DEVICE,
                &info,
                &[count],
                &mut sizes,
            )
        };
        let handle = self.allocate(ctx, loader, ty, sizes.acceleration_structure_size, name)?;
        Ok((handle, sizes.build_scratch_size))
    }

    /// Creates one structure of `size` bytes over storage of its own, kept in `_storage`.
    fn allocate(
        &mut self,
        ctx: &GpuContext,
        loader: &ash::khr::acceleration_structure::Device,
        ty: vk::AccelerationStructureTypeKHR,
        size: u64,
        name: &str,
    ) -> Result<vk::AccelerationStructureKHR> {
        let storage = Buffer::with_usage(
            ctx,
            &format!("{name} storage"),
            size.max(256),
            vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
            MemoryLocation::GpuOnly,
        )?;
        let create = vk::AccelerationStructureCreateInfoKHR::default().buffer(storage.raw).size(size).ty(ty);
        let handle = unsafe { loader.create_acceleration_structure(&create, None) }
            .vk(&format!("vkCreateAccelerationStructureKHR ({name})"))?;
        ctx.shared.name(handle, name);
        self.structures.push(handle);
        self._storage.push(storage);
        self.sizes.push(size);
        self.bytes += size;
        Ok(handle)
    }

    /// The size a structure was created with.
    fn size_of(&self, handle: vk::AccelerationStructureKHR) -> u64 {
        self.structures.iter().position(|&s| s == handle).map_or(0, |i| self.sizes[i])
    }

    /// Destroys these structures and frees their storage (BLASes as built, once copied
    /// compacted).
    fn release(&mut self, loader: &ash::khr::acceleration_structure::Device, handles: &[vk::AccelerationStructureKHR]) {
        for &h in handles {
            let Some(i) = self.structures.iter().position(|&s| s == h) else { continue };
            unsafe { loader.destroy_acceleration_structure(h, None) };
            self.structures.remove(i);
            self._storage.remove(i);
            self.bytes -= self.sizes.remove(i);
        }
    }

    /// Builds the BLASes (their geometry `infos` and `ranges`) and returns each one's
    /// compacted size, written by the device after the build.
    fn build_blases(
        &self,
        ctx: &GpuContext,
        loader: &ash::khr::acceleration_structure::Device,
        blases: &[vk::AccelerationStructureKHR],
        infos: &[vk::AccelerationStructureBuildGeometryInfoKHR],
        ranges: &[&[vk::AccelerationStructureBuildRangeInfoKHR]],
    ) -> Result<Vec<u64>> {
        if blases.is_empty() {
            return Ok(Vec::new());
        }
        let device = ctx.device();
        let n = blases.len() as u32;
        let pool_info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR)
            .query_count(n);
        let pool = unsafe { device.create_query_pool(&pool_info, None) }.vk("vkCreateQueryPool (compacted sizes)")?;
        let built = ctx.submit("build the BLASes", |device, cmd| unsafe {
            device.cmd_reset_query_pool(cmd, pool, 0, n);
            loader.cmd_build_acceleration_structures(cmd, infos, ranges);
            // The size query reads what the builds wrote.
            as_barrier(device, cmd, vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR);
            loader.cmd_write_acceleration_structures_properties(
                cmd,
                blases,
                vk::QueryType::ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR,
                pool,
                0,
            );
        });
        let mut sizes = vec![0u64; blases.len()];
        let read = built.and_then(|_| {
            unsafe {
                device.get_query_pool_results(
                    pool,
                    0,
                    &mut sizes,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
            }
            .vk("vkGetQueryPoolResults (compacted sizes)")
        });
        unsafe { device.destroy_query_pool(pool, None) };
        read?;
        Ok(sizes)
    }
}

/// A build's description; BLASes may be compacted after their build (the TLAS, a few
/// instances, is not worth it).
fn build_info<'a>(
    ty: vk::AccelerationStructureTypeKHR,
    geometries: &'a [vk::AccelerationStructureGeometryKHR<'a>],
) -> vk::AccelerationStructureBuildGeometryInfoKHR<'a> {
    let mut flags = vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE;
    if ty == vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL {
        flags |= vk::BuildAccelerationStructureFlagsKHR::ALLOW_COMPACTION;
    }
    vk::AccelerationStructureBuildGeometryInfoKHR::default()
        .ty(ty)
        .flags(flags)
        .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
        .geometries(geometries)
}

/// The TLAS's geometry: instances read from `address`.
fn tlas_geometry_of<'a>(address: u64) -> vk::AccelerationStructureGeometryKHR<'a> {
    vk::AccelerationStructureGeometryKHR::default().geometry_type(vk::GeometryTypeKHR::INSTANCES).geometry(
        vk::AccelerationStructureGeometryDataKHR {
            instances: vk::AccelerationStructureGeometryInstancesDataKHR::default()
                .array_of_pointers(false)
                .data(vk::DeviceOrHostAddressConstKHR { device_address: address }),
        },
    )
}

/// Acceleration-structure writes made visible to the reads of `dst_stage` (a later build,
/// copy or size query; the kernels' ray queries).
unsafe fn as_barrier(device: &ash::Device, cmd: vk::CommandBuffer, dst_stage: vk::PipelineStageFlags) {
    let barrier = [vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR)
        .dst_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR)];
    device.cmd_pipeline_barrier(
        cmd,
        vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
        dst_stage,
        vk::DependencyFlags::empty(),
        &barrier,
        &[],
        &[],
    );
}

/// A host-written buffer the driver's build reads (16 bytes at least, aligned as instances need).
fn input_buffer(ctx: &GpuContext, name: &str, bytes: &[u8]) -> Result<Buffer> {
    let mut buffer = Buffer::with_usage(
        ctx,
        name,
        (bytes.len() as u64).max(64),
        vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
            | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::CpuToGpu,
    )?;
    buffer.write_mapped(bytes)?;
    Ok(buffer)
}

/// A scratch buffer of `size` bytes for one build, kept in `keep`: its aligned device address.
fn scratch(ctx: &GpuContext, keep: &mut Vec<Buffer>, name: &str, size: u64, align: u64) -> Result<u64> {
    let buffer = Buffer::with_usage(
        ctx,
        name,
        size + align,
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::GpuOnly,
    )?;
    let address = buffer.device_address(ctx).next_multiple_of(align);
    keep.push(buffer);
    Ok(address)
}

/// minAccelerationStructureScratchOffsetAlignment (at least 256, which every driver accepts).
fn scratch_alignment(ctx: &GpuContext) -> u64 {
    let mut accel = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
    let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut accel);
    unsafe { ctx.shared.instance.get_physical_device_properties2(ctx.shared.physical, &mut props) };
    (accel.min_acceleration_structure_scratch_offset_alignment as u64).max(256)
}

impl Drop for AccelStructure {
    fn drop(&mut self) {
        if self.shared.is_abandoned() {
            return; // an unfinished submission may still trace it (its buffers leak too)
        }
        if let Some(loader) = &self.shared.accel_loader {
            for &s in &self.structures {
                unsafe { loader.destroy_acceleration_structure(s, None) };
            }
        }
        // The storage buffers go after the structures (fields drop after this body).
    }
}
