//! The energy-reduction kernel (shaders/reduce_energy.comp): the photons' bins to every
//! face's indirect irradiance per side (`face`), and the paper's literal form (`paper`):
//! Σ ρ_i A_i, Σ A_i and Σ U_i A_i over every face as a fixed-shape tree, then
//! I_i = ρ_i · R · Σ U_i A_i / Σ A_i. Plus the CPU f64 reference of the paper's sums.

use glam::DVec3;

use crate::error::Result;
use crate::gpu::layout::{reduce_mode, GpuEnergySums, GpuFace, GpuReduceParams};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, Buffer, ComputeKernel, GpuContext};
use crate::resident::buffers::binding;
use crate::resident::KernelCache;

/// The reduction's bindings: the indirect component it writes, the sample points'
/// radiosity, the faces, the partial sums and the photons' bins.
pub const BINDINGS: [u32; 5] =
    [binding::INDIRECT, binding::SAMPLE_RADIOSITY, binding::FACES, binding::PARTIALS, binding::PHOTON_BINS];

/// One level of the tree: reduce `count` inputs from `in_offset` into partials at `out_offset`.
#[derive(Clone, Copy, Debug)]
struct Level {
    count: u32,
    in_offset: u32,
    out_offset: u32,
}

/// The fixed shape of the reduction of `faces` faces: it depends on the count alone, so
/// the order of every addition, and the bits of the sum, are the same on every run.
pub struct ReductionPlan {
    levels: Vec<Level>,
    /// Index of the final sum in the partials buffer.
    pub result_index: u32,
    pub partial_count: u32,
    pub faces: u32,
}

impl ReductionPlan {
    pub fn new(faces: u32) -> ReductionPlan {
        let w = reduce_mode::WORKGROUP;
        let mut levels = Vec::new();
        let mut count = faces.max(1);
        let mut in_offset = 0;
        let mut out_offset = 0;
        loop {
            let groups = count.div_ceil(w);
            levels.push(Level { count, in_offset, out_offset });
            in_offset = out_offset;
            out_offset += groups;
            count = groups;
            if groups == 1 {
                break;
            }
        }
        ReductionPlan { result_index: in_offset, partial_count: out_offset, levels, faces }
    }

    /// Records every level with barriers between them; the result lands at `result_index`.
    pub fn record(&self, kernel: &ComputeKernel, device: &ash::Device, cmd: ash::vk::CommandBuffer) {
        for (i, level) in self.levels.iter().enumerate() {
            let params = GpuReduceParams {
                mode: if i == 0 { reduce_mode::FACES } else { reduce_mode::PARTIALS },
                count: if i == 0 { self.faces } else { level.count },
                in_offset: level.in_offset,
                out_offset: level.out_offset,
                ..Default::default()
            };
            let groups = level.count.div_ceil(reduce_mode::WORKGROUP);
            kernel.record_dispatch(device, cmd, [groups, 1, 1], bytemuck::bytes_of(&params));
            record_compute_barrier(device, cmd);
        }
    }

    /// Records the paper's indirect component: `ambient` on both sides of every face.
    pub fn record_indirect(
        &self,
        kernel: &ComputeKernel,
        device: &ash::Device,
        cmd: ash::vk::CommandBuffer,
        ambient: [f32; 3],
    ) {
        let params = GpuReduceParams {
            ambient: [ambient[0], ambient[1], ambient[2], 0.0],
            mode: reduce_mode::INDIRECT,
            count: self.faces,
            ..Default::default()
        };
        self.record_per_face(kernel, device, cmd, &params);
    }

    /// Records the photons' bins to every face's indirect irradiance per side: `tail` is the
    /// power-iteration factor q / (1 − q), `unit` the watts of one fixed-point unit.
    pub fn record_photon_indirect(
        &self,
        kernel: &ComputeKernel,
        device: &ash::Device,
        cmd: ash::vk::CommandBuffer,
        tail: [f32; 3],
        unit: [f32; 3],
    ) {
        let params = GpuReduceParams {
            ambient: [tail[0], tail[1], tail[2], 0.0],
            photon_unit: [unit[0], unit[1], unit[2], 0.0],
            mode: reduce_mode::PHOTON_INDIRECT,
            count: self.faces,
            ..Default::default()
        };
        self.record_per_face(kernel, device, cmd, &params);
    }

    /// One invocation per face (the indirect modes write each face's two sides), then a barrier.
    fn record_per_face(
        &self,
        kernel: &ComputeKernel,
        device: &ash::Device,
        cmd: ash::vk::CommandBuffer,
        params: &GpuReduceParams,
    ) {
        let groups = self.faces.div_ceil(reduce_mode::WORKGROUP).max(1);
        kernel.record_dispatch(device, cmd, [groups, 1, 1], bytemuck::bytes_of(params));
        record_compute_barrier(device, cmd);
    }
}

/// The reduction kernel (created once per renderer).
pub fn kernel<'a>(kernels: &'a mut KernelCache, ctx: &GpuContext) -> Result<&'a ComputeKernel> {
    let push = std::mem::size_of::<GpuReduceParams>() as u32;
    kernels.get(ctx, "reduce_energy", shaders::REDUCE_ENERGY, &BINDINGS, push, &[])
}

/// Reads the final sums of a reduction.
pub fn read_result(ctx: &GpuContext, partials: &Buffer, plan: &ReductionPlan) -> Result<GpuEnergySums> {
    let all: Vec<GpuEnergySums> = partials.read_as(ctx)?;
    Ok(all.get(plan.result_index as usize).copied().unwrap_or_default())
}

/// The same three sums in f64 on the CPU, the reference of the tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergySumsF64 {
    pub rho_area: DVec3,
    pub area: f64,
    pub value_area: DVec3,
    pub rho_value_area: DVec3,
}

/// The paper's sums in f64 over the faces' sample points (`radiosity` per point and side,
/// index 2·point + side): U_i is the mean of both sides less what the face shot.
pub fn reduce_cpu(faces: &[GpuFace], radiosity: &[[f32; 4]]) -> EnergySumsF64 {
    let mut s = EnergySumsF64::default();
    for f in faces {
        let rho = DVec3::new(f.rho_area[0] as f64, f.rho_area[1] as f64, f.rho_area[2] as f64);
        let area = f.rho_area[3] as f64;
        let mut x = DVec3::ZERO;
        for k in f.first_sample..f.first_sample + f.sample_count {
            for side in 0..2 {
                let v = radiosity[2 * k as usize + side];
                x += DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            }
        }
        if f.sample_count > 0 {
            x /= f.sample_count as f64;
        }
        x -= DVec3::new(f.shot[0] as f64, f.shot[1] as f64, f.shot[2] as f64);
        s.rho_area += rho * area;
        s.area += area;
        s.value_area += x * area;
        s.rho_value_area += rho * x * area;
    }
    s
}
