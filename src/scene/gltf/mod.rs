//! glTF 2.0 import (`.gltf` with embedded or external buffers, `.glb`): the default
//! scene's node hierarchy, meshes, materials, base colour textures, perspective cameras
//! and KHR_lights_punctual lights, mapped onto `model::Scene` by the rules in the README
//! ("glTF 2.0 import") and validated like any scene. What the method cannot represent is
//! approximated by a stated rule and reported once per kind in the returned warnings.
//!
//! Every fault in the file is an `Error::Input` naming the file, the mesh or node, and the
//! fault; nothing read from the file can panic the importer.

mod accessor;
mod buffers;
mod camera;
mod extras;
mod glb;
mod lights;
mod material;
mod mesh;
mod nodes;
mod texture;
mod warnings;

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use super::model::{RenderSettings, Scene};
use super::validate::validate;
use crate::error::{Error, Result};
use warnings::Warnings;

pub use camera::{FRAMING_FOV_DEG, HEIGHT as CAMERA_HEIGHT};
pub use lights::LUMENS_PER_WATT;
pub use material::DEFAULT_GREY;

/// How to import a glTF file.
#[derive(Clone, Debug, Default)]
pub struct GltfOptions {
    /// The camera to view from, by the camera's name or its node's (`--camera NAME`);
    /// `None`: the first perspective camera in the scene.
    pub camera: Option<String>,
}

/// The parsed file and its buffers, which the mesh and texture readers index into.
struct Source<'a> {
    /// The folder relative URIs start from.
    dir: PathBuf,
    doc: gltf::Document,
    buffers: Vec<Cow<'a, [u8]>>,
}

/// Whether `path` names a glTF file (by its extension, case-insensitive).
pub fn is_gltf_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// What the importer reads, for the message refusing a file that requires more.
const READABLE: &str = "radioray reads core glTF 2.0 plus KHR_lights_punctual, KHR_materials_transmission, \
                        KHR_materials_ior and KHR_materials_emissive_strength";

/// Reads a `.gltf` or `.glb` file into a validated scene, with the importer's warnings
/// (each kind once). The path, as given, names the file in messages.
pub fn load_gltf(path: &Path, options: &GltfOptions) -> Result<(Scene, Vec<String>)> {
    load(path, options, View::Needed)
}

/// `load_gltf` for a model placed into another scene (`[[include]]`): its camera is not
/// used, so the camera choice gives no warnings.
pub(crate) fn load_gltf_model(path: &Path) -> Result<(Scene, Vec<String>)> {
    load(path, &GltfOptions::default(), View::Unused)
}

#[derive(Clone, Copy, PartialEq)]
enum View {
    Needed,
    Unused,
}

fn load(path: &Path, options: &GltfOptions, view: View) -> Result<(Scene, Vec<String>)> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::file(&file, format!("cannot read the glTF file: {e}")))?;
    let dir = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
    parse(&bytes, &file, &dir, options, view)
}

/// `load_gltf` of a file's bytes already in memory (`origin` names it in messages; `dir`
/// is where its relative URIs start): what the fuzzer (examples/fuzz_gltf.rs) drives.
pub fn parse_gltf(bytes: &[u8], origin: &str, dir: &Path, options: &GltfOptions) -> Result<(Scene, Vec<String>)> {
    parse(bytes, origin, dir, options, View::Needed)
}

fn parse(bytes: &[u8], file: &str, dir: &Path, options: &GltfOptions, view: View) -> Result<(Scene, Vec<String>)> {
    let file = file.to_string();
    let fail = |m: String| Error::file(&file, m);
    let (json, bin) = if glb::is_glb(bytes) {
        let g = glb::split(bytes).map_err(fail)?;
        (g.json, g.bin)
    } else {
        (bytes, None)
    };
    let parsed =
        gltf::Gltf::from_slice_without_validation(json).map_err(|e| fail(format!("not a glTF 2.0 file: {e}")))?;
    let root = parsed.document.into_json();
    // An extension that changes what the data means (Draco, meshopt, KTX2 textures): a
    // file requiring one is refused rather than misread.
    let enabled = gltf::json::extensions::ENABLED_EXTENSIONS;
    if let Some(ext) = root.extensions_required.iter().find(|e| !enabled.contains(&e.as_str())) {
        return Err(fail(format!("the file requires the extension {ext}, which radioray cannot read ({READABLE})")));
    }
    // gltf's validation checks every index between objects (accessor → view → buffer,
    // node → mesh, ...), so the readers below can follow them without checks.
    position_accessors_exist(&root).map_err(fail)?;
    let doc = gltf::Document::from_json(root).map_err(|e| fail(e.to_string().trim_end_matches(';').to_string()))?;
    let buffers = buffers::load(&doc, dir, bin).map_err(fail)?;
    let src = Source { dir: dir.to_path_buf(), doc, buffers };
    let (scene, warnings) = import(&src, options, view, &file).map_err(fail)?;
    validate(&scene)?;
    Ok((scene, warnings))
}

/// gltf-json 1.4's validation indexes `accessors` with a primitive's POSITION accessor
/// before it checks that index, and panics on one out of range (found by the fuzzer): the
/// index is checked here first.
fn position_accessors_exist(root: &gltf::json::Root) -> std::result::Result<(), String> {
    let positions = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(a) = primitive.attributes.get(&positions).filter(|a| a.value() >= root.accessors.len()) {
                return Err(format!(
                    "invalid glTF: meshes[{m}].primitives[{p}].attributes.POSITION: accessor {} is out of range (the file has {} accessors)",
                    a.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

static ANIMATED: warnings::Kind =
    warnings::Kind { what: "animations", then: "ignored: the nodes' stored transforms are imported" };

fn import(
    src: &Source,
    options: &GltfOptions,
    view: View,
    file: &str,
) -> std::result::Result<(Scene, Vec<String>), String> {
    let mut w = Warnings::default();
    let placed = nodes::flatten(&src.doc, &mut w)?;
    let mut materials = material::Materials::default();
    let mut objects = Vec::new();
    for p in &placed {
        if let Some(m) = p.node.mesh() {
            objects.extend(mesh::objects(src, p, &m, &mut materials, &mut w)?);
        }
    }
    if objects.is_empty() {
        return Err("the imported scene has no triangle meshes (radioray needs at least one surface)".into());
    }
    let mut camera_warnings = Warnings::default();
    let camera = camera::choose(&src.doc, &placed, options.camera.as_deref(), &objects, &mut camera_warnings)?;
    if view == View::Needed {
        w.extend(camera_warnings);
    }
    let point_lights = lights::point_lights(&placed, &mut w)?;
    if src.doc.animations().len() > 0 {
        w.note(&ANIMATED);
    }
    let scene = Scene {
        origin: file.to_string(),
        camera,
        materials: materials.list,
        objects,
        point_lights,
        textures: materials.textures,
        views: vec![],
        settings: RenderSettings::default(),
    };
    Ok((scene, w.finish(file)))
}
