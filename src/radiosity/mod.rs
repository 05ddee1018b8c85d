//! Pass 1 of the method and the energy reduction: source surfaces shoot, in order of
//! power, to the sample points; the unshot energy becomes the indirect component.
//! Camera-independent, so the result is cached and reused for other viewpoints.

pub mod cache;
pub mod pass1;
pub mod reduce;
pub mod report;
pub mod sources;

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
    /// The paper's: constant per face, I_i = ρ_i · R · Σ U_j A_j / Σ A_j.
    #[default]
    Face,
    /// Pass 1's unshot radiosity interpolated over each face from its sample points,
    /// scaled so the total indirect power equals `face`'s.
    Vertex,
    /// One bounce of final gathering (`--gather-rays` cosine rays) into pass 1's
    /// interpolated unshot radiosity, plus the energy factor's further bounces.
    Gather,
}

impl IndirectMode {
    /// The INDIRECT_MODE specialization constant (`none` is `face` with a zero buffer).
    pub fn shader_id(self) -> u32 {
        match self {
            IndirectMode::None | IndirectMode::Face => 0,
            IndirectMode::Vertex => 1,
            IndirectMode::Gather => 2,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiositySettings {
    pub sources: SourceLimit,
    /// `--unshot-target`: the unshot fraction at which `--sources auto` stops.
    pub unshot_target: f32,
    pub indirect: IndirectMode,
    /// Final-gathering rays per visible diffuse point (`--indirect gather`).
    pub gather_rays: u32,
    /// Rays per step that measure the fraction of the shot power landing on a surface.
    pub landing_rays: u32,
    /// Most steps `auto` may take, so a scene that cannot reach the target still ends.
    pub max_auto_steps: u32,
}

impl Default for RadiositySettings {
    fn default() -> Self {
        RadiositySettings {
            sources: SourceLimit::All,
            unshot_target: 0.05,
            indirect: IndirectMode::Face,
            gather_rays: 16,
            landing_rays: 64 * 64,
            max_auto_steps: 256,
        }
    }
}
