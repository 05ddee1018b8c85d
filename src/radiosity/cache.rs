//! The pass-1 cache: pass 1 and the energy reduction depend only on the scene and the
//! pass-1 settings, never on the camera, so their result is written to a file and a
//! render from another viewpoint loads it and skips pass 1.
//!
//! File layout (little-endian): magic "RRPASS1\0", format version u32, key u64, payload
//! length u64, payload checksum u64, payload. The key is a hash of everything pass 1
//! reads; the checksum covers the payload, so a changed scene, a truncated or corrupted
//! file or another format version is detected and pass 1 runs again.
//!
//! The key also holds the crate version and a hash of the shaders' SPIR-V, so a cache
//! written by another build of radioray is never taken for this one's. A file that does
//! not start with the magic is never overwritten: `--cache scene.toml` is refused.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use super::caustics::CausticMap;
use super::energy::EnergyReport;
use super::pass1::Pass1Result;
use super::RadiositySettings;
use crate::gpu::layout::{
    GpuCausticCell, GpuCausticGrid, GpuCausticPhoton, GpuFaceIndirect, GpuFacePatches, GpuPatchIndirect, GpuPatchModel,
    GpuSource,
};
use crate::resident::arrays::SceneArrays;
use crate::scene::RenderSettings;

const MAGIC: &[u8; 8] = b"RRPASS1\0";
/// Bump when the payload layout or anything pass 1 computes changes meaning.
pub const FORMAT_VERSION: u32 = 9;
const HEADER: usize = 8 + 4 + 8 + 8 + 8;

/// 64-bit FNV-1a: a stable hash (std's hasher may change between Rust releases, which
/// would silently invalidate or, worse, alias cache keys).
#[derive(Clone, Copy)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    pub fn write_u64(&mut self, v: u64) {
        self.write(&v.to_le_bytes());
    }

    pub fn finish(self) -> u64 {
        self.0
    }
}

/// A hash of this build of radioray: the crate version and every shader's SPIR-V (a
/// shader fix changes pass 1's numbers without touching FORMAT_VERSION).
pub fn build_hash() -> u64 {
    static HASH: OnceLock<u64> = OnceLock::new();
    *HASH.get_or_init(|| {
        let mut h = Fnv1a::default();
        h.write(env!("CARGO_PKG_VERSION").as_bytes());
        for (name, spirv) in crate::gpu::shaders::ALL {
            h.write(name.as_bytes());
            h.write_u64(spirv.len() as u64);
            h.write(spirv);
        }
        h.finish()
    })
}

/// The key of a pass-1 result: everything pass 1 reads, and nothing it does not (the
/// camera, the pixel samples and the Whitted depth are left out on purpose), and the
/// build that computed it.
pub fn cache_key(
    arrays: &SceneArrays,
    render: &RenderSettings,
    settings: &RadiositySettings,
    accel: crate::gpu::AccelKind,
) -> u64 {
    let mut h = Fnv1a::default();
    h.write_u64(FORMAT_VERSION as u64);
    h.write_u64(build_hash());
    h.write(bytemuck::cast_slice(&arrays.primitives));
    h.write(bytemuck::cast_slice(&arrays.materials));
    h.write(bytemuck::cast_slice(&arrays.sources));
    h.write(bytemuck::cast_slice(&arrays.samples));
    h.write(bytemuck::cast_slice(&arrays.point_lights));
    for f in &arrays.faces {
        h.write(&f.area.to_le_bytes());
        h.write_u64(((f.material as u64) << 32) | f.object as u64);
        h.write_u64(((f.first_sample as u64) << 32) | f.sample_count as u64);
        for v in &f.polygon {
            h.write(bytemuck::bytes_of(&v.to_array()));
        }
    }
    // The indirect mode is pass 2's business: both modes share one pass-1 result.
    let pass1 = format!(
        "{:?}|{}|{}|{}|{:?}|{}|{}|{}|{}|{}|{}|{}",
        render.form_factor,
        render.shadow_rays,
        render.adaptive_shadow_rays,
        render.seed,
        settings.sources,
        settings.unshot_target,
        settings.photons,
        settings.max_auto_steps,
        settings.patches,
        settings.caustic_map,
        settings.smooth_patches,
        settings.inject_photon_loss
    );
    h.write(pass1.as_bytes());
    // The traversal: `bvh` and `rayquery` agree to FLIP 0.005, not bit for bit, so a result
    // of one is never loaded by a render with the other (same settings, same bits).
    h.write(accel.name().as_bytes());
    h.finish()
}

