//! The native scene format (TOML; `README.md` is its reference).
//!
//! Three steps, each with the error messages it is best placed to give:
//! 1. parse the text as a TOML table: syntax errors, with line and column;
//! 2. `keys::check` every section: unknown or missing keys, naming the object and
//!    suggesting the key that was probably meant;
//! 3. deserialize into the raw structs below (serde): wrong types, with line and column;
//!    then convert to `model::Scene` (material names become indices) and `validate`.

use std::collections::BTreeMap;
use std::path::Path;

use glam::Vec3;
use serde::Deserialize;
use toml::{Table, Value};

use super::include::{self, Include};
use super::keys;
use super::model::{Camera, FormFactorEstimator, Material, Object, PointLight, RenderSettings, Scene, Shape, View};
use super::validate::validate;
use crate::error::{Error, Result};

/// Reads and parses a scene file, with the warnings of the glTF files it includes; the
/// path (as given) names the file in messages.
pub fn load_native(path: &Path) -> Result<(Scene, Vec<String>)> {
    let origin = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| Error::file(&origin, format!("cannot read the scene file: {e}")))?;
    parse_scene_reporting(&text, &origin)
}

/// Parses and validates a scene given as TOML text; `origin` names it in messages (and
/// its folder is where `[[include]]` files are looked for). Warnings of included glTF
/// files go to stderr.
pub fn parse_scene(text: &str, origin: &str) -> Result<Scene> {
    let (scene, warnings) = parse_scene_reporting(text, origin)?;
    for w in warnings {
        eprintln!("radioray: warning: {w}");
    }
    Ok(scene)
}

/// `parse_scene`, returning the included files' warnings instead of printing them.
pub fn parse_scene_reporting(text: &str, origin: &str) -> Result<(Scene, Vec<String>)> {
    // toml's error Display starts with "TOML parse error at line L, column C".
    let table: Table = text.parse().map_err(|e| Error::file(origin, e))?;
    check_keys(&table, origin)?;
    // Parsing again (instead of converting `table`) keeps the spans, so type errors
    // also get a line and column. Scene files are small.
    let raw: RawScene = toml::from_str(text).map_err(|e| Error::file(origin, e))?;
    let includes: Vec<Include> = raw.include.iter().map(RawInclude::to_include).collect();
    let mut scene = convert(raw, origin)?;
    let warnings = include::append(&mut scene, &includes, origin)?;
    validate(&scene)?;
    Ok((scene, warnings))
}

/// `[x, y, z]`; serde's float visitors accept TOML integers too, so `[278, 273, -800]` works.
type V3 = [f32; 3];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    camera: RawCamera,
    #[serde(default)]
    cameras: Vec<RawNamedCamera>,
    #[serde(default)]
    render: RawRender,
    #[serde(default)]
    materials: BTreeMap<String, RawMaterial>,
    #[serde(default)]
    objects: Vec<RawObject>,
    #[serde(default)]
    point_lights: Vec<RawPointLight>,
    #[serde(default)]
    include: Vec<RawInclude>,
}

/// One `[[include]]` entry (`include.rs`): a glTF file and where to place it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInclude {
    file: String,
    translate: Option<V3>,
    rotate_y_deg: Option<f32>,
    scale: Option<f32>,
}

impl RawInclude {
    fn to_include(&self) -> Include {
        Include {
            file: self.file.clone(),
            translate: self.translate.map_or(Vec3::ZERO, Vec3::from),
            rotate_y_deg: self.rotate_y_deg.unwrap_or(0.0),
            scale: self.scale.unwrap_or(1.0),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    eye: V3,
    target: V3,
    up: V3,
    fov_y_deg: f32,
    width: u32,
    height: u32,
}

/// A `[[cameras]]` entry: a named view.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNamedCamera {
    name: String,
    eye: V3,
    target: V3,
    up: V3,
    fov_y_deg: f32,
    width: u32,
    height: u32,
}

/// Every setting is optional; a missing one takes `RenderSettings::default()`'s value.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRender {
    spp: Option<u32>,
    max_depth: Option<u32>,
    seed: Option<u32>,
    form_factor: Option<FormFactorEstimator>,
    shadow_rays: Option<u32>,
    exposure: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    #[serde(default)]
    diffuse: V3,
    #[serde(default)]
    emission: V3,
    #[serde(default)]
    mirror: V3,
    #[serde(default)]
    transmission: V3,
    #[serde(default = "default_ior")]
    ior: f32,
}

