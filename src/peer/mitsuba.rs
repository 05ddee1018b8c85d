//! The validated scene as a Mitsuba 3 scene: `scene.xml` plus the PLY meshes and EXR
//! textures it names, in one folder (`radioray export-mitsuba SCENE -o DIR`).
//!
//! radioray's conventions (README "Conventions") in Mitsuba's terms:
//! - **Camera**: `perspective` with `fov_axis = "y"` and the full vertical field of view,
//!   `lookat` from eye to target with the scene's up (Mitsuba's image right is
//!   `(target − eye) × up`, as ours; pixel (0, 0) is the top-left in both), a `box`
//!   reconstruction filter (each sample counts only in its own pixel, like our jittered
//!   samples), `hdrfilm` in linear float RGB. No environment emitter: the background is black.
//! - **Surfaces reflect on both sides**: every diffuse and mirror lobe is wrapped in
//!   `twosided` (Mitsuba's are one-sided); the smooth `dielectric` is two-sided already,
//!   with `int_ior` = the material's ior (inside is the back side) and `ext_ior` = 1, and the
//!   transmission weight k_t scales both its `specular_reflectance` and its
//!   `specular_transmittance`. A mirror is a smooth `conductor` with `material = "none"`
//!   (no Fresnel) and `specular_reflectance` k_s.
//! - **Mixed materials** (more than one of diffuse, mirror, transmission): the sum of the
//!   lobes, each with its own reflectance, through `radioray_lobes` (a BSDF registered by
//!   `ci/mitsuba/radioray_mitsuba.py`; the scripts load it before the scene). Mitsuba 3.9's
//!   `blendbsdf` is biased when a diffuse lobe is blended with a delta lobe (see that file),
//!   so it is not used. Lobe i is sampled with probability ∝ the luminance of its weight, as
//!   our path tracer chooses.
//! - **Emitters** are `area` emitters (one-sided: they emit on the side of the shape's
//!   normal) with `radiance` L_e, on shapes whose Mitsuba normal is our front: a quad's
//!   `rectangle` has normal edge_u × edge_v, a mesh triangle (a, b, c) keeps its vertex order
//!   ((b − a) × (c − a) is Mitsuba's face normal too), a polygon is fanned from its first
//!   vertex in its counter-clockwise order. Planar emitters are moved 10⁻⁵ of the scene's
//!   size along their front normal: radioray lets an emitter win a tie with a coplanar
//!   surface (a light flush with a ceiling), Mitsuba would z-fight.
//! - **Point lights** are `point` emitters whose `intensity` is our radiant intensity I (W/sr).
//! - **Shapes stay analytic** where Mitsuba has the primitive: `sphere`; the open `cylinder`
//!   (Mitsuba's is open too) with its caps as `disk`s; quads and box faces as `rectangle`s
//!   (to_world maps [−1, 1]² onto the parallelogram; Mitsuba's area is |u × v|, right for a
//!   skewed one). Meshes and polygons are PLY meshes with `face_normals = true` (flat, as ours).
//!   The **clipped sphere has no Mitsuba primitive**: it is exported as a tessellation
//!   (1° steps, vertex normals of the exact sphere, rim exactly at the cut), with a warning.
//! - **Base-colour textures**: per texel, the sRGB code decoded exactly as
//!   `shaders/common/texture.glsl` does and multiplied by the material's diffuse factor,
//!   stored as a linear float EXR and read by `bitmap` with `raw = true`,
//!   `filter_type = "bilinear"`, `wrap_mode = "repeat"`: Mitsuba then interpolates the same
//!   linear values between the same texel centres as our shader. Texture coordinates go to
//!   the PLY as `u`, `v` unchanged (both take (0, 0) as the texture's top-left corner).
//!   Only meshes with texture coordinates use the texture, as in the renderer.
//! - **Integrator**: `path` with `max_depth = -1` and `rr_depth = 5`, as our path tracer
//!   (unbounded depth, Russian roulette after depth 5); [`ExportOptions::max_depth`]
//!   (`export-mitsuba --mitsuba-max-depth N`) bounds it, for a scene whose unbounded paths Mitsuba
//!   gets wrong (`scenes/stress/glass_tir.toml`: trapped paths leak by float drift).
//! - A scene far from the origin is first moved to it exactly (`scene::recentre`), as the
//!   renderer does, so Mitsuba's float precision sees what ours does.

use std::path::Path;

use glam::{DVec3, Vec3};

