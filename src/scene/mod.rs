//! Scene description: the validated model, the native TOML format, glTF 2.0 import and
//! the built-in Cornell box.

pub mod cornell;
pub mod gltf;
mod include;
mod keys;
pub mod model;
pub mod native;
pub mod recentre;
pub mod validate;
pub mod views;

use std::path::Path;

pub use self::gltf::{is_gltf_path, load_gltf, parse_gltf, GltfOptions};
pub use cornell::cornell_box;
pub use model::*;
pub use native::{parse_scene, parse_scene_reporting};
pub use validate::validate;

use crate::error::Result;

/// Reads a scene file: `.gltf` / `.glb` through the glTF importer (default options),
/// anything else as the native TOML format. Importer warnings (each kind once) are
/// printed to stderr; `load_scene_reporting` returns them instead.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let (scene, warnings) = load_scene_reporting(path)?;
    for w in warnings {
        eprintln!("radioray: warning: {w}");
    }
    Ok(scene)
}

/// `load_scene` without printing: the scene and the warnings.
pub fn load_scene_reporting(path: &Path) -> Result<(Scene, Vec<String>)> {
    if is_gltf_path(path) {
        load_gltf(path, &GltfOptions::default())
    } else {
        native::load_native(path)
    }
}