fn default_ior() -> f32 {
    1.5
}

/// One `[[objects]]` entry, flat: every shape key is optional here, and which keys a
/// type takes and needs is `keys::OBJECT_TYPES`, checked before serde runs.
///
/// Not an internally tagged enum (`#[serde(tag = "type")]`) with the common keys
/// `flatten`ed in: that combination does reject unknown keys, but serde buffers the
/// table to find the tag, and a type error (`radius = "big"`) then points at the
/// `[[objects]]` line instead of the value. A flat struct keeps the exact line and column.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    #[serde(rename = "type")]
    kind: Kind,
    material: String,
    name: Option<String>,
    source: Option<bool>,
    origin: Option<V3>,
    edge_u: Option<V3>,
    edge_v: Option<V3>,
    vertices: Option<Vec<V3>>,
    triangles: Option<Vec<[u32; 3]>>,
    center: Option<V3>,
    radius: Option<f32>,
    clip_normal: Option<V3>,
    clip_offset: Option<f32>,
    base: Option<V3>,
    top: Option<V3>,
    caps: Option<bool>,
    min: Option<V3>,
    max: Option<V3>,
    rotate_y_deg: Option<f32>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Quad,
    Polygon,
    Mesh,
    Sphere,
    Cylinder,
    Box,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Quad => "quad",
            Kind::Polygon => "polygon",
            Kind::Mesh => "mesh",
            Kind::Sphere => "sphere",
            Kind::Cylinder => "cylinder",
            Kind::Box => "box",
        }
    }
}

/// A key the object's type needs. `check_keys` has already made sure it is there, so
/// this fails only if `keys::OBJECT_TYPES` and `RawObject::shape` disagree.
fn need<T>(value: Option<T>, key: &str) -> std::result::Result<T, String> {
    value.ok_or_else(|| format!("missing key '{key}'"))
}

