//! Pass 1 of the method and the energy reduction: source surfaces shoot, in order of
//! power, to the sample points; the unshot energy becomes the indirect component.
//! Camera-independent, so the result is cached and reused for other viewpoints.

pub mod cache;
pub mod caustics;
pub mod energy;
pub mod model;
pub mod nodes;
pub mod pass1;
pub mod pass1_photons;
pub mod pass1_vertex_radiosity;
pub mod patch_smoothing;
pub mod patches;
pub mod reduce_energy;
pub mod report;
pub mod sources;
pub mod vertex_gather;

/// How many sources shoot in pass 1 (`--sources`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceLimit {
    /// Every source the user marked (emitters by default) and every point light.
    All,
    /// The N most powerful (the paper's fixed number of steps).
    Count(u32),
    /// After the user's sources, the planar faces holding the most unshot power, until the
    /// unshot fraction of the emitted power is below `unshot_target`.
    Auto,
}

impl std::str::FromStr for SourceLimit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "all" => Ok(SourceLimit::All),
            "auto" => Ok(SourceLimit::Auto),
            n => match n.parse::<u32>() {
                Ok(0) => Err("--sources 0 would shoot nothing; give at least 1, `all` or `auto`".into()),
                Ok(k) => Ok(SourceLimit::Count(k)),
                Err(_) => Err(format!("'{n}' is not a number of sources, `all` or `auto`")),
            },
        }
    }
}

/// The indirect term of pass 2 (`--indirect`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum IndirectMode {
    /// No indirect component (direct light from the sources only).
    None,
    /// Constant per face as the paper says, per side, from pass 1's photons: what lands on
    /// the side after the direct light, closed with a power-iteration tail.
    Face,
    /// The paper's literal global ambient: I_i = ρ_i · R · Σ U_j A_j / Σ A_j with
    /// R = 1 / (1 − ρ_avg), on both sides of every face (assumes a closed room).
    Paper,
    /// The first bounce gathered at pass 1's sample points (per side) and interpolated over
    /// each face, plus the photons' further bounces.
    Vertex,
    /// The first bounce traced per visible point (`--gather-rays` cosine rays into pass 1's
    /// unshot radiosity, the side each ray sees), plus the photons' further bounces.
    Gather,
    /// `face`'s photons binned per patch (`--patches` over the scene, a grid on each large
    /// face) and blended bilinearly between patches: the term follows the light over a face
    /// (the default: FLIP against Mitsuba 1.5-3 times lower than `face`'s on the shipped scenes).
    #[default]
    Patch,
    /// `patch`'s photons (direct light too) as a model, corrected where it is wrong:
    /// `--gather-rays` paths per visible point, each hit adding the model's radiosity and,
    /// with a probability pass 1 sets per patch, the unbiased estimate's difference from it.
    /// Converges to the true image as --spp grows (the caustic map apart).
    Adaptive,
}

impl IndirectMode {
    /// The INDIRECT_MODE specialization constant (`none` and `paper` are `face`'s code with
    /// another buffer).
    pub fn shader_id(self) -> u32 {
        match self {
            IndirectMode::None | IndirectMode::Face | IndirectMode::Paper => 0,
            IndirectMode::Vertex => 1,
            IndirectMode::Gather => 2,
            IndirectMode::Patch => 3,
            IndirectMode::Adaptive => 4,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiositySettings {
    pub sources: SourceLimit,
    /// `--unshot-target`: the unshot fraction at which `--sources auto` stops.
    pub unshot_target: f32,
    pub indirect: IndirectMode,
    /// Final-gathering rays per visible diffuse point (`--indirect gather`) and per sample
    /// point and side (`vertex`).
    pub gather_rays: u32,
    /// Photons of pass 1 (the energy of the indirect component), shared among the shooters
    /// in proportion to their power.
    pub photons: u32,
    /// Most steps `auto` may take, so a scene that cannot reach the target still ends.
    pub max_auto_steps: u32,
    /// About how many patches the scene's indirect term is binned on (`--indirect patch`).
    pub patches: u32,
    /// Keep the photons that reach a diffuse surface straight from a mirror or glass as
    /// points (caustics.rs) rather than in the patches (`--indirect patch` reads them).
    pub caustic_map: bool,
    /// Smooth the patches' cells as far as the photons' own noise calls for
    /// (patch_smoothing.rs); off: the cells as the photons binned them.
    pub smooth_patches: bool,
    /// Fault injection for the energy-balance test only: one photon per shooter vanishes.
    #[doc(hidden)]
    pub inject_photon_loss: bool,
    /// Fault injection for the peer tests only: pass 2 reads every indirect term (the per
    /// face sides and the sample points' unshot radiosity) times this (1: as solved), so a
    /// test can show that its bound against Mitsuba sees a 3 % error in the indirect term.
    #[doc(hidden)]
    pub inject_indirect_scale: f32,
}

impl Default for RadiositySettings {
    fn default() -> Self {
        RadiositySettings {
            sources: SourceLimit::All,
            unshot_target: 0.05,
            indirect: IndirectMode::Patch,
            gather_rays: 16,
            photons: 1 << 16,
            max_auto_steps: 256,
            patches: patches::DEFAULT_PATCHES,
            caustic_map: true,
            smooth_patches: true,
            inject_photon_loss: false,
            inject_indirect_scale: 1.0,
        }
    }
}
