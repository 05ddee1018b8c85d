//! The converged reference of a bench scene: the path tracer at the preset's spp, rendered
//! once and cached as linear EXR under `DIR/references/<key>.exr`.
//!
//! The key is a 64-bit FNV-1a hash of the scene file's bytes (the embedded text for the
//! built-in Cornell box), the image size, the spp, the seed and the build (the crate version
//! and every shader's SPIR-V, as pass 1's cache key): a new renderer never reads an old
//! renderer's reference as converged truth.

use std::path::{Path, PathBuf};

use crate::bench::metrics;
use crate::error::{Error, Result};
use crate::image_io;
use crate::radiosity::cache::Fnv1a;
use crate::render::frame::{self, CachePolicy, FrameOptions, Method};
use crate::resident::Renderer;
use crate::scene::Scene;

/// The text of the built-in Cornell box, hashed in its place.
pub const CORNELL_TEXT: &str = include_str!("../../scenes/cornell.toml");

/// Added to the scene's seed for the reference, so its samples are not the ones the
/// path-tracer configurations draw (which would correlate their errors with it).
pub const REFERENCE_SEED_OFFSET: u32 = 0x9e37_79b9;

/// Version of the key's contents, bumped whenever what goes into a reference changes.
const KEY_VERSION: u64 = 2;

pub struct Reference {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
    pub path: PathBuf,
    /// Whether it was rendered now (false: loaded from the cache).
    pub rendered: bool,
    /// Wall time of the render (or of the load).
    pub ms: f64,
}

/// The cache key of a reference.
pub fn key(scene_bytes: &[u8], width: u32, height: u32, spp: u32, seed: u32) -> u64 {
    let mut h = Fnv1a::default();
    h.write_u64(KEY_VERSION);
    h.write(b"radioray bench reference: path tracer");
    h.write_u64(crate::radiosity::cache::build_hash());
    h.write_u64(scene_bytes.len() as u64);
    h.write(scene_bytes);
    for v in [width, height, spp, seed] {
        h.write_u64(v as u64);
    }
    h.finish()
}

/// The reference of `scene` (already sized for the bench), loaded from `dir` or rendered
/// and saved there. `scene_bytes` is what the key hashes.
pub fn reference(
    renderer: &mut Renderer,
    scene: &Scene,
    scene_bytes: &[u8],
    spp: u32,
    dir: &Path,
    progress: bool,
) -> Result<Reference> {
    let started = std::time::Instant::now();
    let (width, height) = (scene.camera.width, scene.camera.height);
    let seed = scene.settings.seed.wrapping_add(REFERENCE_SEED_OFFSET);
    let path = dir.join(format!("{:016x}.exr", key(scene_bytes, width, height, spp, seed)));
    if path.is_file() {
        match image_io::read_rgb(&path) {
            Ok((w, h, pixels)) if (w, h) == (width, height) => {
                let ms = started.elapsed().as_secs_f64() * 1e3;
                return Ok(Reference { width, height, pixels, path, rendered: false, ms });
            }
            Ok((w, h, _)) => {
                eprintln!("radioray bench: {}: is {w}x{h}, not {width}x{height}; rendering it again", path.display())
            }
            Err(e) => eprintln!("radioray bench: {e}; rendering it again"),
        }
    }
    let mut scene = scene.clone();
    scene.settings.spp = spp;
    scene.settings.seed = seed;
    let options = FrameOptions { method: Method::Path, progress, cache: CachePolicy::Off, ..Default::default() };
    let out = frame::render(renderer, &scene, &options)?;
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::Input(format!("{}: cannot create the folder: {e}", dir.display())))?;
    // Written beside, then renamed: an interrupted bench never leaves a truncated reference.
    let partial = path.with_extension("partial.exr");
    image_io::write_image(&partial, out.width, out.height, &out.pixels, 0.0)?;
    let (_, _, back) = image_io::read_rgb(&partial)?;
    if !metrics::identical(&back, &out.pixels) {
        return Err(Error::Input(format!("{}: the EXR did not read back bit-identically", partial.display())));
    }
    std::fs::rename(&partial, &path)
        .map_err(|e| Error::Input(format!("{}: cannot rename to {}: {e}", partial.display(), path.display())))?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    Ok(Reference { width, height, pixels: out.pixels, path, rendered: true, ms })
}