use super::ply::PlyMesh;
use super::xml::Element;
use crate::error::{Error, Result};
use crate::scene::{recentre, Material, Scene, Shape};

/// The file the scene is written to inside the export folder.
pub const SCENE_FILE: &str = "scene.xml";

/// How far planar emitters move along their front normal, as a fraction of the scene's size.
pub const EMITTER_NUDGE: f64 = 1e-5;

/// Angular step of the clipped sphere's tessellation, in degrees.
pub const CLIPPED_SPHERE_STEP_DEG: f64 = 1.0;

/// Luminance weights of the lobe choice (as shaders/path_reference.comp).
const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// An exported scene before it is written: the XML tree and the files beside it.
#[derive(Clone, Debug)]
pub struct Export {
    pub xml: Element,
    /// (path relative to the folder, bytes), e.g. `meshes/o3.ply`.
    pub files: Vec<(String, Vec<u8>)>,
    /// One line per approximation, naming the objects.
    pub warnings: Vec<String>,
}

fn num(v: f64) -> String {
    // Shortest text that reads back as the same f64; Mitsuba parses it into its float.
    let s = format!("{v}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// An f32 as its shortest text (reads back as the same f32).
fn num32(v: f32) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v}")
    }
}

fn vec_text(v: Vec3) -> String {
    format!("{}, {}, {}", num32(v.x), num32(v.y), num32(v.z))
}

fn float(name: &str, v: f64) -> Element {
    Element::new("float").attr("name", name).attr("value", num(v))
}

fn float32(name: &str, v: f32) -> Element {
    Element::new("float").attr("name", name).attr("value", num32(v))
}

fn integer(name: &str, v: i64) -> Element {
    Element::new("integer").attr("name", name).attr("value", v.to_string())
}

fn string(name: &str, v: &str) -> Element {
    Element::new("string").attr("name", name).attr("value", v)
}

fn boolean(name: &str, v: bool) -> Element {
    Element::new("boolean").attr("name", name).attr("value", if v { "true" } else { "false" })
}

fn rgb(name: &str, v: Vec3) -> Element {
    Element::new("rgb").attr("name", name).attr("value", vec_text(v))
}

fn point(name: &str, v: Vec3) -> Element {
    Element::new("point").attr("name", name).attr("x", num32(v.x)).attr("y", num32(v.y)).attr("z", num32(v.z))
}

/// `<transform name="to_world">` with the affine map whose columns are x, y, z and translation t.
fn to_world(x: DVec3, y: DVec3, z: DVec3, t: DVec3) -> Element {
    let rows = [[x.x, y.x, z.x, t.x], [x.y, y.y, z.y, t.y], [x.z, y.z, z.z, t.z], [0.0, 0.0, 0.0, 1.0]];
    let text: Vec<String> = rows.iter().flatten().map(|&v| num(v)).collect();
    Element::new("transform").attr("name", "to_world").child(Element::new("matrix").attr("value", text.join(" ")))
}

/// An identifier Mitsuba accepts: letters, digits, '_' and '-'.
fn id_part(name: &str) -> String {
    let s: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    s.chars().take(48).collect()
}

/// The sRGB decode of an 8-bit code, as `srgb_to_linear` in shaders/common/texture.glsl.
pub fn srgb_to_linear(code: u8) -> f32 {
    let c = code as f32 / 255.0;
    if c > 0.04045 {
        ((c + 0.055) / 1.055).powf(2.4)
    } else {
        c / 12.92
    }
}

