//! Pass 1's photons (shaders/pass1_photons.comp): every shooter's power followed through
//! the scene for `photon::FLIGHTS` flights and binned per (face, side, class), the energy
//! of the indirect component. One dispatch per shooter, in shooting order; after each the
//! host reads the step's totals (escaped, absorbed, …) from the bins' tail.

use glam::DVec3;

use super::energy::PhotonBalance;
use crate::error::Result;
use crate::gpu::layout::{photon, photon_flag, GpuPhotonParams};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, Buffer, Timestamps};
use crate::resident::buffers::binding;
use crate::resident::Renderer;

/// One shooter of the photon pass.
#[derive(Clone, Debug)]
pub struct PhotonShooter {
    /// Index of its source record, or `point light | POINT_LIGHT_BIT`.
    pub shooter: u32,
    /// Its place in the shooting order (the kill rule compares it with the faces').
    pub step: u32,
    /// Whether it had a vertex-radiosity step.
    pub vertex_step: bool,
    /// Photons it sends: a share of the pass's budget by power, so every photon carries
    /// about the same power (the bins' noise is then the least for the count).
    pub photons: u32,
    /// The caustic slot of its photon 0: the photons of the shooters before it.
    pub caustic_first: u32,
}

/// The least photons a shooter sends, however weak: enough to cover its directions.
pub const MIN_PHOTONS_PER_SHOOTER: u32 = 256;

/// Shares `budget` photons among shooters of these (luminance) powers, in proportion, at
/// least `MIN_PHOTONS_PER_SHOOTER` each, in multiples of 64 (one workgroup).
pub fn share(budget: u32, powers: &[f64]) -> Vec<u32> {
    let total: f64 = powers.iter().sum();
    powers
        .iter()
        .map(|&p| {
            let n = if total > 0.0 {
                (budget as f64 * p / total).round() as u32
            } else {
                budget / powers.len().max(1) as u32
            };
            n.max(MIN_PHOTONS_PER_SHOOTER).div_ceil(64) * 64
        })
        .collect()
}

/// The bins and the fixed-point scale of one pass 1.
pub struct PhotonPass {
    /// The bins (see `photon` in gpu/layout.rs), resident for the reduction.
    pub bins: Buffer,
    /// One `GpuCausticRecord` slot per photon of the pass, up to `caustic_slots` (with no
    /// caustic map, one unused record).
    pub caustic_records: Buffer,
    pub caustic_slots: u32,
    /// Watts of one fixed-point unit, per channel.
    pub unit: [f64; 3],
    fixed_scale: [f32; 4],
    face_count: u32,
    seed: u32,
    drop_one: bool,
    timestamps: Timestamps,
    /// The special totals after the last step, in fixed-point units.
    previous: Vec<u64>,
    pub gpu_ms: Option<f64>,
}

/// The kernel's bindings: the scene's, the faces (kill rule) and the bins.
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.extend([binding::FACES, binding::FACE_PATCHES, binding::PHOTON_BINS, binding::CAUSTIC_RECORDS]);
    b
}

fn units(words: &[u32]) -> Vec<u64> {
    words.chunks(2).map(|w| w[0] as u64 | (w[1] as u64) << 32).collect()
}

impl PhotonPass {
    /// Empty bins for `face_count` faces and `patch_count` patches, and `caustic_slots`
    /// empty caustic records. `bound` is an upper bound of the total power the
    /// shooters will shoot (W, rgb): the fixed-point scale is set from it, so no sum can
    /// overflow.
    pub fn new(
        renderer: &Renderer,
        face_count: u32,
        patch_count: u32,
        caustic_slots: u32,
        bound: DVec3,
        seed: u32,
        drop_one: bool,
    ) -> Result<PhotonPass> {
        let ctx = &renderer.ctx;
        let bins = Buffer::storage(ctx, "photon bins", photon::all_bin_words(face_count, patch_count) * 4)?;
        let unit: [f64; 3] = std::array::from_fn(|c| bound[c] / photon::FIXED_ONE);
        let fixed_scale: [f32; 4] =
            std::array::from_fn(|c| if c < 3 && bound[c] > 0.0 { (photon::FIXED_ONE / bound[c]) as f32 } else { 0.0 });
        // The scale went through f32: the unit is its exact inverse.
        let unit = std::array::from_fn(|c| if fixed_scale[c] > 0.0 { 1.0 / fixed_scale[c] as f64 } else { unit[c] });
        let record = std::mem::size_of::<crate::gpu::layout::GpuCausticRecord>() as u64;
        let caustic_records = Buffer::storage(ctx, "caustic records", caustic_slots.max(1) as u64 * record)?;
        Ok(PhotonPass {
            bins,
            caustic_records,
            caustic_slots,
            unit,
            fixed_scale,
            face_count,
            seed,
            drop_one,
            timestamps: Timestamps::new(ctx, "photon timestamps", 2)?,
            previous: vec![0; photon::SPECIALS as usize * 3],
            gpu_ms: Some(0.0),
        })
    }

