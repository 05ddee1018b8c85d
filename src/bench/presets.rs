//! What `--preset quick` and `--preset full` sweep: scenes, image size, reference spp,
//! the configurations, and the sizes of the throughput figures.

use std::path::{Path, PathBuf};

use clap::ValueEnum;

use crate::radiosity::IndirectMode;
use crate::render::frame::Method;
use crate::scene::FormFactorEstimator;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetName {
    /// A few minutes on lavapipe: the Cornell box and soft_shadow at 64 pixels wide, 1024-spp references.
    Quick,
    /// For a real GPU: the Cornell box at 256² and every scene in scenes/, 4096-spp references.
    Full,
    /// The stress suite (scenes/stress/) at 48 pixels wide against 256-spp references:
    /// the error of every estimator and indirect mode where such methods fail.
    Stress,
}

/// A scene to bench: the built-in Cornell box or a scene file.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSpec {
    Cornell,
    File(PathBuf),
}

/// The value of `--scene` that means the built-in Cornell box.
pub const BUILTIN_CORNELL: &str = "builtin";

impl SceneSpec {
    pub fn from_arg(arg: &Path) -> SceneSpec {
        if arg.as_os_str() == BUILTIN_CORNELL {
            SceneSpec::Cornell
        } else {
            SceneSpec::File(arg.to_path_buf())
        }
    }
}

/// One point of the sweep: the method and its settings. `None` = does not apply to the method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub method: Method,
    pub form_factor: Option<FormFactorEstimator>,
    pub indirect: Option<IndirectMode>,
    pub shadow_rays: Option<u32>,
    pub spp: u32,
}

/// `shadow_rays` of a configuration: `Some(AUTO_SHADOW_RAYS)` stands for `--shadow-rays auto`.
pub const AUTO_SHADOW_RAYS: u32 = 0;
/// The most rays `auto` spends on a source at a point (as `radioray render --shadow-rays auto`).
pub const AUTO_MAX_SHADOW_RAYS: u32 = 64;

/// The CSV and label text of a shadow-ray setting.
pub fn shadow_rays_name(rays: Option<u32>) -> String {
    match rays {
        None => "-".into(),
        Some(AUTO_SHADOW_RAYS) => "auto".into(),
        Some(n) => n.to_string(),
    }
}

/// The command-line name of a clap value (`area`, `face`, `path`, ...).
pub fn value_name<T: ValueEnum>(value: &T) -> String {
    value.to_possible_value().map_or_else(|| "?".to_string(), |v| v.get_name().to_string())
}

impl Config {
    /// The curve this configuration belongs to in the charts: RadioRay per estimator,
    /// indirect mode and spp (points along the shadow rays), the path tracer alone
    /// (points along spp).
    pub fn family(&self) -> String {
        match self.method {
            Method::Path => "path".to_string(),
            Method::Radioray => format!(
                "radioray {} {} spp{}",
                self.form_factor.as_ref().map_or("-".into(), value_name),
                self.indirect.as_ref().map_or("-".into(), value_name),
                self.spp
            ),
        }
    }

    /// The family and the point along it: `radioray area face spp1 16sr`, `path 64spp`,
    /// `radioray area face spp1 autosr` (`--shadow-rays auto`).
    pub fn label(&self) -> String {
        match self.method {
            Method::Path => format!("path {}spp", self.spp),
            Method::Radioray => format!("{} {}sr", self.family(), shadow_rays_name(self.shadow_rays)),
        }
    }

    /// Where this configuration lies along its family's curve.
    pub fn position(&self) -> u32 {
        match self.method {
            Method::Path => self.spp,
            Method::Radioray => self.shadow_rays.unwrap_or(0),
        }
    }
}

/// Mitsuba's reference spp for the quick (64 wide) and stress (48 wide) presets. Two
/// 16384-spp Mitsuba renders of the Cornell box at 64² with different seeds differ by a
/// relMSE of 2.70e-5, so each is about 1.34e-5 from the converged image: 1 % of the 1.3e-3
/// of our 256-spp path tracer, the smallest error the quick preset measures (relMSE as
/// `metrics::relmse`, ε = 0.01; measured with the former ½ factor and doubled).
pub const MITSUBA_SPP: u32 = 16384;
/// Mitsuba's reference spp for the full preset (256²): half the quick preset's, so about
/// 2.6e-5 from the converged image, 2 % of the 256-spp path tracer's error.
pub const MITSUBA_FULL_SPP: u32 = 8192;

/// Sizes of the throughput figures.
#[derive(Clone, Debug)]
pub struct ThroughputPreset {
    /// Image size of the Mrays/s renders (the built-in Cornell box).
    pub size: (u32, u32),
    pub spp: u32,
    pub shadow_rays: u32,
    /// Paths per pixel of the path-tracer throughput render.
    pub path_spp: u32,
    /// Triangle counts of the generated BVH meshes.
    pub bvh_triangles: Vec<usize>,
    /// Pass-1 scaling scenes: (k emissive quads, n) over a floor of 2·n² triangles.
    pub pass1_scenes: Vec<(u32, u32)>,
    pub pass1_shadow_rays: u32,
}