/// Mitsuba's BSDF for a material: the lobes it has, summed (see the module comment).
/// `texture` is the file of the baked diffuse texture, for textured meshes.
pub fn bsdf(material: &Material, texture: Option<&str>) -> Element {
    let twosided = |inner: Element| Element::new("bsdf").attr("type", "twosided").child(inner);
    let mut lobes: Vec<(f32, Element)> = Vec::new();
    if material.diffuse.max_element() > 0.0 || texture.is_some() {
        let reflectance = match texture {
            Some(file) => Element::new("texture").attr("type", "bitmap").attr("name", "reflectance").children([
                string("filename", file),
                boolean("raw", true),
                string("filter_type", "bilinear"),
                string("wrap_mode", "repeat"),
            ]),
            None => rgb("reflectance", material.diffuse),
        };
        lobes.push((
            material.diffuse.dot(LUMINANCE),
            twosided(Element::new("bsdf").attr("type", "diffuse").child(reflectance)),
        ));
    }
    if material.mirror.max_element() > 0.0 {
        lobes.push((
            material.mirror.dot(LUMINANCE),
            twosided(
                Element::new("bsdf")
                    .attr("type", "conductor")
                    .children([string("material", "none"), rgb("specular_reflectance", material.mirror)]),
            ),
        ));
    }
    if material.transmission.max_element() > 0.0 {
        lobes.push((
            material.transmission.dot(LUMINANCE),
            Element::new("bsdf").attr("type", "dielectric").children([
                float32("int_ior", material.ior),
                float("ext_ior", 1.0),
                rgb("specular_reflectance", material.transmission),
                rgb("specular_transmittance", material.transmission),
            ]),
        ));
    }
    match lobes.len() {
        // No lobe: black (an emitter that reflects nothing).
        0 => twosided(Element::new("bsdf").attr("type", "diffuse").child(rgb("reflectance", Vec3::ZERO))),
        1 => lobes.pop().map(|(_, e)| e).unwrap_or_else(|| Element::new("bsdf")),
        _ => {
            let mut sum = Element::new("bsdf").attr("type", "radioray_lobes");
            for (i, (weight, lobe)) in lobes.into_iter().enumerate() {
                sum = sum.child(lobe.attr("name", format!("lobe_{i}")));
                // A lobe with a weight has luminance > 0 (every luminance weight is > 0).
                sum = sum.child(float32(&format!("p_{i}"), weight.max(1e-6)));
            }
            sum
        }
    }
}

/// The triangles of the clipped sphere's kept part, (x − c)·n ≤ h, outward-facing, with
/// the exact sphere's normals at the vertices.
pub fn clipped_sphere_mesh(center: Vec3, radius: f32, n: Vec3, h: f32) -> PlyMesh {
    let (c, r, n) = (center.as_dvec3(), radius as f64, n.as_dvec3().normalize());
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    // Polar angle from the pole −n, up to the rim where −r cos α = h.
    let alpha_max = (-(h as f64) / r).clamp(-1.0, 1.0).acos();
    let step = CLIPPED_SPHERE_STEP_DEG.to_radians();
    let rings = ((alpha_max / step).ceil() as usize).max(1);
    let segments = (std::f64::consts::TAU / step).round() as usize;
    let mut mesh = PlyMesh::default();
    let vertex = |d: DVec3, mesh: &mut PlyMesh| {
        let p = c + r * d;
        mesh.positions.push(p.as_vec3().to_array());
        mesh.normals.push(d.as_vec3().to_array());
        (mesh.positions.len() - 1) as u32
    };
    let pole = vertex(-n, &mut mesh);
    for i in 1..=rings {
        let a = alpha_max * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            vertex(a.sin() * (phi.cos() * t + phi.sin() * b) - a.cos() * n, &mut mesh);
        }
    }
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    for j in 0..segments {
        mesh.triangles.push([pole, ring(1, j + 1), ring(1, j)]);
    }
    for i in 1..rings {
        for j in 0..segments {
            let (a, b2, c2, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j));
            mesh.triangles.push([a, b2, c2]);
            mesh.triangles.push([a, c2, d]);
        }
    }
    // Make every triangle face away from the centre (the winding above depends on t × b).
    for tri in &mut mesh.triangles {
        let [p, q, s] = tri.map(|i| DVec3::from(mesh.positions[i as usize].map(|v| v as f64)));
        if (q - p).cross(s - p).dot((p + q + s) / 3.0 - c) < 0.0 {
            tri.swap(1, 2);
        }
    }
    mesh
}

/// The scene's bounding box (objects, camera eye and point lights).
fn bounds(scene: &Scene) -> (Vec3, Vec3) {
    let mut lo = scene.camera.eye;
    let mut hi = scene.camera.eye;
    let mut add = |p: Vec3| {
        lo = lo.min(p);
        hi = hi.max(p);
    };
    for o in &scene.objects {
        match &o.shape {
            Shape::Quad { origin, edge_u, edge_v } => {
                for p in [*origin, *origin + *edge_u, *origin + *edge_v, *origin + *edge_u + *edge_v] {
                    add(p)
                }
            }
            Shape::Polygon { vertices } | Shape::Mesh { vertices, .. } => vertices.iter().for_each(|&p| add(p)),
            Shape::Sphere { center, radius } | Shape::ClippedSphere { center, radius, .. } => {
                add(*center - Vec3::splat(*radius));
                add(*center + Vec3::splat(*radius));
            }
            Shape::Cylinder { base, top, radius, .. } => {
                for p in [*base, *top] {
                    add(p - Vec3::splat(*radius));
                    add(p + Vec3::splat(*radius));
                }
            }
            Shape::Box { min, max, rotate_y_deg } => {
                for (corner, u, v) in crate::scene::box_faces(*min, *max, *rotate_y_deg) {
                    add(corner);
                    add(corner + u + v);
                }
            }
        }
    }
    for l in &scene.point_lights {
        add(l.position);
    }
    (lo, hi)
}