    /// Sends the photons of one shooter and returns where its power went. `set` is the
    /// scene's bindings with the shooters' source records at SOURCES and the faces (shoot
    /// steps filled in) at FACES.
    pub fn shoot(
        &mut self,
        renderer: &mut Renderer,
        set: &[(u32, &Buffer)],
        shooter: &PhotonShooter,
        specialization: &[(u32, u32)],
    ) -> Result<PhotonBalance> {
        let ctx = &renderer.ctx;
        let push = std::mem::size_of::<GpuPhotonParams>() as u32;
        let kernel =
            renderer.kernels.get(ctx, "pass1_photons", shaders::PASS1_PHOTONS, &bindings(), push, specialization)?;
        let mut set = set.to_vec();
        set.push((binding::PHOTON_BINS, &self.bins));
        set.push((binding::CAUSTIC_RECORDS, &self.caustic_records));
        kernel.bind(ctx, &set)?;
        let mut flags = if shooter.vertex_step { photon_flag::VERTEX_STEP } else { 0 };
        if self.drop_one {
            flags |= photon_flag::DROP_ONE;
        }
        let params = GpuPhotonParams {
            fixed_scale: self.fixed_scale,
            shooter: shooter.shooter,
            step: shooter.step,
            seed: self.seed,
            photon_count: shooter.photons,
            flags,
            first_photon: 0,
            caustic_first: shooter.caustic_first,
            caustic_slots: self.caustic_slots,
        };
        let ranges = dispatch_ranges(shooter.photons, ctx.info.max_compute_work_group_count[0]);
        let timestamps = &self.timestamps;
        ctx.submit("pass1 photons", |device, cmd| {
            timestamps.record_reset(device, cmd);
            timestamps.record(device, cmd, 0);
            for (k, &(first, count)) in ranges.iter().enumerate() {
                if k > 0 {
                    // The next dispatch adds to the same bins.
                    record_compute_barrier(device, cmd);
                }
                let params = GpuPhotonParams { first_photon: first, ..params };
                kernel.record_dispatch(device, cmd, [count.div_ceil(64).max(1), 1, 1], bytemuck::bytes_of(&params));
            }
            record_compute_barrier(device, cmd);
            timestamps.record(device, cmd, 1);
        })?;
        self.gpu_ms = match (self.gpu_ms, timestamps.elapsed_ns(ctx, 0, 1)?) {
            (Some(a), Some(ns)) => Some(a + ns * 1e-6),
            _ => None,
        };
        let offset = photon::special_index(self.face_count, 0) as u64 * 4;
        let size = photon::SPECIALS as u64 * 6 * 4;
        let now = units(&bytemuck::pod_collect_to_vec::<u8, u32>(&self.bins.read_range(ctx, offset, size)?));
        // The bins only grow: this step's share is the difference, exact in integers.
        let watts = |special: u32| -> [f64; 3] {
            std::array::from_fn(|c| {
                let i = special as usize * 3 + c;
                (now[i] - self.previous[i]) as f64 * self.unit[c]
            })
        };
        let balance = PhotonBalance {
            shot: watts(photon::EMITTED),
            absorbed: watts(photon::ABSORBED),
            escaped: watts(photon::ESCAPED),
            passed: watts(photon::PASSED),
            in_flight: watts(photon::IN_FLIGHT),
            capped: watts(photon::CAPPED),
            roulette_lost: watts(photon::ROULETTE_LOST),
            roulette_gained: watts(photon::ROULETTE_GAINED),
            flight_before_last: watts(photon::FLIGHT_BEFORE_LAST),
            flight_last: watts(photon::FLIGHT_LAST),
        };
        self.previous = now;
        Ok(balance)
    }

