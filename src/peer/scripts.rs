//! Running the Mitsuba scripts of `ci/mitsuba/` from Rust (the bench, the tests). The
//! scripts own everything Mitsuba: the variant, the cache key, the files; Rust exports the
//! scene, asks `render_reference.py` for a reference (or only where it would be) and reads
//! its one-line JSON answer.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;

use crate::error::{Error, Result};

/// How to run the scripts: the Python interpreter and the folder of the scripts.
#[derive(Clone, Debug)]
pub struct Mitsuba {
    pub python: PathBuf,
    pub scripts: PathBuf,
    /// A folder of references shipped with the repository (ci/mitsuba/references) that
    /// lookups answer from first (`render_reference.py --shipped`); None: render what the
    /// cache lacks. The tests set it; the bench, which times Mitsuba, does not.
    pub shipped: Option<PathBuf>,
}

/// The folder that holds `ci/mitsuba/`: the current folder if it has one, else the source
/// tree this binary was built from.
fn root() -> PathBuf {
    let here = PathBuf::from(".");
    if here.join("ci/mitsuba").is_dir() {
        here
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }
}

/// The interpreter `ci/mitsuba_setup.sh` made, relative to the root.
pub const VENV_PYTHON: &str = "target/mitsuba-venv/bin/python";

/// The answer of `render_reference.py`.
#[derive(Clone, Debug, Deserialize)]
pub struct ReferenceAnswer {
    pub key: String,
    pub exr: PathBuf,
    pub json: PathBuf,
    /// The EXR is in the cache (now).
    pub exists: bool,
    /// Rendered by this call.
    pub rendered: bool,
    pub variant: String,
    pub version: String,
    pub spp: u32,
    pub width: u32,
    pub height: u32,
    /// `path` (the scene's path tracer), or `light`: the particle-tracer composite
    /// ([`Mitsuba::light_reference`]).
    #[serde(default)]
    pub reference: String,
    /// With `light`: the mask of the pixels it holds every path of (1 where all of a
    /// pixel's rays first meet a diffuse surface).
    #[serde(default)]
    pub mask: Option<PathBuf>,
}

impl ReferenceAnswer {
    /// `mitsuba-3.9.1-llvm_ad_rgb-16384spp`: what a bench row was judged against.
    pub fn label(&self) -> String {
        format!("mitsuba-{}-{}-{}spp", self.version, self.variant, self.spp)
    }

    /// The wall time of the render after its warm-up, from the JSON beside the EXR.
    pub fn wall_seconds(&self) -> Option<f64> {
        let text = std::fs::read_to_string(&self.json).ok()?;
        serde_json::from_str::<serde_json::Value>(&text).ok()?.get("wall_s")?.as_f64()
    }
}

impl Mitsuba {
    /// The interpreter: `RADIORAY_MITSUBA_PYTHON`, else `target/mitsuba-venv/bin/python`
    /// where ci/mitsuba_setup.sh made it, else `python3`.
    pub fn locate() -> Mitsuba {
        let root = root();
        let python = match std::env::var_os("RADIORAY_MITSUBA_PYTHON") {
            Some(p) => PathBuf::from(p),
            None if root.join(VENV_PYTHON).is_file() => root.join(VENV_PYTHON),
            None => PathBuf::from("python3"),
        };
        Mitsuba { python, scripts: root.join("ci/mitsuba"), shipped: None }
    }

    fn run(&self, script: &str, args: &[&std::ffi::OsStr]) -> Result<String> {
        let path = self.scripts.join(script);
        let output = Command::new(&self.python).arg(&path).args(args).output().map_err(|e| {
            Error::Input(format!(
                "cannot run {} {}: {e} (install Mitsuba with ci/mitsuba_setup.sh)",
                self.python.display(),
                path.display()
            ))
        })?;
        if !output.status.success() {
            let stderr = String::from_utf8_lossy(&output.stderr);
            let last: Vec<&str> = stderr.lines().rev().take(6).collect();
            return Err(Error::Input(format!(
                "{} failed ({}): {}",
                path.display(),
                output.status,
                last.into_iter().rev().collect::<Vec<_>>().join(" | ")
            )));
        }
        Ok(String::from_utf8_lossy(&output.stdout).into_owned())
    }

    /// The Mitsuba reference of the scene exported in `scene_dir` at `spp`: rendered into
    /// `cache` if missing, or with `lookup` only where it would be and whether it is there.
    pub fn reference(
        &self,
        scene_dir: &Path,
        spp: u32,
        seed: u32,
        cache: &Path,
        lookup: bool,
    ) -> Result<ReferenceAnswer> {
        self.ask(scene_dir, spp, seed, cache, if lookup { &["--lookup"] } else { &[] })
    }

    /// The particle-tracer composite (`render_reference.py --light`), rendered where missing:
    /// Mitsuba's `ptracer` where the camera first sees a diffuse surface, `path` elsewhere,
    /// for point lights seen through mirrors or glass (their caustics), and its mask.
    pub fn light_reference(&self, scene_dir: &Path, spp: u32, seed: u32, cache: &Path) -> Result<ReferenceAnswer> {
        self.ask(scene_dir, spp, seed, cache, &["--light"])
    }

    /// As [`Mitsuba::reference`] (rendering where missing), with `runs` timed renders after
    /// the warm-up: the JSON's `wall_s` is their median.
    pub fn timed(&self, scene_dir: &Path, spp: u32, seed: u32, cache: &Path, runs: u32) -> Result<ReferenceAnswer> {
        let runs = runs.max(1).to_string();
        self.ask(scene_dir, spp, seed, cache, &["--runs", &runs])
    }

    fn ask(&self, scene_dir: &Path, spp: u32, seed: u32, cache: &Path, extra: &[&str]) -> Result<ReferenceAnswer> {
        let (spp, seed) = (spp.to_string(), seed.to_string());
        let mut args: Vec<&std::ffi::OsStr> = vec![
            scene_dir.as_os_str(),
            "--spp".as_ref(),
            spp.as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--cache".as_ref(),
            cache.as_os_str(),
        ];
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        if let Some(dir) = &self.shipped {
            args.extend(["--shipped".as_ref(), dir.as_os_str()]);
        }
        let stdout = self.run("render_reference.py", &args)?;
        let line = stdout.lines().rev().find(|l| l.trim_start().starts_with('{')).unwrap_or("");
        serde_json::from_str(line)
            .map_err(|e| Error::Input(format!("render_reference.py: unexpected answer '{}': {e}", line.trim())))
    }
}