struct Exporter<'a> {
    scene: &'a Scene,
    /// Planar emitters move this far along their front normal.
    nudge: f64,
    files: Vec<(String, Vec<u8>)>,
    /// (material, textured) pairs whose BSDF is in the scene, in first-use order.
    bsdfs: Vec<(usize, bool)>,
    clipped: Vec<String>,
}

impl Exporter<'_> {
    fn bsdf_ref(&mut self, material: usize, textured: bool) -> Element {
        if !self.bsdfs.contains(&(material, textured)) {
            self.bsdfs.push((material, textured));
        }
        Element::new("ref").attr("id", bsdf_id(material, textured))
    }

    fn emitter(&self, material: usize) -> Option<Element> {
        let m = &self.scene.materials[material];
        m.is_emissive().then(|| Element::new("emitter").attr("type", "area").child(rgb("radiance", m.emission)))
    }

    fn is_emissive(&self, material: usize) -> bool {
        self.scene.materials[material].is_emissive()
    }

    /// A shape element with its BSDF and, for an emitter, its area emitter.
    fn shape(&mut self, kind: &str, id: String, material: usize, textured: bool, properties: Vec<Element>) -> Element {
        let mut e = Element::new("shape").attr("type", kind).attr("id", id).children(properties);
        e = e.child(self.bsdf_ref(material, textured));
        if let Some(emitter) = self.emitter(material) {
            e = e.child(emitter);
        }
        e
    }

    fn rectangle(&mut self, id: String, material: usize, origin: Vec3, u: Vec3, v: Vec3) -> Element {
        let (o, u, v) = (origin.as_dvec3(), u.as_dvec3(), v.as_dvec3());
        let n = u.cross(v).normalize();
        let shift = if self.is_emissive(material) { self.nudge * n } else { DVec3::ZERO };
        let transform = to_world(0.5 * u, 0.5 * v, n, o + 0.5 * (u + v) + shift);
        self.shape("rectangle", id, material, false, vec![transform])
    }

    fn disk(&mut self, id: String, material: usize, center: Vec3, normal: Vec3, r: f32) -> Element {
        let n = normal.as_dvec3().normalize();
        let t = n.any_orthonormal_vector();
        let b = n.cross(t);
        let r = r as f64;
        let shift = if self.is_emissive(material) { self.nudge * n } else { DVec3::ZERO };
        let transform = to_world(r * t, r * b, n, center.as_dvec3() + shift);
        self.shape("disk", id, material, false, vec![transform])
    }

    fn ply(
        &mut self,
        id: String,
        file: String,
        material: usize,
        textured: bool,
        mesh: &PlyMesh,
        face_normals: bool,
    ) -> Element {
        self.files.push((file.clone(), mesh.to_bytes()));
        let properties = vec![string("filename", &file), boolean("face_normals", face_normals)];
        self.shape("ply", id, material, textured, properties)
    }

    /// Triangles (each (a, b, c) with front (b − a) × (c − a)); an emitter's are unshared
    /// and moved along their own normals.
    fn triangles(&self, vertices: &[Vec3], triangles: &[[u32; 3]], uvs: &[[f32; 2]], material: usize) -> PlyMesh {
        if !self.is_emissive(material) {
            return PlyMesh {
                positions: vertices.iter().map(|v| v.to_array()).collect(),
                normals: vec![],
                uvs: uvs.to_vec(),
                triangles: triangles.to_vec(),
            };
        }
        let mut mesh = PlyMesh::default();
        for t in triangles {
            let p = t.map(|i| vertices[i as usize].as_dvec3());
            let shift = self.nudge * (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            for (k, &i) in t.iter().enumerate() {
                mesh.positions.push((p[k] + shift).as_vec3().to_array());
                if !uvs.is_empty() {
                    mesh.uvs.push(uvs[i as usize]);
                }
            }
            let base = mesh.positions.len() as u32 - 3;
            mesh.triangles.push([base, base + 1, base + 2]);
        }
        mesh
    }

    fn object(&mut self, index: usize) -> Vec<Element> {
        let scene = self.scene;
        let obj = &scene.objects[index];
        let m = obj.material;
        let id = format!("o{index}-{}", id_part(&obj.name));
        match &obj.shape {
            Shape::Quad { origin, edge_u, edge_v } => vec![self.rectangle(id, m, *origin, *edge_u, *edge_v)],
            Shape::Box { min, max, rotate_y_deg } => crate::scene::box_faces(*min, *max, *rotate_y_deg)
                .into_iter()
                .enumerate()
                .map(|(k, (corner, u, v))| self.rectangle(format!("{id}-face{k}"), m, corner, u, v))
                .collect(),
            Shape::Polygon { vertices } => {
                let fan: Vec<[u32; 3]> = (1..vertices.len() as u32 - 1).map(|i| [0, i, i + 1]).collect();
                let mesh = self.triangles(vertices, &fan, &[], m);
                vec![self.ply(id, format!("meshes/o{index}.ply"), m, false, &mesh, true)]
            }
            Shape::Mesh { vertices, triangles, uvs } => {
                let textured = !uvs.is_empty() && scene.materials[m].texture.is_some();
                let mesh = self.triangles(vertices, triangles, uvs, m);
                vec![self.ply(id, format!("meshes/o{index}.ply"), m, textured, &mesh, true)]
            }
            Shape::Sphere { center, radius } => {
                vec![self.shape("sphere", id, m, false, vec![point("center", *center), float32("radius", *radius)])]
            }
            Shape::ClippedSphere { center, radius, clip_normal, clip_offset } => {
                self.clipped.push(obj.name.clone());
                let mesh = clipped_sphere_mesh(*center, *radius, *clip_normal, *clip_offset);
                vec![self.ply(id, format!("meshes/o{index}.ply"), m, false, &mesh, false)]
            }
            Shape::Cylinder { base, top, radius, caps } => {
                let side = vec![point("p0", *base), point("p1", *top), float32("radius", *radius)];
                let mut shapes = vec![self.shape("cylinder", format!("{id}-side"), m, false, side)];
                if *caps {
                    let axis = (*top - *base).normalize();
                    shapes.push(self.disk(format!("{id}-cap0"), m, *base, -axis, *radius));
                    shapes.push(self.disk(format!("{id}-cap1"), m, *top, axis, *radius));
                }
                shapes
            }
        }
    }

    /// The baked diffuse texture of a material: kd × the decoded texels, linear float EXR.
    fn texture_file(&mut self, material: usize) -> Result<String> {
        let m = &self.scene.materials[material];
        let t = &self.scene.textures[m.texture.unwrap_or(0)];
        let data: Vec<f32> =
            t.texels.iter().flat_map(|p| [0, 1, 2].map(|c| m.diffuse[c] * srgb_to_linear(p[c]))).collect();
        let image = image::Rgb32FImage::from_raw(t.width, t.height, data).ok_or_else(|| {
            Error::Input(format!("{}: texture '{}': size does not match its texels", self.scene.origin, t.name))
        })?;
        let mut bytes = std::io::Cursor::new(Vec::new());
        image.write_to(&mut bytes, image::ImageFormat::OpenExr).map_err(|e| {
            Error::Input(format!("{}: texture '{}': cannot encode as EXR: {e}", self.scene.origin, t.name))
        })?;
        let file = format!("textures/mat{material}.exr");
        self.files.push((file.clone(), bytes.into_inner()));
        Ok(file)
    }
}