fn push_section(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    out.extend_from_slice(bytes);
}

fn encode(result: &Pass1Result) -> Vec<u8> {
    let mut payload = Vec::new();
    push_section(&mut payload, bytemuck::cast_slice(&result.sources));
    push_section(&mut payload, bytemuck::cast_slice(&result.indirect));
    push_section(&mut payload, bytemuck::cast_slice(&result.sample_radiosity));
    push_section(&mut payload, bytemuck::cast_slice(&result.face_shot));
    push_section(&mut payload, bytemuck::cast_slice(&result.face_unshot));
    push_section(&mut payload, bytemuck::cast_slice(&result.patches.grids));
    push_section(&mut payload, bytemuck::cast_slice(&result.patches.areas));
    push_section(&mut payload, bytemuck::cast_slice(&result.patch_indirect));
    push_section(&mut payload, bytemuck::cast_slice(&result.patch_model));
    push_section(&mut payload, bytemuck::bytes_of(&result.caustics.grid));
    push_section(&mut payload, bytemuck::cast_slice(&result.caustics.cells));
    push_section(&mut payload, bytemuck::cast_slice(&result.caustics.photons));
    // The report is small and for people: TOML keeps it readable in a hex dump too.
    let report = toml::to_string(&result.report).unwrap_or_default();
    push_section(&mut payload, report.as_bytes());
    payload
}

struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.0.len() < n {
            return None;
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Some(a)
    }

    fn u64(&mut self) -> Option<u64> {
        self.take(8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }

    fn section<T: bytemuck::Pod>(&mut self) -> Option<Vec<T>> {
        let len = self.u64()? as usize;
        let bytes = self.take(len)?;
        if !len.is_multiple_of(std::mem::size_of::<T>()) {
            return None;
        }
        Some(bytemuck::pod_collect_to_vec(bytes))
    }
}

fn decode(payload: &[u8]) -> Option<Pass1Result> {
    let mut r = Reader(payload);
    let sources: Vec<GpuSource> = r.section()?;
    let indirect: Vec<GpuFaceIndirect> = r.section()?;
    let sample_radiosity: Vec<[f32; 4]> = r.section()?;
    let face_shot: Vec<[f32; 4]> = r.section()?;
    let face_unshot: Vec<[[f32; 4]; 2]> = r.section()?;
    let grids: Vec<GpuFacePatches> = r.section()?;
    let areas: Vec<f32> = r.section()?;
    let patch_indirect: Vec<GpuPatchIndirect> = r.section()?;
    let patch_model: Vec<GpuPatchModel> = r.section()?;
    let grid: Vec<GpuCausticGrid> = r.section()?;
    let cells: Vec<GpuCausticCell> = r.section()?;
    let photons: Vec<GpuCausticPhoton> = r.section()?;
    let caustics = CausticMap { grid: *grid.first()?, cells, photons };
    let report_bytes: Vec<u8> = r.section()?;
    let report: EnergyReport = toml::from_str(std::str::from_utf8(&report_bytes).ok()?).ok()?;
    if !r.0.is_empty() {
        return None;
    }
    Some(Pass1Result {
        sources,
        indirect,
        sample_radiosity,
        face_shot,
        face_unshot,
        patches: super::patches::PatchLayout { grids, areas },
        patch_indirect,
        patch_model,
        caustics,
        report,
    })
}