    /// One (face, side, class) bin so far, W (rgb).
    pub fn bin(&self, renderer: &Renderer, face: u32, side: u32, class: u32) -> Result<DVec3> {
        let offset = photon::bin_index(face, side, class) as u64 * 4;
        let u = units(&bytemuck::pod_collect_to_vec::<u8, u32>(&self.bins.read_range(&renderer.ctx, offset, 24)?));
        Ok(DVec3::new(u[0] as f64 * self.unit[0], u[1] as f64 * self.unit[1], u[2] as f64 * self.unit[2]))
    }

    /// Every caustic record (zero where no caustic photon landed).
    pub fn read_caustic_records(&self, renderer: &Renderer) -> Result<Vec<crate::gpu::layout::GpuCausticRecord>> {
        if self.caustic_slots == 0 {
            return Ok(Vec::new());
        }
        self.caustic_records.read_as(&renderer.ctx)
    }

    /// Every word of the bins: the faces', the specials, the patches'.
    pub fn read_words(&self, renderer: &Renderer) -> Result<Vec<u32>> {
        self.bins.read_as(&renderer.ctx)
    }

    /// Every (face, side, class) bin as W (rgb): `[face][side][class]`.
    pub fn read_bins(&self, renderer: &Renderer) -> Result<Vec<[[[f64; 3]; 4]; 2]>> {
        let words: Vec<u32> = self.bins.read_as(&renderer.ctx)?;
        let mut out = vec![[[[0.0; 3]; 4]; 2]; self.face_count as usize];
        for (face, f) in out.iter_mut().enumerate() {
            for (side, s) in f.iter_mut().enumerate() {
                for (class, c) in s.iter_mut().enumerate() {
                    let w = photon::bin_index(face as u32, side as u32, class as u32);
                    for (channel, v) in c.iter_mut().enumerate() {
                        *v = photon::units(&words, w, channel) * self.unit[channel];
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The (first photon, count) of each dispatch of `photons` photons: as many as
/// `max_groups` workgroups of 64 hold (the device's `maxComputeWorkGroupCount[0]`; --photons
/// 2^24 with one shooter is 262144 groups, four times the usual 65535). The bins are
/// integer sums, so the split changes no bit.
pub fn dispatch_ranges(photons: u32, max_groups: u32) -> Vec<(u32, u32)> {
    let per_dispatch = (max_groups.clamp(1, u32::MAX / 64) * 64) as u64;
    let photons = photons.max(1) as u64;
    (0..photons.div_ceil(per_dispatch))
        .map(|k| {
            let first = k * per_dispatch;
            (first as u32, (photons - first).min(per_dispatch) as u32)
        })
        .collect()
}

#[cfg(test)]
mod dispatch_tests {
    use super::dispatch_ranges;

    #[test]
    fn dispatches_cover_every_photon_once_within_the_limit() {
        for (photons, max_groups) in [
            (1u32, 65535u32),
            (64, 1),
            (65, 1),
            (1 << 24, 65535),
            (4_194_240, 65535),
            (4_194_241, 65535),
            (u32::MAX, 65535),
        ] {
            let ranges = dispatch_ranges(photons, max_groups);
            let mut next = 0u64;
            for &(first, count) in &ranges {
                assert_eq!(first as u64, next, "{photons} photons, {max_groups} groups: a gap or overlap");
                assert!(
                    count >= 1 && (count as u64).div_ceil(64) <= max_groups as u64,
                    "{photons}/{max_groups}: {count}"
                );
                next += count as u64;
            }
            assert_eq!(next, photons as u64);
        }
        assert_eq!(dispatch_ranges(1 << 24, 65535).len(), 5, "2^24 photons: 4 full dispatches of 65535·64 and a rest");
    }
}