#[derive(Clone, Debug)]
pub struct Preset {
    pub name: PresetName,
    pub scenes: Vec<SceneSpec>,
    /// Every scene is rendered this many pixels wide, its height following its camera's aspect.
    pub width: u32,
    /// Our path tracer's reference (the error axis where no Mitsuba reference is cached).
    pub reference_spp: u32,
    /// Mitsuba's reference (`radioray bench --part mitsuba`, ci/mitsuba_references.sh).
    pub mitsuba_spp: u32,
    /// Renders per configuration (median timings; the images must be bit-identical).
    pub runs: u32,
    pub shadow_rays: Vec<u32>,
    pub radioray_spp: Vec<u32>,
    pub path_spp: Vec<u32>,
    pub throughput: ThroughputPreset,
}

/// The folder of the shipped scenes: `scenes/` under the current folder, else the source tree's.
pub(crate) fn scenes_dir() -> Option<PathBuf> {
    [PathBuf::from("scenes"), Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")].into_iter().find(|p| p.is_dir())
}

/// The shipped scene files except `cornell.toml`, which is the built-in box; none (with a
/// warning) where there is no scenes/ folder.
fn shipped_scenes() -> Vec<SceneSpec> {
    scenes_in(scenes_dir())
}

fn scenes_in(dir: Option<PathBuf>) -> Vec<SceneSpec> {
    let Some(dir) = dir else {
        eprintln!(
            "radioray bench: warning: no scenes/ folder here; the full preset benches the built-in Cornell box only"
        );
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml") && p.file_stem().is_some_and(|s| s != "cornell"))
            .collect(),
        Err(e) => {
            eprintln!(
                "radioray bench: warning: {}: cannot list the scenes ({e}); benching the built-in Cornell box only",
                dir.display()
            );
            Vec::new()
        }
    };
    files.sort();
    files.into_iter().map(SceneSpec::File).collect()
}

impl Preset {
    pub fn new(name: PresetName) -> Preset {
        match name {
            PresetName::Quick => {
                let soft = scenes_dir().map(|d| d.join("soft_shadow.toml")).filter(|p| p.is_file());
                let mut scenes = vec![SceneSpec::Cornell];
                scenes.extend(soft.map(SceneSpec::File));
                Preset {
                    name,
                    scenes,
                    width: 64,
                    // 1024 rather than 256: the reference's own noise then adds about 1/16 of
                    // the 64-spp path tracer's variance to its error, not 1/4.
                    reference_spp: 1024,
                    mitsuba_spp: MITSUBA_SPP,
                    runs: 5,
                    // `auto` (first on each curve) against the fixed counts.
                    shadow_rays: vec![AUTO_SHADOW_RAYS, 4, 16],
                    radioray_spp: vec![1, 4],
                    path_spp: vec![1, 4, 16, 64, 256],
                    throughput: ThroughputPreset {
                        size: (128, 128),
                        spp: 4,
                        shadow_rays: 16,
                        path_spp: 16,
                        bvh_triangles: vec![10_000, 100_000, 1_000_000],
                        pass1_scenes: vec![(1, 16), (4, 16), (16, 16), (1, 64), (4, 64), (16, 64)],
                        pass1_shadow_rays: 16,
                    },
                }
            }
            PresetName::Stress => Preset {
                name,
                scenes: scenes_in(scenes_dir().map(|d| d.join("stress"))),
                width: 48,
                reference_spp: 256,
                mitsuba_spp: MITSUBA_SPP,
                runs: 3,
                shadow_rays: vec![4],
                radioray_spp: vec![1],
                path_spp: vec![1, 16],
                throughput: Preset::new(PresetName::Quick).throughput,
            },
            PresetName::Full => {
                let mut scenes = vec![SceneSpec::Cornell];
                scenes.extend(shipped_scenes());
                Preset {
                    name,
                    scenes,
                    width: 256,
                    reference_spp: 4096,
                    mitsuba_spp: MITSUBA_FULL_SPP,
                    runs: 3,
                    shadow_rays: vec![1, 4, 16, 64],
                    radioray_spp: vec![1, 2, 4],
                    path_spp: vec![1, 2, 4, 8, 16, 32, 64, 128, 256],
                    throughput: ThroughputPreset {
                        size: (512, 512),
                        spp: 4,
                        shadow_rays: 16,
                        path_spp: 16,
                        bvh_triangles: vec![10_000, 100_000, 1_000_000],
                        pass1_scenes: vec![
                            (1, 16),
                            (4, 16),
                            (16, 16),
                            (1, 64),
                            (4, 64),
                            (16, 64),
                            (64, 64),
                            (4, 128),
                            (16, 128),
                        ],
                        pass1_shadow_rays: 16,
                    },
                }
            }
        }
    }

    /// Every configuration: RadioRay for each estimator × indirect mode × spp × shadow
    /// rays (every value of the clap enums, so modes added later are benched too), then
    /// the path tracer at each spp.
    pub fn configurations(&self) -> Vec<Config> {
        let mut configs = Vec::new();
        for form_factor in FormFactorEstimator::value_variants() {
            for indirect in IndirectMode::value_variants() {
                for &spp in &self.radioray_spp {
                    for &shadow_rays in &self.shadow_rays {
                        configs.push(Config {
                            method: Method::Radioray,
                            form_factor: Some(*form_factor),
                            indirect: Some(*indirect),
                            shadow_rays: Some(shadow_rays),
                            spp,
                        });
                    }
                }
            }
        }
        for &spp in &self.path_spp {
            configs.push(Config { method: Method::Path, form_factor: None, indirect: None, shadow_rays: None, spp });
        }
        configs
    }
}