/// The default cache file of a key: `pass1-KEY.rrcache` in the user's cache folder
/// (`$RADIORAY_CACHE_DIR`, `$XDG_CACHE_HOME/radioray` or `~/.cache/radioray`). The key is
/// a hash of the scene's content and the pass-1 settings, so a moved or renamed scene
/// finds its cache, and two scenes never share one.
pub fn default_path(key: u64) -> Option<PathBuf> {
    crate::cache_dir::user_cache_dir().map(|dir| dir.join(format!("pass1-{key:016x}.rrcache")))
}

/// Whether `path` may be written as a cache: missing, empty, or a radioray cache already.
/// Anything else (a scene, an image, a folder) is the user's file and is refused, with
/// the reason, before any work is done.
pub fn check_overwritable(path: &Path) -> Result<(), String> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        // Missing, or not reachable (a folder on the way is a file, no permission): no
        // file of the user's is there to lose; reading and writing it then fail with a warning.
        Err(_) => return Ok(()),
    };
    if meta.is_dir() {
        return Err(format!("{}: the cache path is a directory; give a file", path.display()));
    }
    if meta.len() == 0 {
        return Ok(());
    }
    let mut head = [0u8; 8];
    let read = std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head));
    if read.is_err() || &head != MAGIC {
        return Err(format!(
            "{}: exists and is not a radioray pass-1 cache (it does not start with the RRPASS1 header); \
             refusing to overwrite it: give another --cache file, or --no-cache",
            path.display()
        ));
    }
    Ok(())
}

/// Writes the cache through a temporary file in the same folder and a rename, so a
/// concurrent reader never sees half a file, and a failed write leaves the old one. The
/// temporary file is new (`create_new`): an existing file of that name is never touched.
pub fn save(path: &Path, key: u64, result: &Pass1Result) -> std::io::Result<()> {
    check_overwritable(path).map_err(std::io::Error::other)?;
    let payload = encode(result);
    let mut checksum = Fnv1a::default();
    checksum.write(&payload);
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum.finish().to_le_bytes());
    out.extend_from_slice(&payload);
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "cache".into());
    let tmp = path.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| f.write_all(&out).and_then(|_| f.sync_all()));
    if let Err(e) = written {
        // Only our own temporary file is removed: create_new failed if it was not ours.
        if e.kind() != std::io::ErrorKind::AlreadyExists {
            let _ = std::fs::remove_file(&tmp);
        }
        return Err(e);
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[derive(Debug)]
pub enum Loaded {
    Hit(Box<Pass1Result>),
    /// No cache file yet.
    Missing,
    /// A file that must not be used, and why (for the one-line warning).
    Stale(String),
}

/// Reads the cache if it holds a valid result for `key`.
pub fn load(path: &Path, key: u64) -> Loaded {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Loaded::Missing,
        Err(e) => return Loaded::Stale(format!("cannot read it ({e})")),
    };
    let mut r = Reader(&bytes);
    if r.take(8) != Some(MAGIC.as_slice()) {
        return Loaded::Stale("not a radioray pass-1 cache".into());
    }
    let version = r.take(4).map(|b| u32::from_le_bytes(b.try_into().unwrap_or([0; 4])));
    if version != Some(FORMAT_VERSION) {
        return Loaded::Stale(format!("format version {version:?}, this radioray writes {FORMAT_VERSION}"));
    }
    if r.u64() != Some(key) {
        return Loaded::Stale("made for another scene or other pass-1 settings".into());
    }
    let (Some(len), Some(sum)) = (r.u64(), r.u64()) else { return Loaded::Stale("truncated header".into()) };
    if r.0.len() as u64 != len {
        return Loaded::Stale(format!("truncated or padded: payload of {} bytes, header says {len}", r.0.len()));
    }
    let mut checksum = Fnv1a::default();
    checksum.write(r.0);
    if checksum.finish() != sum {
        return Loaded::Stale("checksum mismatch (corrupted)".into());
    }
    match decode(r.0) {
        Some(result) => Loaded::Hit(Box::new(result)),
        None => Loaded::Stale("payload does not decode".into()),
    }
}
