//! Pass 1's energy bookkeeping, as `--stats` prints it and the cache stores it. Every
//! figure of the balance is measured by the photons (their bins), never derived from the
//! others, so a test can fail when energy is lost or created.

use serde::{Deserialize, Serialize};

/// One pass-1 step: a shooter, its vertex-radiosity step (if it had one) and its photons.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    pub shooter: String,
    /// Power shot (W, rgb): B·A of a surface (its emission plus what it reflects), 4π·I of
    /// a point light.
    pub power: [f64; 3],
    /// Whether the shooter had a vertex-radiosity step (false: an emitter past
    /// `--sources N`, which only lights pass 2 directly and shoots photons).
    pub vertex_step: bool,
    /// The photons' figures of this step (W, rgb).
    pub photons: PhotonBalance,
    /// The unshot fraction after the step (vertex radiosity: luminance of Σ A·U over the
    /// power emitted so far), what `--sources auto` stops on.
    pub unshot_fraction: f64,
}

/// Where the photons' power went (W, rgb), each figure a sum of the photons' own deposits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhotonBalance {
    /// What the photons started with.
    pub shot: [f64; 3],
    pub absorbed: [f64; 3],
    pub escaped: [f64; 3],
    /// Reflected by a source surface that shoots it itself at a later step.
    pub passed: [f64; 3],
    /// Still travelling after the last flight traced (`photon::MAX_FLIGHTS`): the tail's.
    pub in_flight: [f64; 3],
    /// Stopped by the segment cap (a specular loop).
    pub capped: [f64; 3],
    /// Russian roulette: the power of the photons it ended, and what it gave the survivors.
    pub roulette_lost: [f64; 3],
    pub roulette_gained: [f64; 3],
    /// Arrivals of flights `photon::FLIGHTS` − 1 and `photon::FLIGHTS` (the tail's q is
    /// their ratio).
    pub flight_before_last: [f64; 3],
    pub flight_last: [f64; 3],
}

impl PhotonBalance {
    pub fn add(&mut self, other: &PhotonBalance) {
        for c in 0..3 {
            self.shot[c] += other.shot[c];
            self.absorbed[c] += other.absorbed[c];
            self.escaped[c] += other.escaped[c];
            self.passed[c] += other.passed[c];
            self.in_flight[c] += other.in_flight[c];
            self.capped[c] += other.capped[c];
            self.roulette_lost[c] += other.roulette_lost[c];
            self.roulette_gained[c] += other.roulette_gained[c];
            self.flight_before_last[c] += other.flight_before_last[c];
            self.flight_last[c] += other.flight_last[c];
        }
    }

    /// (shot − absorbed − escaped − passed − in flight − capped − roulette lost + roulette
    /// gained) / shot per channel: zero up to rounding where every material has one lobe,
    /// zero in expectation otherwise.
    pub fn imbalance(&self) -> [f64; 3] {
        std::array::from_fn(|c| {
            let e = self.shot[c];
            let accounted = self.absorbed[c]
                + self.escaped[c]
                + self.passed[c]
                + self.in_flight[c]
                + self.capped[c]
                + self.roulette_lost[c]
                - self.roulette_gained[c];
            if e > 0.0 {
                (e - accounted) / e
            } else {
                0.0
            }
        })
    }
}

/// The energy balance of pass 1 (per channel, W).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyReport {
    /// The emitters' own power (E·A, 4π·I): what the scene puts in.
    pub emitted: [f64; 3],
    /// Every step's photons together.
    pub photons: PhotonBalance,
    /// What the source surfaces shot beyond their own emission (their reflection of
    /// direct light, from the vertex radiosity): the counterpart of `photons.passed`.
    pub reshot: [f64; 3],
    /// The tail's q = (flight `photon::FLIGHTS`'s arrivals) / (the flight before's), and
    /// q / (1 − q), which multiplies the last flight's arrivals.
    pub tail_q: [f64; 3],
    pub tail_factor: [f64; 3],
    /// Σ over faces and sides of the indirect irradiance times the area: the power the
    /// indirect component lands (`face`).
    pub indirect_landed: [f64; 3],
    /// The paper's quantities (`--indirect paper`): ρ_avg, R = 1 / (1 − ρ_avg) and the
    /// ambient R · Σ U_i A_i / Σ A_i (absent when ρ_avg ≥ 1, where R is undefined).
    pub rho_avg: [f64; 3],
    pub paper: Option<PaperAmbient>,
    /// Σ A_i, and the unshot Σ U_i A_i (both sides) of the vertex radiosity.
    pub area: f64,
    pub unshot_area: [f64; 3],
    pub steps: Vec<StepReport>,
    /// The patches the photons were binned on (`--indirect patch`).
    pub patches: PatchReport,
    /// The caustic map (caustics.rs).
    #[serde(default)]
    pub caustics: super::caustics::CausticReport,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PatchReport {
    pub count: u32,
    /// Faces cut into a grid of more than one cell.
    pub faces_split: u32,
    /// The cell side the budget asked for, scene units.
    pub cell_size: f64,
    /// Mesh clusters (src/resident/clusters.rs): clusters made and the input faces in them.
    #[serde(default)]
    pub clusters: u32,
    #[serde(default)]
    pub clustered_faces: u32,
    /// The cluster cell side, scene units.
    #[serde(default)]
    pub cluster_cell: f64,
    /// The photons' noise (patches::patch_statistics): the median lit patch side's
    /// equivalent count of equal deposits, and the term's relative RMS standard error per
    /// channel.
    #[serde(default)]
    pub photons_per_patch: f64,
    #[serde(default)]
    pub predicted_error: [f64; 3],
    /// The fraction of the cut faces' area (both sides) whose cells the photons' noise had
    /// smoothed (patch_smoothing::smooth_faces).
    #[serde(default)]
    pub smoothed: f64,
    /// `--indirect adaptive`'s probability of correcting the model at a gather hit
    /// (model.rs), over the patch sides that have area: min, median, max.
    #[serde(default)]
    pub correction: [f64; 3],
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PaperAmbient {
    pub energy_factor: [f64; 3],
    pub ambient: [f64; 3],
}

impl EnergyReport {
    /// The photons' imbalance (see `PhotonBalance::imbalance`).
    pub fn imbalance(&self) -> [f64; 3] {
        self.photons.imbalance()
    }
}