fn bsdf_id(material: usize, textured: bool) -> String {
    if textured {
        format!("mat{material}-textured")
    } else {
        format!("mat{material}")
    }
}

/// What the export may change from the defaults above.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExportOptions {
    /// Mitsuba's `max_depth` (its path length in vertices past the camera); None: −1,
    /// unbounded, as our path tracer.
    pub max_depth: Option<u32>,
}

/// The Mitsuba scene of a validated scene (sized and set up as it will be rendered).
pub fn export(scene: &Scene) -> Result<Export> {
    export_with(scene, &ExportOptions::default())
}

/// [`export`] with options.
pub fn export_with(scene: &Scene, options: &ExportOptions) -> Result<Export> {
    let shift = recentre::far_shift(scene);
    let moved = shift.map(|by| recentre::shifted(scene, by));
    let scene = moved.as_ref().unwrap_or(scene);
    let (lo, hi) = bounds(scene);
    let size = (hi - lo).as_dvec3().length().max(f64::MIN_POSITIVE);
    let mut ex =
        Exporter { scene, nudge: EMITTER_NUDGE * size, files: Vec::new(), bsdfs: Vec::new(), clipped: Vec::new() };
    let shapes: Vec<Element> = (0..scene.objects.len()).flat_map(|i| ex.object(i)).collect();

    let c = &scene.camera;
    let s = &scene.settings;
    let sensor = Element::new("sensor").attr("type", "perspective").children([
        string("fov_axis", "y"),
        float32("fov", c.fov_y_deg),
        // Nothing in the scene is nearer than this or beyond that (the size includes the eye).
        float("near_clip", 1e-5 * size),
        float("far_clip", 10.0 * size),
        Element::new("transform").attr("name", "to_world").child(
            Element::new("lookat")
                .attr("origin", vec_text(c.eye))
                .attr("target", vec_text(c.target))
                .attr("up", vec_text(c.up)),
        ),
        Element::new("sampler")
            .attr("type", "independent")
            .children([integer("sample_count", s.spp as i64), integer("seed", s.seed as i64)]),
        Element::new("film").attr("type", "hdrfilm").children([
            integer("width", c.width as i64),
            integer("height", c.height as i64),
            string("pixel_format", "rgb"),
            string("component_format", "float32"),
            Element::new("rfilter").attr("type", "box"),
        ]),
    ]);
    let integrator = Element::new("integrator").attr("type", "path").children([
        integer("max_depth", options.max_depth.map_or(-1, |d| d as i64)),
        integer("rr_depth", 5),
        boolean("hide_emitters", false),
    ]);
    let mut bsdfs = Vec::new();
    for (material, textured) in ex.bsdfs.clone() {
        let texture = if textured { Some(ex.texture_file(material)?) } else { None };
        bsdfs.push(bsdf(&scene.materials[material], texture.as_deref()).attr("id", bsdf_id(material, textured)));
    }
    let lights = scene.point_lights.iter().map(|l| {
        Element::new("emitter")
            .attr("type", "point")
            .children([point("position", l.position), rgb("intensity", l.intensity)])
    });
    let mut comment = format!(
        "radioray export-mitsuba of {} (radioray {}). Needs the radioray_lobes BSDF of ci/mitsuba/radioray_mitsuba.py \
         where a material mixes lobes; render with ci/mitsuba/render_reference.py.",
        scene.origin,
        env!("CARGO_PKG_VERSION")
    );
    if let Some(by) = shift {
        comment += &format!(" Moved by {} to the origin.", vec_text(-by));
    }
    let xml = Element::new("scene")
        .attr("version", "3.0.0")
        .comment(comment)
        .child(integrator)
        .child(sensor)
        .children(bsdfs)
        .children(shapes)
        .children(lights);
    let mut warnings = Vec::new();
    if !ex.clipped.is_empty() {
        let names: Vec<String> = ex.clipped.iter().map(|n| format!("'{n}'")).collect();
        warnings.push(format!(
            "{}: clipped spheres ({}: {}): Mitsuba has no clipped sphere; exported as a tessellation in {}° steps \
             with the exact sphere's vertex normals",
            scene.origin,
            names.len(),
            names.join(", "),
            CLIPPED_SPHERE_STEP_DEG
        ));
    }
    Ok(Export { xml, files: ex.files, warnings })
}

/// Writes an export into `dir` (created if missing): scene.xml and its files.
pub fn write(export: &Export, dir: &Path) -> Result<()> {
    let fail = |p: &Path, e: std::io::Error| Error::Input(format!("{}: cannot write: {e}", p.display()));
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
    for (name, bytes) in &export.files {
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| fail(parent, e))?;
        }
        std::fs::write(&path, bytes).map_err(|e| fail(&path, e))?;
    }
    let path = dir.join(SCENE_FILE);
    std::fs::write(&path, export.xml.to_xml()).map_err(|e| fail(&path, e))
}

/// Exports `scene` into `dir`; returns the warnings.
pub fn export_to_dir(scene: &Scene, dir: &Path) -> Result<Vec<String>> {
    export_to_dir_with(scene, dir, &ExportOptions::default())
}

/// [`export_to_dir`] with options.
pub fn export_to_dir_with(scene: &Scene, dir: &Path, options: &ExportOptions) -> Result<Vec<String>> {
    let export = export_with(scene, options)?;
    write(&export, dir)?;
    Ok(export.warnings)
}