impl RawObject {
    fn shape(self) -> std::result::Result<Shape, String> {
        let v3 = |v: Option<V3>, key| need(v, key).map(Vec3::from);
        let list = |v: Option<Vec<V3>>| need(v, "vertices").map(|l| l.into_iter().map(Vec3::from).collect());
        Ok(match self.kind {
            Kind::Quad => Shape::Quad {
                origin: v3(self.origin, "origin")?,
                edge_u: v3(self.edge_u, "edge_u")?,
                edge_v: v3(self.edge_v, "edge_v")?,
            },
            Kind::Polygon => Shape::Polygon { vertices: list(self.vertices)? },
            Kind::Mesh => Shape::Mesh {
                vertices: list(self.vertices)?,
                triangles: need(self.triangles, "triangles")?,
                uvs: vec![],
            },
            Kind::Sphere => match self.clip_normal {
                None if self.clip_offset.is_some() => return Err("clip_offset needs clip_normal".into()),
                None => Shape::Sphere { center: v3(self.center, "center")?, radius: need(self.radius, "radius")? },
                Some(n) => Shape::ClippedSphere {
                    center: v3(self.center, "center")?,
                    radius: need(self.radius, "radius")?,
                    clip_normal: Vec3::from(n),
                    clip_offset: self.clip_offset.unwrap_or(0.0),
                },
            },
            Kind::Cylinder => Shape::Cylinder {
                base: v3(self.base, "base")?,
                top: v3(self.top, "top")?,
                radius: need(self.radius, "radius")?,
                caps: self.caps.unwrap_or(true),
            },
            Kind::Box => Shape::Box {
                min: v3(self.min, "min")?,
                max: v3(self.max, "max")?,
                rotate_y_deg: self.rotate_y_deg.unwrap_or(0.0),
            },
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPointLight {
    name: Option<String>,
    position: V3,
    intensity: V3,
}

/// The name of an unnamed entry: "sphere #3" is the third `[[objects]]` entry
/// (counting from 1, as a reader of the file counts).
fn default_name(kind: &str, index: usize) -> String {
    format!("{kind} #{}", index + 1)
}

/// Step 2: key names, section by section. Sections of the wrong TOML type are left
/// to serde, which reports them with a line and column.
fn check_keys(table: &Table, file: &str) -> Result<()> {
    keys::check_with(table, &keys::TOP, &[], keys::TOP_EXTRA_OPTIONAL, &|m| Error::file(file, m))?;
    if let Some(Value::Table(t)) = table.get("camera") {
        keys::check(t, &keys::CAMERA, &|m| Error::file(file, format!("camera: {m}")))?;
    }
    for (i, t) in tables(table.get("cameras")) {
        let name = match t.get("name").and_then(Value::as_str) {
            Some(n) => format!("view '{n}'"),
            None => format!("[[cameras]] #{}", i + 1),
        };
        keys::check(t, &keys::NAMED_CAMERA, &|m| Error::file(file, format!("{name}: {m}")))?;
    }
    if let Some(Value::Table(t)) = table.get("render") {
        keys::check(t, &keys::RENDER, &|m| Error::file(file, format!("render settings: {m}")))?;
    }
    if let Some(Value::Table(materials)) = table.get("materials") {
        for (name, value) in materials {
            if let Value::Table(t) = value {
                let fail = |m| Error::file(file, format!("material '{name}': {m}"));
                keys::check(t, &keys::MATERIAL, &fail)?;
            }
        }
    }
    for (i, t) in tables(table.get("objects")) {
        let kind = t.get("type").and_then(Value::as_str).unwrap_or("object");
        let name = entry_name(t, kind, i);
        let fail = |m| Error::object(file, &name, m);
        let shape_keys = keys::object_type(t.get("type")).map_err(fail)?;
        keys::check_with(t, shape_keys, keys::OBJECT_COMMON_REQUIRED, keys::OBJECT_COMMON_OPTIONAL, &fail)?;
    }
    for (i, t) in tables(table.get("include")) {
        let name = match t.get("file").and_then(Value::as_str) {
            Some(f) => format!("include #{} ('{f}')", i + 1),
            None => format!("include #{}", i + 1),
        };
        keys::check(t, &keys::INCLUDE, &|m| Error::file(file, format!("{name}: {m}")))?;
    }
    for (i, t) in tables(table.get("point_lights")) {
        let name = entry_name(t, "point light", i);
        keys::check(t, &keys::POINT_LIGHT, &|m| Error::file(file, format!("point light '{name}': {m}")))?;
    }
    Ok(())
}

/// The tables of an array of tables, with their indices (nothing if it is not one).
fn tables(value: Option<&Value>) -> impl Iterator<Item = (usize, &Table)> {
    let items = value.and_then(Value::as_array).map(Vec::as_slice).unwrap_or_default();
    items.iter().enumerate().filter_map(|(i, v)| v.as_table().map(|t| (i, t)))
}

fn entry_name(t: &Table, kind: &str, index: usize) -> String {
    match t.get("name").and_then(Value::as_str) {
        Some(name) => name.to_string(),
        None => default_name(kind, index),
    }
}

/// Step 3, after serde: raw structs to the model. Material names become indices.
fn convert(raw: RawScene, file: &str) -> Result<Scene> {
    let materials: Vec<Material> = raw
        .materials
        .into_iter()
        .map(|(name, m)| Material {
            name,
            diffuse: m.diffuse.into(),
            emission: m.emission.into(),
            mirror: m.mirror.into(),
            transmission: m.transmission.into(),
            ior: m.ior,
            texture: None,
        })
        .collect();

    let mut objects = Vec::with_capacity(raw.objects.len());
    for (i, o) in raw.objects.into_iter().enumerate() {
        let name = o.name.clone().unwrap_or_else(|| default_name(o.kind.name(), i));
        let material = materials
            .iter()
            .position(|m| m.name == o.material)
            .ok_or_else(|| Error::object(file, &name, unknown_material(&o.material, &materials)))?;
        let source = o.source;
        let shape = o.shape().map_err(|m| Error::object(file, &name, m))?;
        objects.push(Object { name, material, shape, source });
    }

    let point_lights = raw
        .point_lights
        .into_iter()
        .enumerate()
        .map(|(i, l)| PointLight {
            name: l.name.unwrap_or_else(|| default_name("point light", i)),
            position: l.position.into(),
            intensity: l.intensity.into(),
        })
        .collect();

    let c = raw.camera;
    let camera = Camera {
        eye: c.eye.into(),
        target: c.target.into(),
        up: c.up.into(),
        fov_y_deg: c.fov_y_deg,
        width: c.width,
        height: c.height,
    };
    // View 0 is [camera]; the [[cameras]] follow in file order.
    let views = if raw.cameras.is_empty() {
        vec![]
    } else {
        std::iter::once(View { name: "camera".into(), camera: camera.clone() })
            .chain(raw.cameras.into_iter().map(|c| View {
                name: c.name,
                camera: Camera {
                    eye: c.eye.into(),
                    target: c.target.into(),
                    up: c.up.into(),
                    fov_y_deg: c.fov_y_deg,
                    width: c.width,
                    height: c.height,
                },
            }))
            .collect()
    };

    let d = RenderSettings::default();
    let r = raw.render;
    let settings = RenderSettings {
        spp: r.spp.unwrap_or(d.spp),
        max_depth: r.max_depth.unwrap_or(d.max_depth),
        seed: r.seed.unwrap_or(d.seed),
        form_factor: r.form_factor.unwrap_or(d.form_factor),
        shadow_rays: r.shadow_rays.unwrap_or(d.shadow_rays),
        exposure: r.exposure.unwrap_or(d.exposure),
        ..d
    };

    Ok(Scene { origin: file.to_string(), camera, materials, objects, point_lights, textures: vec![], views, settings })
}

fn unknown_material(name: &str, materials: &[Material]) -> String {
    if materials.is_empty() {
        return format!("unknown material '{name}': the file defines no materials (add a [materials.{name}] table)");
    }
    let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    format!("unknown material '{name}'{}; known materials: {}", keys::did_you_mean(name, &known), known.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serde backstop on its own (without `check_keys`): unknown keys are rejected,
    /// integers read as floats, and a type error points at the value's line.
    #[test]
    fn serde_backstop() {
        let ok = "material = 'm'\ntype = 'sphere'\ncenter = [0, 0, 0]\nradius = 1\n";
        let obj: RawObject = toml::from_str(ok).expect("integers parse as floats");
        assert!(matches!(obj.shape(), Ok(Shape::Sphere { radius: 1.0, .. })));

        let err = toml::from_str::<RawObject>(&format!("{ok}radus = 2\n")).err().expect("unknown key accepted");
        assert!(err.to_string().contains("radus"), "{err}");

        let err = toml::from_str::<RawObject>(&ok.replace("radius = 1", "radius = 'big'"))
            .err()
            .expect("a string radius accepted");
        assert!(err.to_string().contains("line 4"), "{err}");
    }

    #[test]
    fn defaults() {
        let m: RawMaterial = toml::from_str("").expect("all material keys are optional");
        assert_eq!(m.ior, 1.5);
        assert_eq!(m.diffuse, [0.0; 3]);
        let c: RawObject =
            toml::from_str("type = 'cylinder'\nmaterial = 'm'\nbase = [0,0,0]\ntop = [0,1,0]\nradius = 1")
                .expect("caps is optional");
        assert!(matches!(c.shape(), Ok(Shape::Cylinder { caps: true, .. })));
    }
}
