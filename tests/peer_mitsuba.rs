//! The Mitsuba 3 exporter (src/peer/) and the peer itself.
//!
//! CPU tests (no GPU, no Mitsuba): the exported XML of every primitive kind, the camera,
//! lights, material lobes and textures, read back from the element tree and the PLY bytes.
//!
//! Mitsuba tests (need Mitsuba through ci/mitsuba_setup.sh, and a Vulkan device): every
//! convention checked by rendering the exported scene in Mitsuba, and our path tracer
//! against Mitsuba on the shipped scenes. Without Mitsuba they fail, unless
//! RADIORAY_SKIP_MITSUBA_TESTS=1 says to skip them; without a Vulkan device the GPU halves
//! fail as every GPU test does (RADIORAY_SKIP_GPU_TESTS=1 skips them).

mod common;

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use radioray::peer::mitsuba::{self, Export, EMITTER_NUDGE};
use radioray::peer::xml::Element;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::FrameOptions;
use radioray::render::session::Session;
use radioray::scene::{self, parse_scene, Camera, Material, Object, RenderSettings, Scene, Shape, Texture};

const HEADER: &str = r#"
[camera]
eye = [0, 1, -5]
target = [0, 1, 0]
up = [0, 1, 0]
fov_y_deg = 40
width = 64
height = 48

[materials.white]
diffuse = [0.7, 0.6, 0.5]

[materials.lamp]
emission = [10, 8, 6]
"#;

fn export_text(objects: &str) -> Export {
    let scene = parse_scene(&format!("{HEADER}{objects}"), "test.toml").expect("a valid scene");
    mitsuba::export(&scene).expect("export")
}

fn shapes(e: &Export) -> Vec<&Element> {
    e.xml.all("shape").collect()
}

fn vec3(text: &str) -> DVec3 {
    let v: Vec<f64> = text.split(',').map(|s| s.trim().parse().expect("a number")).collect();
    DVec3::new(v[0], v[1], v[2])
}

fn point(e: &Element, name: &str) -> DVec3 {
    let p = e.property(name).unwrap_or_else(|| panic!("no point '{name}'"));
    let c = |k: &str| p.get(k).expect("coordinate").parse::<f64>().expect("a number");
    DVec3::new(c("x"), c("y"), c("z"))
}

fn number(e: &Element, name: &str) -> f64 {
    e.property(name)
        .and_then(|p| p.get("value"))
        .unwrap_or_else(|| panic!("no value '{name}'"))
        .parse()
        .expect("a number")
}

/// The to_world matrix of a shape, applied to a point (w = 1) or a direction (w = 0).
struct Affine([[f64; 4]; 4]);

impl Affine {
    fn of(shape: &Element) -> Affine {
        let t = shape.property("to_world").expect("to_world");
        let m = t.all("matrix").next().expect("matrix").get("value").expect("value");
        let v: Vec<f64> = m.split_whitespace().map(|s| s.parse().expect("a number")).collect();
        assert_eq!(v.len(), 16);
        let mut rows = [[0.0; 4]; 4];
        for (i, x) in v.iter().enumerate() {
            rows[i / 4][i % 4] = *x;
        }
        assert_eq!(rows[3], [0.0, 0.0, 0.0, 1.0], "an affine map");
        Affine(rows)
    }

    fn apply(&self, p: DVec3, w: f64) -> DVec3 {
        let r = |i: usize| self.0[i][0] * p.x + self.0[i][1] * p.y + self.0[i][2] * p.z + self.0[i][3] * w;
        DVec3::new(r(0), r(1), r(2))
    }

    /// Mitsuba's normal: the inverse transpose applied to local +z, i.e. X × Y / det.
    fn normal(&self) -> DVec3 {
        let (x, y, z) = (self.apply(DVec3::X, 0.0), self.apply(DVec3::Y, 0.0), self.apply(DVec3::Z, 0.0));
        let det = x.cross(y).dot(z);
        (x.cross(y) / det).normalize()
    }
}

/// A PLY file as written by src/peer/ply.rs, read back.
struct Ply {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    triangles: Vec<[u32; 3]>,
}

fn read_ply(bytes: &[u8]) -> Ply {
    let end = bytes.windows(11).position(|w| w == b"end_header\n").expect("end_header") + 11;
    let header = std::str::from_utf8(&bytes[..end]).expect("ascii header");
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"), "{header}");
    let count = |element: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(&format!("element {element} ")))
            .expect("element")
            .parse()
            .expect("count")
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let props: Vec<&str> = header.lines().filter_map(|l| l.strip_prefix("property float ")).collect();
    let mut at = end;
    let mut f32s = |n: usize| -> Vec<f32> {
        let v = (0..n).map(|k| f32::from_le_bytes(bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap())).collect();
        at += 4 * n;
        v
    };
    let mut ply = Ply { positions: vec![], normals: vec![], uvs: vec![], triangles: vec![] };
    for _ in 0..nv {
        let v = f32s(props.len());
        ply.positions.push([v[0], v[1], v[2]]);
        if props.contains(&"nx") {
            ply.normals.push([v[3], v[4], v[5]]);
        }
        if props.contains(&"u") {
            let k = props.iter().position(|p| *p == "u").unwrap();
            ply.uvs.push([v[k], v[k + 1]]);
        }
    }
    for _ in 0..nf {
        assert_eq!(bytes[at], 3, "triangles only");
        let i = |k: usize| i32::from_le_bytes(bytes[at + 1 + 4 * k..at + 5 + 4 * k].try_into().unwrap()) as u32;
        ply.triangles.push([i(0), i(1), i(2)]);
        at += 13;
    }
    assert_eq!(at, bytes.len(), "no trailing bytes");
    ply
}

fn file<'a>(e: &'a Export, shape: &Element) -> &'a [u8] {
    let name = shape.property("filename").and_then(|f| f.get("value")).expect("filename");
    &e.files.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no file {name}")).1
}

fn bsdf_of<'a>(e: &'a Export, shape: &Element) -> &'a Element {
    let id = shape.all("ref").next().and_then(|r| r.get("id")).expect("a bsdf ref");
    e.xml.all("bsdf").find(|b| b.get("id") == Some(id)).unwrap_or_else(|| panic!("no bsdf {id}"))
}

#[test]
fn quad_is_a_rectangle_whose_normal_is_edge_u_cross_edge_v() {
    // A skewed parallelogram: the map must take Mitsuba's [-1, 1]² corners to ours.
    let e = export_text(
        r#"
[[objects]]
type = "quad"
material = "white"
origin = [1, 2, 3]
edge_u = [2, 0, 0]
edge_v = [0.5, 0, 1.5]
"#,
    );
    let s = shapes(&e);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].get("type"), Some("rectangle"));
    let m = Affine::of(s[0]);
    let (o, u, v) = (DVec3::new(1.0, 2.0, 3.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.5, 0.0, 1.5));
    for (local, ours) in [((-1.0, -1.0), o), ((1.0, -1.0), o + u), ((1.0, 1.0), o + u + v), ((-1.0, 1.0), o + v)] {
        let p = m.apply(DVec3::new(local.0, local.1, 0.0), 1.0);
        assert!((p - ours).length() < 1e-6, "corner {local:?} at {p}, not {ours}");
    }
    let n = m.normal();
    assert!((n - u.cross(v).normalize()).length() < 1e-9, "normal {n}");
    assert_eq!(bsdf_of(&e, s[0]).get("type"), Some("twosided"), "every surface reflects on both sides");
}

#[test]
fn box_is_six_outward_rectangles() {
    let e = export_text(
        r#"
[[objects]]
type = "box"
material = "white"
min = [-1, 0, -2]
max = [1, 3, 2]
rotate_y_deg = 30
"#,
    );
    let s = shapes(&e);
    assert_eq!(s.len(), 6);
    let centre = DVec3::new(0.0, 1.5, 0.0);
    let mut area = 0.0;
    for shape in s {
        assert_eq!(shape.get("type"), Some("rectangle"));
        let m = Affine::of(shape);
        let face_centre = m.apply(DVec3::ZERO, 1.0);
        assert!(m.normal().dot(face_centre - centre) > 0.0, "face {:?} points into the box", shape.get("id"));
        area += 4.0 * m.apply(DVec3::X, 0.0).cross(m.apply(DVec3::Y, 0.0)).length();
    }
    assert!((area - 2.0 * (2.0 * 3.0 + 2.0 * 4.0 + 3.0 * 4.0)).abs() < 1e-4, "surface area {area}");
}

#[test]
fn sphere_stays_analytic() {
    let e = export_text(
        r#"
[[objects]]
type = "sphere"
material = "white"
center = [1, 2, 3]
radius = 0.25
"#,
    );
    let s = shapes(&e);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].get("type"), Some("sphere"));
    assert_eq!(point(s[0], "center"), DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(number(s[0], "radius"), 0.25);
    assert!(e.warnings.is_empty());
}

#[test]
fn cylinder_is_open_with_disk_caps_facing_out() {
    let e = export_text(
        r#"
[[objects]]
name = "post"
type = "cylinder"
material = "white"
base = [0, 0, 0]
top = [0, 2, 1]
radius = 0.3

[[objects]]
name = "tube"
type = "cylinder"
material = "white"
base = [2, 0, 0]
top = [2, 1, 0]
radius = 0.1
caps = false
"#,
    );
    let s = shapes(&e);
    let kinds: Vec<&str> = s.iter().filter_map(|e| e.get("type")).collect();
    assert_eq!(kinds, ["cylinder", "disk", "disk", "cylinder"], "caps only where caps = true");
    assert_eq!(point(s[0], "p0"), DVec3::ZERO);
    assert_eq!(point(s[0], "p1"), DVec3::new(0.0, 2.0, 1.0));
    assert!((number(s[0], "radius") - 0.3).abs() < 1e-7);
    let axis = DVec3::new(0.0, 2.0, 1.0).normalize();
    for (disk, centre, normal) in [(s[1], DVec3::ZERO, -axis), (s[2], DVec3::new(0.0, 2.0, 1.0), axis)] {
        let m = Affine::of(disk);
        assert!((m.apply(DVec3::ZERO, 1.0) - centre).length() < 1e-6);
        assert!((m.normal() - normal).length() < 1e-6, "cap normal {} not {normal}", m.normal());
        // Mitsuba's disk has unit radius: the map scales it by r in the plane.
        for d in [DVec3::X, DVec3::Y] {
            let r = m.apply(d, 0.0);
            assert!((r.length() - 0.3).abs() < 1e-6 && r.dot(axis).abs() < 1e-6);
        }
    }
}

#[test]
fn clipped_sphere_is_a_tessellation_of_the_kept_part_with_a_warning() {
    let e = export_text(
        r#"
[[objects]]
name = "dome"
type = "sphere"
material = "white"
center = [0, 1, 0]
radius = 0.5
clip_normal = [0, -1, 0]
clip_offset = 0.1
"#,
    );
    let s = shapes(&e);
    assert_eq!(s[0].get("type"), Some("ply"));
    assert_eq!(
        s[0].property("face_normals").and_then(|p| p.get("value")),
        Some("false"),
        "smooth: the sphere's normals"
    );
    assert!(
        e.warnings.len() == 1 && e.warnings[0].contains("'dome'") && e.warnings[0].contains("tessellation"),
        "{:?}",
        e.warnings
    );
    let ply = read_ply(file(&e, s[0]));
    let c = Vec3::new(0.0, 1.0, 0.0);
    let n = Vec3::new(0.0, -1.0, 0.0);
    let mut area = 0.0f64;
    let mut rim = 0;
    for p in &ply.positions {
        let d = Vec3::from(*p) - c;
        assert!((d.length() - 0.5).abs() < 1e-5, "vertex off the sphere");
        assert!(d.dot(n) <= 0.1 + 1e-5, "vertex in the cut-away part");
        rim += ((d.dot(n) - 0.1).abs() < 1e-5) as usize;
    }
    assert!(rim >= 360, "the rim lies exactly on the cut ({rim} vertices)");
    for t in &ply.triangles {
        let [a, b, d] = t.map(|i| Vec3::from(ply.positions[i as usize]).as_dvec3());
        let cross = (b - a).cross(d - a);
        assert!(cross.dot((a + b + d) / 3.0 - c.as_dvec3()) > 0.0, "a triangle faces the centre");
        area += 0.5 * cross.length();
    }
    // The kept zone's area 2πr(h + r), h = 0.1: the tessellation is within 0.1 % of it.
    let exact = std::f64::consts::TAU * 0.5 * (0.1 + 0.5);
    assert!((area / exact - 1.0).abs() < 1e-3, "area {area} against {exact}");
}

#[test]
fn meshes_and_polygons_are_flat_shaded_ply_in_our_winding() {
    let e = export_text(
        r#"
[[objects]]
name = "tetra"
type = "mesh"
material = "white"
vertices = [[1.2, 0, 0], [1.8, 0, 0], [1.5, 0, 0.5], [1.5, 0.6, 0.2]]
triangles = [[0, 3, 1], [1, 3, 2], [2, 3, 0], [0, 1, 2]]

[[objects]]
name = "hexagon"
type = "polygon"
material = "white"
vertices = [[-1, 0, 2], [-1.5, 1, 2], [-1, 2, 2], [1, 2, 2], [1.5, 1, 2], [1, 0, 2]]
"#,
    );
    let s = shapes(&e);
    for shape in &s {
        assert_eq!(shape.get("type"), Some("ply"));
        assert_eq!(shape.property("face_normals").and_then(|p| p.get("value")), Some("true"));
    }
    let tetra = read_ply(file(&e, s[0]));
    assert_eq!(tetra.positions, vec![[1.2, 0.0, 0.0], [1.8, 0.0, 0.0], [1.5, 0.0, 0.5], [1.5, 0.6, 0.2]]);
    assert_eq!(
        tetra.triangles,
        vec![[0, 3, 1], [1, 3, 2], [2, 3, 0], [0, 1, 2]],
        "the same triangles in the same order"
    );
    assert!(tetra.normals.is_empty() && tetra.uvs.is_empty());
    let hexagon = read_ply(file(&e, s[1]));
    assert_eq!(hexagon.triangles.len(), 4, "fanned from the first vertex");
    for t in &hexagon.triangles {
        let [a, b, c] = t.map(|i| Vec3::from(hexagon.positions[i as usize]));
        // Counter-clockwise seen from -z (the camera side): front = -z.
        assert!((b - a).cross(c - a).z < 0.0, "a fan triangle turned over");
    }
}

#[test]
fn emitters_are_one_sided_area_lights_moved_off_coplanar_surfaces() {
    let e = export_text(
        r#"
[[objects]]
name = "ceiling"
type = "quad"
material = "white"
origin = [-2, 2.5, -2]
edge_u = [4, 0, 0]
edge_v = [0, 0, 4]

[[objects]]
name = "lamp"
type = "quad"
material = "lamp"
origin = [-0.5, 2.5, -0.5]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]

[[objects]]
name = "panel"
type = "mesh"
material = "lamp"
vertices = [[0, 0, 1], [1, 0, 1], [0, 1, 1]]
triangles = [[0, 1, 2]]
"#,
    );
    let s = shapes(&e);
    assert!(s[0].all("emitter").next().is_none(), "the ceiling does not emit");
    let emitter = s[1].all("emitter").next().expect("the lamp emits");
    assert_eq!(emitter.get("type"), Some("area"));
    assert_eq!(emitter.property("radiance").and_then(|r| r.get("value")), Some("10, 8, 6"), "radiance L_e");
    // The scene's size: the bounding box of the objects and the eye (0, 1, -5).
    let size = (DVec3::new(2.0, 2.5, 2.0) - DVec3::new(-2.0, 0.0, -5.0)).length();
    let lamp = Affine::of(s[1]);
    assert!((lamp.normal() - DVec3::NEG_Y).length() < 1e-9, "front (0, -1, 0)");
    let y = lamp.apply(DVec3::ZERO, 1.0).y;
    assert!(
        (y - (2.5 - EMITTER_NUDGE * size)).abs() < 1e-9,
        "lamp at y = {y}: moved along its front by 1e-5 of the size"
    );
    let panel = read_ply(file(&e, s[2]));
    assert!(
        panel.positions.iter().all(|p| (p[2] as f64 - (1.0 + EMITTER_NUDGE * size)).abs() < 1e-6),
        "{:?}",
        panel.positions
    );
    assert_eq!(panel.triangles, vec![[0, 1, 2]], "the winding, hence the front, is kept");
}

#[test]
fn camera_film_integrator_and_point_lights() {
    let e = export_text(
        r#"
[render]
spp = 8
seed = 3

[[objects]]
type = "quad"
material = "white"
origin = [-2, 0, -2]
edge_u = [0, 0, 4]
edge_v = [4, 0, 0]

[[point_lights]]
position = [1, 2, 3]
intensity = [10, 20, 30]
"#,
    );
    let sensor = e.xml.all("sensor").next().expect("sensor");
    assert_eq!(sensor.get("type"), Some("perspective"));
    assert_eq!(sensor.property("fov_axis").and_then(|p| p.get("value")), Some("y"), "full vertical fov");
    assert_eq!(number(sensor, "fov"), 40.0);
    let lookat = sensor.property("to_world").and_then(|t| t.all("lookat").next()).expect("lookat");
    assert_eq!(vec3(lookat.get("origin").unwrap()), DVec3::new(0.0, 1.0, -5.0));
    assert_eq!(vec3(lookat.get("target").unwrap()), DVec3::new(0.0, 1.0, 0.0));
    assert_eq!(vec3(lookat.get("up").unwrap()), DVec3::Y);
    let film = sensor.all("film").next().expect("film");
    assert_eq!((number(film, "width"), number(film, "height")), (64.0, 48.0));
    assert_eq!(film.all("rfilter").next().and_then(|f| f.get("type")), Some("box"));
    let sampler = sensor.all("sampler").next().expect("sampler");
    assert_eq!((number(sampler, "sample_count"), number(sampler, "seed")), (8.0, 3.0));
    let integrator = e.xml.all("integrator").next().expect("integrator");
    assert_eq!(integrator.get("type"), Some("path"));
    assert_eq!((number(integrator, "max_depth"), number(integrator, "rr_depth")), (-1.0, 5.0));
    let lights: Vec<&Element> = e.xml.all("emitter").collect();
    assert_eq!(lights.len(), 1, "a point light and no environment: the background is black");
    assert_eq!(lights[0].get("type"), Some("point"));
    assert_eq!(point(lights[0], "position"), DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(lights[0].property("intensity").and_then(|i| i.get("value")), Some("10, 20, 30"), "I in W/sr");
}

/// The bsdf types of a material's export, depth first.
fn types(b: &Element) -> Vec<String> {
    b.descendants().iter().filter(|e| e.name == "bsdf").filter_map(|e| e.get("type").map(String::from)).collect()
}

fn rgb(e: &Element, name: &str) -> DVec3 {
    vec3(e.property(name).and_then(|p| p.get("value")).unwrap_or_else(|| panic!("no rgb '{name}'")))
}

#[test]
fn material_lobes_sum_exactly() {
    let m = |diffuse: [f32; 3], mirror: [f32; 3], transmission: [f32; 3]| Material {
        name: "m".into(),
        diffuse: diffuse.into(),
        mirror: mirror.into(),
        transmission: transmission.into(),
        ior: 1.33,
        ..Default::default()
    };
    assert_eq!(types(&mitsuba::bsdf(&m([0.5; 3], [0.0; 3], [0.0; 3]), None)), ["twosided", "diffuse"]);
    let mirror = mitsuba::bsdf(&m([0.0; 3], [0.9, 0.8, 0.7], [0.0; 3]), None);
    assert_eq!(types(&mirror), ["twosided", "conductor"]);
    let conductor = &mirror.children[0];
    assert_eq!(
        conductor.property("material").and_then(|p| p.get("value")),
        Some("none"),
        "a perfect mirror, no Fresnel"
    );
    assert!((rgb(conductor, "specular_reflectance") - DVec3::new(0.9, 0.8, 0.7)).length() < 1e-6);
    let glass = mitsuba::bsdf(&m([0.0; 3], [0.0; 3], [0.9, 0.95, 1.0]), None);
    assert_eq!(types(&glass), ["dielectric"], "the dielectric is two-sided itself: not wrapped");
    assert!((number(&glass, "int_ior") - 1.33).abs() < 1e-6 && number(&glass, "ext_ior") == 1.0);
    for k in ["specular_reflectance", "specular_transmittance"] {
        assert!((rgb(&glass, k) - DVec3::new(0.9, 0.95, 1.0)).length() < 1e-6, "k_t scales {k}");
    }
    // All three: the lobe sum, each lobe with its own reflectance (nothing rescaled, so
    // nothing above 1 for Mitsuba to refuse), chosen with probability ∝ luminance.
    let (kd, ks, kt) = ([0.4, 0.06, 0.05], [0.45, 0.45, 0.45], [0.1, 0.3, 0.2]);
    let mix = mitsuba::bsdf(&m(kd, ks, kt), None);
    assert_eq!(types(&mix), ["radioray_lobes", "twosided", "diffuse", "twosided", "conductor", "dielectric"]);
    let lobe = |i: usize| mix.property(&format!("lobe_{i}")).unwrap_or_else(|| panic!("lobe_{i}"));
    assert!((rgb(&lobe(0).children[0], "reflectance") - Vec3::from(kd).as_dvec3()).length() < 1e-6);
    assert!((rgb(&lobe(1).children[0], "specular_reflectance") - Vec3::from(ks).as_dvec3()).length() < 1e-6);
    assert!((rgb(lobe(2), "specular_transmittance") - Vec3::from(kt).as_dvec3()).length() < 1e-6);
    let lum = |k: [f32; 3]| 0.2126 * k[0] as f64 + 0.7152 * k[1] as f64 + 0.0722 * k[2] as f64;
    for (i, k) in [kd, ks, kt].into_iter().enumerate() {
        assert!((number(&mix, &format!("p_{i}")) - lum(k)).abs() < 1e-6, "p_{i}");
    }
}

/// A scene with one textured mesh quad (2×2 texture) and a plain quad of the same material.
fn textured_scene() -> Scene {
    let white = Material {
        name: "tex".into(),
        diffuse: Vec3::new(0.5, 1.0, 0.8),
        ior: 1.5,
        texture: Some(0),
        ..Default::default()
    };
    let lamp = Material { name: "lamp".into(), emission: Vec3::splat(5.0), ior: 1.5, ..Default::default() };
    let quad = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]].map(Vec3::from);
    Scene {
        origin: "textured".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, -3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 50.0,
            width: 16,
            height: 16,
        },
        materials: vec![white, lamp],
        objects: vec![
            Object {
                name: "picture".into(),
                material: 0,
                // Front -z, towards the camera; uv (0, 0) at the top-left as the camera sees it.
                shape: Shape::Mesh {
                    vertices: quad.to_vec(),
                    triangles: vec![[0, 2, 1], [0, 3, 2]],
                    uvs: vec![[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]],
                },
                source: None,
            },
            Object {
                name: "plain".into(),
                material: 0,
                shape: Shape::Quad {
                    origin: Vec3::new(-3.0, -1.2, -3.0),
                    edge_u: Vec3::new(0.0, 0.0, 6.0),
                    edge_v: Vec3::new(6.0, 0.0, 0.0),
                },
                source: None,
            },
            Object {
                name: "lamp".into(),
                material: 1,
                shape: Shape::Quad {
                    origin: Vec3::new(-1.0, 0.5, -3.0),
                    edge_u: Vec3::new(2.0, 0.0, 0.0),
                    edge_v: Vec3::new(0.0, 1.0, 0.0),
                },
                source: None,
            },
        ],
        point_lights: vec![],
        textures: vec![Texture {
            name: "checker".into(),
            width: 2,
            height: 2,
            // Top-left red, top-right green, bottom-left blue, bottom-right white.
            texels: vec![[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [255, 255, 255, 255]],
        }],
        views: vec![],
        settings: RenderSettings::default(),
    }
}

#[test]
fn textures_are_baked_linear_and_sampled_bilinearly_with_repeat() {
    let scene = textured_scene();
    scene::validate(&scene).expect("valid");
    let e = mitsuba::export(&scene).expect("export");
    let s = shapes(&e);
    let textured = bsdf_of(&e, s[0]);
    let plain = bsdf_of(&e, s[1]);
    assert_ne!(textured.get("id"), plain.get("id"), "only meshes with texture coordinates use the texture");
    assert!(plain.descendants().iter().all(|e| e.get("type") != Some("bitmap")));
    let bitmap = *textured.descendants().iter().find(|e| e.get("type") == Some("bitmap")).expect("a bitmap");
    let prop = |k: &str| bitmap.property(k).and_then(|p| p.get("value")).map(String::from);
    assert_eq!(prop("filter_type").as_deref(), Some("bilinear"));
    assert_eq!(prop("wrap_mode").as_deref(), Some("repeat"));
    assert_eq!(prop("raw").as_deref(), Some("true"), "the texels are linear already");
    let name = prop("filename").expect("filename");
    let bytes = &e.files.iter().find(|(n, _)| *n == name).expect("the EXR").1;
    let img = image::load_from_memory(bytes).expect("an EXR").to_rgb32f();
    assert_eq!(img.dimensions(), (2, 2));
    // kd × sRGB-decoded texel: code 255 → 1, 0 → 0, rows from the top.
    let kd = [0.5, 1.0, 0.8];
    let expect = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]];
    for (p, e) in img.pixels().zip(expect) {
        for c in 0..3 {
            assert!((p.0[c] - kd[c] * e[c]).abs() < 1e-6, "texel {:?} not kd × {e:?}", p.0);
        }
    }
    assert!((mitsuba::srgb_to_linear(128) - 0.2158605).abs() < 1e-6, "sRGB decode as texture.glsl");
    let ply = read_ply(file(&e, s[0]));
    assert_eq!(ply.uvs, vec![[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]], "uv unchanged");
}

#[test]
fn far_scenes_are_moved_to_the_origin_as_the_renderer_does() {
    let text = std::fs::read_to_string(common::repo_path("scenes/stress/far_from_origin.toml")).expect("scene");
    let scene = parse_scene(&text, "far_from_origin.toml").expect("valid");
    let by = scene::recentre::far_shift(&scene).expect("the stress scene is far from the origin");
    let e = mitsuba::export(&scene).expect("export");
    let sensor = e.xml.all("sensor").next().expect("sensor");
    let lookat = sensor.property("to_world").and_then(|t| t.all("lookat").next()).expect("lookat");
    let eye = vec3(lookat.get("origin").unwrap());
    assert_eq!(eye, (scene.camera.eye - by).as_dvec3(), "the eye moved by the same whole-number shift");
}

#[test]
fn shipped_scenes_export() {
    // Every shipped scene exports, and the XML names only files the export writes.
    let mut paths = vec![];
    for dir in ["scenes", "scenes/paper", "scenes/stress"] {
        for entry in std::fs::read_dir(common::repo_path(dir)).expect("scenes") {
            let p = entry.expect("entry").path();
            if p.extension().is_some_and(|x| x == "toml") {
                paths.push(p);
            }
        }
    }
    assert!(paths.len() >= 20);
    for p in paths {
        let scene = scene::load_scene(&p).expect("loads");
        let e = mitsuba::export(&scene).unwrap_or_else(|err| panic!("{}: {err}", p.display()));
        for f in e.xml.descendants().into_iter().filter(|x| x.get("name") == Some("filename")) {
            let name = f.get("value").unwrap();
            assert!(e.files.iter().any(|(n, _)| n == name), "{}: {name} is not written", p.display());
        }
        let xml = e.xml.to_xml();
        assert!(xml.starts_with("<?xml") && xml.contains("<scene version=\"3.0.0\">"), "{}", p.display());
    }
}

#[test]
fn export_mitsuba_command() {
    let dir = std::env::temp_dir().join(format!("radioray-peer-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_radioray")).args(args).output().expect("run radioray")
    };
    let out = run(&["export-mitsuba", "-o", dir.to_str().unwrap(), "--width", "40", "--height", "30", "--spp", "16"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = std::fs::read_to_string(dir.join("scene.xml")).expect("scene.xml");
    assert!(
        xml.contains("<integer name=\"width\" value=\"40\"/>")
            && xml.contains("<integer name=\"sample_count\" value=\"16\"/>")
    );
    let meshes = std::fs::read_dir(dir.join("meshes")).expect("meshes").count();
    assert_eq!(meshes, 7, "the Cornell box's 7 meshes (walls, floor, ceiling, blocks); its light is a rectangle");
    // Bad input: exit 1 with a message naming the problem, never a panic.
    for (args, expect) in [
        (vec!["export-mitsuba", "-o", dir.join("scene.xml").to_str().unwrap(), "--spp", "4"], "cannot write"),
        (vec!["export-mitsuba", "-o", dir.to_str().unwrap(), "--width", "0"], "width"),
        (vec!["export-mitsuba", "/nonexistent.toml", "-o", dir.to_str().unwrap()], "/nonexistent.toml"),
    ] {
        let out = run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expect) && !stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// With Mitsuba
// ---------------------------------------------------------------------------------------

/// The Mitsuba scripts, or None where RADIORAY_SKIP_MITSUBA_TESTS=1 says to skip; a
/// missing Mitsuba fails loudly.
fn mitsuba_scripts() -> Option<radioray::peer::Mitsuba> {
    if common::skipped(common::Skip::Mitsuba) {
        return None;
    }
    let mut m = radioray::peer::Mitsuba::locate();
    // The references the repository ships (ci/mitsuba/ship_references.sh): a clean clone
    // reads them instead of rendering each again; any other is rendered here.
    m.shipped = Some(common::repo_path("ci/mitsuba/references"));
    let probe = std::process::Command::new(&m.python)
        .args([
            "-c",
            "import sys; sys.path.insert(0, sys.argv[1]); import radioray_mitsuba as r; print(r.import_mitsuba()[1])",
        ])
        .arg(&m.scripts)
        .output();
    match probe {
        Ok(out) if out.status.success() => Some(m),
        Ok(out) => panic!(
            "the Mitsuba tests need Mitsuba 3 ({} cannot import it: {}); run ci/mitsuba_setup.sh, or set \
             RADIORAY_SKIP_MITSUBA_TESTS=1 to skip them",
            m.python.display(),
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        ),
        Err(e) => panic!(
            "the Mitsuba tests need Python with Mitsuba 3 ({}: {e}); run ci/mitsuba_setup.sh, or set \
             RADIORAY_SKIP_MITSUBA_TESTS=1 to skip them",
            m.python.display()
        ),
    }
}

/// Where the tests export scenes and cache Mitsuba's renders (keyed by the script).
fn work_dir(what: &str) -> PathBuf {
    common::repo_path("target/peer-test").join(what)
}

/// Mitsuba's render of `scene` at `spp` (rendered once, then from the cache).
fn mitsuba_image(m: &radioray::peer::Mitsuba, scene: &Scene, name: &str, spp: u32) -> Vec<[f32; 3]> {
    let dir = work_dir(name);
    let _ = std::fs::remove_dir_all(&dir);
    radioray::peer::export_to_dir(scene, &dir).expect("export");
    let answer = m
        .reference(&dir, spp, 0, &common::repo_path("target/peer-test/cache"), false)
        .unwrap_or_else(|e| panic!("{name}: Mitsuba: {e}"));
    let (w, h, pixels) = radioray::image_io::read_rgb(&answer.exr).expect("the EXR");
    assert_eq!((w, h), (scene.camera.width, scene.camera.height));
    pixels
}

/// A shipped scene (`builtin`: the built-in Cornell box) `width` pixels wide, its height
/// from the camera's aspect, and its name (the file stem).
fn shipped_scene(spec: &str, width: u32) -> (Scene, String) {
    let mut s = if spec == "builtin" {
        scene::cornell_box()
    } else {
        scene::load_scene(&common::repo_path(spec)).expect("scene")
    };
    let height = ((width as f64 * s.camera.height as f64 / s.camera.width as f64).round() as u32).max(1);
    (s.camera.width, s.camera.height) = (width, height);
    (s, Path::new(spec).file_stem().unwrap().to_string_lossy().into_owned())
}

fn mean(pixels: &[[f32; 3]]) -> DVec3 {
    pixels.iter().map(|p| Vec3::from(*p).as_dvec3()).sum::<DVec3>() / pixels.len() as f64
}

fn region_mean(pixels: &[[f32; 3]], width: u32, cols: std::ops::Range<u32>, rows: std::ops::Range<u32>) -> DVec3 {
    let mut sum = DVec3::ZERO;
    let mut n = 0;
    for y in rows {
        for x in cols.clone() {
            sum += Vec3::from(pixels[(y * width + x) as usize]).as_dvec3();
            n += 1;
        }
    }
    sum / n as f64
}

fn ours(scene: &Scene, spp: u32) -> Option<Vec<[f32; 3]>> {
    let mut renderer = common::renderer()?;
    let mut scene = scene.clone();
    scene.settings.spp = spp;
    let options =
        radioray::render::frame::FrameOptions { method: radioray::render::frame::Method::Path, ..Default::default() };
    let out = radioray::render::frame::render(&mut renderer, &scene, &options).expect("render");
    common::assert_no_validation_messages();
    Some(out.pixels)
}

fn quad(name: &str, material: usize, origin: [f32; 3], u: [f32; 3], v: [f32; 3]) -> Object {
    Object {
        name: name.into(),
        material,
        shape: Shape::Quad { origin: origin.into(), edge_u: u.into(), edge_v: v.into() },
        source: None,
    }
}

fn small_scene(name: &str, materials: Vec<Material>, objects: Vec<Object>, width: u32, height: u32) -> Scene {
    Scene {
        origin: name.into(),
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, -3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            width,
            height,
        },
        materials,
        objects,
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings::default(),
    }
}

#[test]
fn mitsuba_renders_the_exported_conventions() {
    let Some(m) = mitsuba_scripts() else { return };
    // (a) The Cornell box: red wall on the image's left, green on the right, the light at
    // the top. Measured (1024 spp): left columns red/green = 14, right columns 0.48.
    let cornell = {
        let mut s = scene::cornell_box();
        (s.camera.width, s.camera.height) = (32, 32);
        s
    };
    let img = mitsuba_image(&m, &cornell, "cornell-32", 1024);
    let left = region_mean(&img, 32, 0..4, 8..24);
    let right = region_mean(&img, 32, 28..32, 8..24);
    eprintln!("cornell: left columns {left}, right columns {right}");
    assert!(left.x > 2.0 * left.y && right.y > 2.0 * right.x, "red must be on the left: left {left}, right {right}");
    let brightest = (0..img.len()).max_by(|&a, &b| img[a][1].total_cmp(&img[b][1])).unwrap();
    // The light (y = 548.7 mm, seen 0.71 of the half-height above the centre) is at row 4-5.
    assert!(brightest / 32 < 8, "the light is in the top quarter (row 0 is the top): brightest row {}", brightest / 32);

    // (b) Emitters are one-sided: a lamp facing the camera is L_e exactly, one facing away
    // is black (it reflects nothing), and the background is black.
    let lamp = Material { name: "lamp".into(), emission: Vec3::new(3.0, 2.0, 1.0), ior: 1.5, ..Default::default() };
    let lamps = small_scene(
        "one-sided lamps",
        vec![lamp],
        vec![
            // Front -z (towards the camera): (0, 1, 0) × (1, 0, 0) = (0, 0, -1); x > 0 is the image's left.
            quad("front", 0, [0.1, -0.5, 0.0], [0.0, 1.0, 0.0], [0.8, 0.0, 0.0]),
            // Front +z (away).
            quad("back", 0, [-0.9, -0.5, 0.0], [0.8, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ],
        32,
        16,
    );
    let img = mitsuba_image(&m, &lamps, "one-sided-lamps", 16);
    let front = region_mean(&img, 32, 11..14, 6..10);
    let back = region_mean(&img, 32, 18..21, 6..10);
    let corner = region_mean(&img, 32, 0..2, 0..2);
    eprintln!("lamps: front {front}, back {back}, background {corner}");
    assert!((front - DVec3::new(3.0, 2.0, 1.0)).abs().max_element() < 1e-5, "the front shows L_e: {front}");
    assert_eq!(back, DVec3::ZERO, "an emitter seen from its back is black");
    assert_eq!(corner, DVec3::ZERO, "the background is black");

    // (c) Both sides reflect, and a point light gives radiant intensity I: a diffuse wall
    // whose front faces away from the camera, lit by a point light beside the camera. The
    // wall's centre pixel sees radiance ρ/π · I cos θ / r², with r = 3, θ ≈ 0.
    let wall = Material { name: "wall".into(), diffuse: Vec3::splat(0.5), ior: 1.5, ..Default::default() };
    let mut backlit = small_scene(
        "backlit wall",
        vec![wall],
        vec![quad("wall", 0, [-2.0, -2.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0])],
        33,
        33,
    );
    backlit.point_lights.push(radioray::scene::PointLight {
        name: "bulb".into(),
        position: Vec3::new(0.0, 0.0, -3.0),
        intensity: Vec3::splat(9.0),
    });
    let img = mitsuba_image(&m, &backlit, "backlit-wall", 64);
    let centre = Vec3::from(img[16 * 33 + 16]).as_dvec3();
    let expected = 0.5 / std::f64::consts::PI * 9.0 / 9.0;
    eprintln!("backlit wall: centre {centre}, analytic {expected:.6}");
    assert!(
        (centre / expected - DVec3::ONE).abs().max_element() < 2e-3,
        "the wall's back is lit: {centre} against {expected}"
    );
    if let Some(ours) = ours(&backlit, 64) {
        let o = Vec3::from(ours[16 * 33 + 16]).as_dvec3();
        assert!((o / expected - DVec3::ONE).abs().max_element() < 2e-3, "ours: {o} against {expected}");
    }

    // (d) Textures: the 2×2 texture's quadrants where ours has them (uv (0, 0) at the
    // top-left, rows from the top, sRGB decoded, kd applied, bilinear between texel centres).
    let textured = textured_scene();
    let theirs = mitsuba_image(&m, &textured, "textured", 16384);
    let Some(ours) = ours(&textured, 4096) else { return };
    for (name, cols, rows) in [
        ("top-left", 3..6, 3..6),
        ("top-right", 10..13, 3..6),
        ("bottom-left", 3..6, 10..13),
        ("bottom-right", 10..13, 10..13),
    ] {
        let (a, b) = (region_mean(&ours, 16, cols.clone(), rows.clone()), region_mean(&theirs, 16, cols, rows));
        eprintln!("texture {name}: ours {a}, Mitsuba {b}");
        assert!((a - b).abs().max_element() < 0.02 * b.max_element(), "texture {name}: ours {a}, Mitsuba {b}");
    }
}

/// The shipped scenes our path tracer is checked on in CI, 32 pixels wide, by mean and
/// FLIP. The others, measured again with this build (means, ours at 2048 spp against
/// Mitsuba at 16384): grazing_light +0.22 % (FLIP 0.025), facing_mirrors +0.02 % (0.061),
/// nested_glass +0.56 % (0.043), lamp_shade_room +0.43 % (0.053), rho_098 −1.41 % (0.074;
/// our own means over three seeds span 0.604-0.639, so this is noise), the paper figures
/// −0.1 to −1.2 % (0.054-0.124), glass_tir −7.2 % (0.124): noise-limited at this budget
/// (FLIP above 0.02, or a mean the noise moves by more than 0.5 %) except glass_tir, whose
/// mean is stable over seeds (0.257-0.261 against Mitsuba's 0.277) and is an open
/// difference (Mitsuba's eight 256-spp renders spread 0.265-0.306), all of it in the three
/// columns at the edge of total internal reflection, where light leaves the ball only after
/// many internal reflections (every other column within 1 %). glass_tir, rho_098, nested_glass and facing_mirrors are in the per-pixel test
/// below, which judges by the noise both sides show, and all four pass it.
const CHECKED: &[&str] = &[
    "builtin",
    "scenes/bumpy_ball.toml",
    "scenes/mirror_glass.toml",
    "scenes/primitives.toml",
    "scenes/soft_shadow.toml",
    "scenes/stress/box_on_floor.toml",
    "scenes/stress/camera_inside.toml",
    "scenes/stress/coplanar_light.toml",
    "scenes/stress/far_from_origin.toml",
    "scenes/stress/floating_1e-4.toml",
    "scenes/stress/leg_through_floor.toml",
    "scenes/stress/many_sources.toml",
    "scenes/stress/near_small_source.toml",
    "scenes/stress/slivers.toml",
    "scenes/stress/tessellated_divider.toml",
    "scenes/whitted.toml",
];
/// The issue's thresholds (not to be widened).
const MEAN_TOLERANCE: f64 = 0.005;
const FLIP_LIMIT: f64 = 0.02;
/// Below this a channel's mean is black (sRGB code 0): both must be, and no ratio is taken.
const BLACK: f64 = 1e-4;
const WIDTH: u32 = 32;
const OURS_SPP: u32 = 2048;
const MITSUBA_SPP: u32 = 16384;

#[test]
fn path_tracer_agrees_with_mitsuba_on_the_shipped_scenes() {
    let Some(m) = mitsuba_scripts() else { return };
    if common::renderer().is_none() {
        return;
    }
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for spec in CHECKED {
        let (s, name) = shipped_scene(spec, WIDTH);
        let height = s.camera.height;
        let theirs = mitsuba_image(&m, &s, &format!("shipped-{name}"), MITSUBA_SPP);
        let Some(ours) = ours(&s, OURS_SPP) else { return };
        let (a, b) = (mean(&ours), mean(&theirs));
        let mut deviation = [0.0; 3];
        for c in 0..3 {
            if b[c] < BLACK {
                if a[c] >= BLACK {
                    failures.push(format!("{name}: channel {c}: ours {:.3e}, Mitsuba black ({:.3e})", a[c], b[c]));
                }
            } else {
                deviation[c] = a[c] / b[c] - 1.0;
                if deviation[c].abs() > MEAN_TOLERANCE {
                    failures.push(format!(
                        "{name}: channel {c}: mean {:.5} against Mitsuba {:.5} ({:+.2} %)",
                        a[c],
                        b[c],
                        100.0 * deviation[c]
                    ));
                }
            }
        }
        let flip = radioray::bench::metrics::flip_mean(&ours, &theirs, WIDTH, height);
        if flip > FLIP_LIMIT {
            failures.push(format!("{name}: mean FLIP {flip:.4} (limit {FLIP_LIMIT})"));
        }
        report.push(format!(
            "{name:<20} {WIDTH}x{height}  mean {:+.3} % {:+.3} % {:+.3} %  FLIP {flip:.4}",
            100.0 * deviation[0],
            100.0 * deviation[1],
            100.0 * deviation[2]
        ));
    }
    eprintln!("our path tracer ({OURS_SPP} spp) against Mitsuba ({MITSUBA_SPP} spp):\n{}", report.join("\n"));
    assert!(failures.is_empty(), "our path tracer disagrees with Mitsuba:\n{}", failures.join("\n"));
}

/// Independent renders per side in the per-pixel test, and paths per pixel in each.
const PIXEL_RUNS: u32 = 8;
const PIXEL_SPP: u32 = 256;
const PIXEL_WIDTH: u32 = 32;
/// Family-wise false-alarm rate of the per-pixel test: half for its least likely pixel
/// (Bonferroni over every pixel tested), half for the count of pixels below p = 0.05.
const PIXEL_ALPHA: f64 = 0.01;

#[test]
fn path_tracer_pixels_agree_with_mitsuba() {
    // The per-pixel test Mitsuba and pbrt run on their own integrators: each pixel's mean
    // over independent renders, with the variance those renders show, on both sides; Welch's
    // t per pixel and channel (a sum of the channels would let a red error cancel a blue
    // one). One pixel far off (a bad sample, a leak at an edge) fails the least likely
    // pixel; a small bias spread over many pixels, which a per-pixel threshold misses,
    // fails the count of pixels with p < 0.05 (binomial under agreement).
    let Some(m) = mitsuba_scripts() else { return };
    if common::renderer().is_none() {
        return;
    }
    // The stress scenes whose references do not converge at the mean check's budget are
    // here: the test judges each pixel by the noise both sides show.
    let scenes = [
        "builtin",
        "scenes/mirror_glass.toml",
        "scenes/soft_shadow.toml",
        "scenes/primitives.toml",
        "scenes/stress/glass_tir.toml",
        "scenes/stress/rho_098.toml",
        "scenes/stress/nested_glass.toml",
        "scenes/stress/facing_mirrors.toml",
    ];
    let mut runs: Vec<PixelRuns> = Vec::new();
    for spec in scenes {
        let (s, name) = shipped_scene(spec, PIXEL_WIDTH);
        let dir = work_dir(&format!("pixels-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        radioray::peer::export_to_dir(&s, &dir).expect("export");
        // One scalar per pixel and channel, channel-major.
        let channels = |pixels: &[[f32; 3]]| (0..3).flat_map(|c| pixels.iter().map(move |p| p[c] as f64)).collect();
        let (mut our_runs, mut their_runs): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (Vec::new(), Vec::new());
        for k in 0..PIXEL_RUNS {
            let answer = m
                .reference(&dir, PIXEL_SPP, k, &common::repo_path("target/peer-test/cache"), false)
                .unwrap_or_else(|e| panic!("{name}: Mitsuba: {e}"));
            let (_, _, pixels) = radioray::image_io::read_rgb(&answer.exr).expect("the EXR");
            their_runs.push(channels(&pixels));
            let mut mine = s.clone();
            // Each seed is its own stream (seed_stream in shaders/common/sampling.glsl).
            mine.settings.seed = k + 1;
            let Some(pixels) = ours(&mine, PIXEL_SPP) else { return };
            our_runs.push(channels(&pixels));
        }
        runs.push((name, our_runs, their_runs));
    }
    let (failures, summary) = pixel_verdict(&runs);
    eprintln!("{summary}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Planted defects, on the same renders: one pixel's red 30 % too bright (a bad sample, a
    // leak at an edge), and blue 5 % too bright over one whole scene (a colour bias no
    // single pixel shows).
    let mut one_pixel = runs.clone();
    let centre = one_pixel[0].1[0].len() / 3 / 2 + PIXEL_WIDTH as usize / 2;
    one_pixel[0].1.iter_mut().for_each(|run| run[centre] *= 1.3);
    let mut blue = runs.clone();
    let pixels = blue[0].1[0].len() / 3;
    blue[0].1.iter_mut().for_each(|run| run[2 * pixels..].iter_mut().for_each(|v| *v *= 1.05));
    for (what, planted) in [("one pixel's red x1.3", one_pixel), ("a scene's blue x1.05", blue)] {
        let (failures, summary) = pixel_verdict(&planted);
        eprintln!("planted {what}: {summary}");
        assert!(!failures.is_empty(), "the per-pixel test passed a planted defect ({what})");
    }
}

/// One scene's independent renders, ours and Mitsuba's: each run one value per pixel and
/// channel, channel-major.
type PixelRuns = (String, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The per-pixel Welch test over every scene's pixel channels: its failures and summary.
fn pixel_verdict(runs: &[PixelRuns]) -> (Vec<String>, String) {
    use statrs::distribution::{Binomial, ContinuousCDF, DiscreteCDF, StudentsT};
    let mut tested: Vec<(String, usize, usize, f64)> = Vec::new();
    for (name, our_runs, their_runs) in runs {
        let r = our_runs.len() as f64;
        let stats = |runs: &[Vec<f64>], i: usize| {
            let mean = runs.iter().map(|run| run[i]).sum::<f64>() / r;
            let var = runs.iter().map(|run| (run[i] - mean).powi(2)).sum::<f64>() / (r - 1.0);
            (mean, var / r)
        };
        let pixels = our_runs[0].len() / 3;
        for i in 0..our_runs[0].len() {
            let ((a, va), (b, vb)) = (stats(our_runs, i), stats(their_runs, i));
            let p = if va + vb > 0.0 {
                // Welch–Satterthwaite degrees of freedom.
                let dof = (va + vb).powi(2) / (va * va / (r - 1.0) + vb * vb / (r - 1.0));
                let t = StudentsT::new(0.0, 1.0, dof.max(1.0)).unwrap();
                2.0 * (1.0 - t.cdf(((a - b) / (va + vb).sqrt()).abs()))
            } else if (a - b).abs() <= 1e-6 * a.abs().max(b.abs()) {
                1.0
            } else {
                0.0
            };
            tested.push((name.clone(), i % pixels, i / pixels, p));
        }
    }
    let n = tested.len();
    let (worst_name, worst_pixel, worst_channel, worst_p) =
        tested.iter().cloned().fold((String::new(), 0, 0, 1.0), |w, t| if t.3 < w.3 { t } else { w });
    let below = tested.iter().filter(|t| t.3 < 0.05).count();
    let pixel_alpha = PIXEL_ALPHA / 2.0 / n as f64;
    // The smallest count whose exceedance has probability < PIXEL_ALPHA / 2 under agreement.
    let binomial = Binomial::new(0.05, n as u64).unwrap();
    let limit = (0..=n as u64).find(|&c| 1.0 - binomial.cdf(c) < PIXEL_ALPHA / 2.0).unwrap_or(n as u64);
    let summary = format!(
        "per-pixel test, ours against Mitsuba ({PIXEL_RUNS} renders x {PIXEL_SPP} spp each side, {n} pixel \
         channels): least likely pixel {worst_pixel} channel {worst_channel} of {worst_name} (p = {worst_p:.2e}, \
         limit {pixel_alpha:.1e}); {below} pixel channels below p = 0.05 ({:.1} expected, limit {limit})",
        0.05 * n as f64
    );
    let mut failures = Vec::new();
    if worst_p < pixel_alpha {
        failures.push(format!(
            "{worst_name}: pixel {worst_pixel} channel {worst_channel} differs from Mitsuba's with p = {worst_p:.2e}"
        ));
    }
    if below as u64 > limit {
        failures.push(format!("{below} of {n} pixel channels differ from Mitsuba's at p < 0.05 (limit {limit})"));
    }
    (failures, summary)
}

// ---------------------------------------------------------------------------------------
// The method itself against the peer
// ---------------------------------------------------------------------------------------

/// The scenes RadioRay's own image (pass 1, the reduction, pass 2) is checked on against
/// Mitsuba: the Cornell box, a room lit off a lamp shade, glass spheres under area lights,
/// mirrors under area lights. Each at its shipped settings, METHOD_WIDTH pixels wide.
const METHOD_SCENES: &[&str] =
    &["builtin", "scenes/lamp_shade_room.toml", "scenes/paper/fig3_spheres.toml", "scenes/paper/fig4_mirrors.toml"];
const METHOD_MODES: [IndirectMode; 6] = [
    IndirectMode::Face,
    IndirectMode::Patch,
    IndirectMode::Vertex,
    IndirectMode::Gather,
    IndirectMode::Paper,
    IndirectMode::None,
];
const METHOD_WIDTH: u32 = 48;
const METHOD_MITSUBA_SPP: u32 = 16384;
/// How far each channel's image mean may move from its measured deviation from Mitsuba
/// (in the relative mean: 0.003 is 0.3 %). Our renders are deterministic and Mitsuba's at a
/// fixed seed too, so an unchanged renderer reproduces the table to its last digit (measured:
/// twice, from a fresh reference and from the cache); the band fails a 3 % error in the
/// indirect term on every scene (the planted defect below moves the means 0.5-1.7 %).
const METHOD_MEAN_BAND: f64 = 0.003;
/// Mean FLIP may exceed its measured value by this much.
const METHOD_FLIP_MARGIN: f64 = 0.003;

/// What RadioRay measured against Mitsuba (METHOD_MITSUBA_SPP spp, seed 0) at METHOD_WIDTH:
/// each channel's relative mean deviation and mean FLIP, per scene and indirect mode. The
/// test prints these lines as measured; a change of the method that moves them is
/// re-measured here on purpose, with the reason in its commit.
struct Measured {
    scene: &'static str,
    mode: IndirectMode,
    mean: [f64; 3],
    flip: f64,
}

const MEASURED: &[Measured] = &[
    Measured { scene: "builtin", mode: IndirectMode::Face, mean: [-0.00822, -0.00792, -0.01703], flip: 0.1575 },
    Measured { scene: "builtin", mode: IndirectMode::Patch, mean: [-0.02260, -0.02447, -0.02878], flip: 0.0560 },
    Measured { scene: "builtin", mode: IndirectMode::Vertex, mean: [-0.00780, -0.00987, -0.01787], flip: 0.1330 },
    Measured { scene: "builtin", mode: IndirectMode::Gather, mean: [-0.01352, -0.01608, -0.02427], flip: 0.1120 },
    Measured { scene: "builtin", mode: IndirectMode::Paper, mean: [0.07934, 0.05453, 0.03189], flip: 0.2432 },
    Measured { scene: "builtin", mode: IndirectMode::None, mean: [-0.27563, -0.23915, -0.17034], flip: 0.4050 },
    Measured { scene: "lamp_shade_room", mode: IndirectMode::Face, mean: [-0.05462, -0.05576, -0.05458], flip: 0.1601 },
    Measured {
        scene: "lamp_shade_room",
        mode: IndirectMode::Patch,
        mean: [-0.00127, -0.00365, -0.00321],
        flip: 0.1037,
    },
    Measured {
        scene: "lamp_shade_room",
        mode: IndirectMode::Vertex,
        mean: [-0.03455, -0.03433, -0.03178],
        flip: 0.1432,
    },
    Measured {
        scene: "lamp_shade_room",
        mode: IndirectMode::Gather,
        mean: [-0.03632, -0.03381, -0.02770],
        flip: 0.1247,
    },
    Measured {
        scene: "lamp_shade_room",
        mode: IndirectMode::Paper,
        mean: [-0.16650, -0.14250, -0.10573],
        flip: 0.2672,
    },
    Measured { scene: "lamp_shade_room", mode: IndirectMode::None, mean: [-0.60226, -0.58063, -0.55451], flip: 0.7362 },
    Measured { scene: "fig3_spheres", mode: IndirectMode::Face, mean: [-0.01624, -0.01425, -0.01310], flip: 0.1498 },
    // Re-measured for the caustic map (the glass sphere's caustic kept where it lands, no
    // longer spread over the table's cells): +3.4 % -> +2.3 %, FLIP 0.0750 -> 0.0677; and
    // for the patch links (the table beside the spheres' feet) and the spheres' own cells:
    // +2.2 % -> +2.6 %, FLIP 0.0677 -> 0.0604.
    Measured { scene: "fig3_spheres", mode: IndirectMode::Patch, mean: [0.02568, 0.02757, 0.02876], flip: 0.0604 },
    Measured { scene: "fig3_spheres", mode: IndirectMode::Vertex, mean: [-0.01040, -0.00789, -0.00651], flip: 0.1396 },
    Measured { scene: "fig3_spheres", mode: IndirectMode::Gather, mean: [-0.01216, -0.00947, -0.00696], flip: 0.1418 },
    Measured { scene: "fig3_spheres", mode: IndirectMode::Paper, mean: [-0.14831, -0.13987, -0.13100], flip: 0.2363 },
    Measured { scene: "fig3_spheres", mode: IndirectMode::None, mean: [-0.42221, -0.42376, -0.41922], flip: 0.5063 },
    Measured { scene: "fig4_mirrors", mode: IndirectMode::Face, mean: [-0.14285, -0.14340, -0.14034], flip: 0.2529 },
    // Re-measured for the caustic map (was -7.587 %, -8.409 %, -9.364 %, FLIP 0.1082), and
    // for the patch links and the curved faces' cells (-7.589 %, ..., FLIP 0.1079 -> 0.1007).
    Measured { scene: "fig4_mirrors", mode: IndirectMode::Patch, mean: [-0.07440, -0.08288, -0.09276], flip: 0.1007 },
    Measured { scene: "fig4_mirrors", mode: IndirectMode::Vertex, mean: [-0.12282, -0.12542, -0.12622], flip: 0.2162 },
    Measured { scene: "fig4_mirrors", mode: IndirectMode::Gather, mean: [-0.12306, -0.12486, -0.12524], flip: 0.1798 },
    Measured { scene: "fig4_mirrors", mode: IndirectMode::Paper, mean: [-0.19829, -0.18755, -0.17173], flip: 0.2978 },
    Measured { scene: "fig4_mirrors", mode: IndirectMode::None, mean: [-0.39589, -0.35860, -0.31492], flip: 0.6880 },
];

/// The failures of one render against the measured row, and the line that measures it.
fn method_verdict(
    scene: &str,
    mode: IndirectMode,
    ours: &[[f32; 3]],
    theirs: &[[f32; 3]],
    width: u32,
) -> (Vec<String>, String) {
    let height = ours.len() as u32 / width;
    let (a, b) = (mean(ours), mean(theirs));
    let deviation: [f64; 3] = std::array::from_fn(|c| if b[c] < BLACK { 0.0 } else { a[c] / b[c] - 1.0 });
    let flip = radioray::bench::metrics::flip_mean(ours, theirs, width, height);
    let line = format!(
        "    Measured {{ scene: {scene:?}, mode: IndirectMode::{mode:?}, mean: [{:.5}, {:.5}, {:.5}], flip: {flip:.4} }},",
        deviation[0], deviation[1], deviation[2]
    );
    let mut failures = Vec::new();
    let Some(row) = MEASURED.iter().find(|m| m.scene == scene && m.mode == mode) else {
        failures.push(format!("{scene} {mode:?}: no measured row (add the line printed above)"));
        return (failures, line);
    };
    for c in 0..3 {
        if b[c] < BLACK {
            if a[c] >= BLACK {
                failures.push(format!("{scene} {mode:?}: channel {c}: ours {:.3e}, Mitsuba black", a[c]));
            }
        } else if (deviation[c] - row.mean[c]).abs() > METHOD_MEAN_BAND {
            failures.push(format!(
                "{scene} {mode:?}: channel {c}: mean {:+.3} % from Mitsuba's, measured {:+.3} % (band {} %)",
                100.0 * deviation[c],
                100.0 * row.mean[c],
                100.0 * METHOD_MEAN_BAND
            ));
        }
    }
    if flip > row.flip + METHOD_FLIP_MARGIN {
        failures.push(format!(
            "{scene} {mode:?}: mean FLIP {flip:.4} against Mitsuba, measured {:.4} (margin {METHOD_FLIP_MARGIN})",
            row.flip
        ));
    }
    (failures, line)
}

#[test]
fn radioray_agrees_with_mitsuba_as_measured_in_every_indirect_mode() {
    let Some(m) = mitsuba_scripts() else { return };
    let Some(mut renderer) = common::renderer() else { return };
    let (mut failures, mut lines, mut planted) = (Vec::new(), Vec::new(), Vec::new());
    for spec in METHOD_SCENES {
        let (s, name) = shipped_scene(spec, METHOD_WIDTH);
        let theirs = mitsuba_image(&m, &s, &format!("method-{name}"), METHOD_MITSUBA_SPP);
        let mut session = Session::new(&mut *renderer, &s).expect("prepare");
        let mut render = |indirect: IndirectMode, scale: f32| {
            let radiosity = RadiositySettings { indirect, inject_indirect_scale: scale, ..Default::default() };
            let options = FrameOptions { radiosity, ..Default::default() };
            session.render(&s.camera, &s.settings, &options).unwrap_or_else(|e| panic!("{name}: {e}")).pixels
        };
        for mode in METHOD_MODES {
            let (f, line) = method_verdict(&name, mode, &render(mode, 1.0), &theirs, METHOD_WIDTH);
            failures.extend(f);
            lines.push(line);
        }
        // Planted defect: the indirect term 3 % too bright, and too dark, on faces and on patches.
        for mode in [IndirectMode::Face, IndirectMode::Patch] {
            for scale in [1.03f32, 0.97] {
                let (f, _) = method_verdict(&name, mode, &render(mode, scale), &theirs, METHOD_WIDTH);
                planted.push((format!("{name}: {mode:?} indirect x{scale}"), f));
            }
        }
        assert_eq!(session.pass1_runs(), 1, "{name}: every mode and scale reads the one pass 1");
        drop(session);
        common::assert_no_validation_messages();
    }
    eprintln!("RadioRay against Mitsuba ({METHOD_MITSUBA_SPP} spp), {METHOD_WIDTH} pixels wide:\n{}", lines.join("\n"));
    for (what, f) in &planted {
        eprintln!("planted {what}: {}", if f.is_empty() { "passed".to_string() } else { f.join("; ") });
    }
    assert!(failures.is_empty(), "RadioRay moved from what was measured against Mitsuba:\n{}", failures.join("\n"));
    let unseen: Vec<&String> = planted.iter().filter(|(_, f)| f.is_empty()).map(|(w, _)| w).collect();
    assert!(unseen.is_empty(), "a 3 % error in the indirect term passed the check: {unseen:?}");
}

/// `--indirect adaptive` converges: on ADAPTIVE_SCENES, at ADAPTIVE_SPP and 4× that (one
/// render, or 4 progressive frames as the viewer sums them), the relMSE against Mitsuba
/// falls to at most ADAPTIVE_RATIO of itself (an unbiased estimate's falls to 1/4; a method
/// with an error floor, `patch`'s, stays near 1: on fig3_spheres it fails so, which the test
/// asserts too), also with the model it corrects made wrong (pass 1's photons halved). In
/// the Cornell box (the issue's target) the image mean at 4× is within MEAN_TOLERANCE of
/// Mitsuba's in every channel too. Glass spheres under area lights (their caustics found by
/// the paths) are judged by the ratio only: at 32 spp their rare bright caustic paths move
/// the image mean by ±2 % between seeds (measured: +0.48 % in one render, -1.6 % in 4
/// frames), so a 0.5 % band there would judge luck. The lamp-shade scenes converge too but
/// slowly (a bright shade seen through its opening: rare paths of large weight, as for any
/// path tracer), past what a test can wait for; the closing note gives their numbers.
const ADAPTIVE_SCENES: &[(&str, bool)] = &[("builtin", true), ("scenes/paper/fig3_spheres.toml", false)];
const ADAPTIVE_SPP: u32 = 8;
/// The issue's targets (not to be widened).
const ADAPTIVE_RATIO: f64 = 0.4;

#[test]
fn adaptive_converges_to_mitsuba_whatever_its_model() {
    let Some(m) = mitsuba_scripts() else { return };
    let Some(mut renderer) = common::renderer() else { return };
    let (mut failures, mut lines, mut floors) = (Vec::new(), Vec::new(), Vec::new());
    for &(spec, judge_mean) in ADAPTIVE_SCENES {
        let (s, name) = shipped_scene(spec, METHOD_WIDTH);
        let theirs = mitsuba_image(&m, &s, &format!("method-{name}"), METHOD_MITSUBA_SPP);
        let mut session = Session::new(&mut *renderer, &s).expect("prepare");
        let buffer = radioray::gpu::Buffer::storage(
            &session.renderer().ctx,
            "progressive frame",
            s.camera.width as u64 * s.camera.height as u64 * 16,
        )
        .expect("buffer");
        let hidden = indicatif::ProgressBar::hidden();
        // One render at `spp`, or the mean of `frames` progressive frames at `spp` (what the
        // viewer shows after that many frames of a camera at rest).
        let mut image = |indirect: IndirectMode, scale: f32, spp: u32, frames: u32| {
            let radiosity = RadiositySettings { indirect, inject_indirect_scale: scale, ..Default::default() };
            let options = FrameOptions { radiosity, progress: false, ..Default::default() };
            let settings = RenderSettings { spp, ..s.settings.clone() };
            if frames == 1 {
                return session.render(&s.camera, &settings, &options).unwrap_or_else(|e| panic!("{name}: {e}")).pixels;
            }
            let mut sum = vec![[0.0f32; 3]; (s.camera.width * s.camera.height) as usize];
            for pass in 0..frames {
                session.trace(&s.camera, &settings, &options, pass, &buffer, &hidden).expect("trace");
                let raw: Vec<[f32; 4]> = buffer.read_as(&session.renderer().ctx).expect("read");
                sum.iter_mut().zip(&raw).for_each(|(s, p)| (0..3).for_each(|c| s[c] += p[c] / frames as f32));
            }
            sum
        };
        let relmse = |ours: &[[f32; 3]]| radioray::bench::metrics::relmse(ours, &theirs);
        for (mode, scale, frames) in [
            (IndirectMode::Adaptive, 1.0f32, 1u32),
            (IndirectMode::Adaptive, 0.5, 1),
            (IndirectMode::Adaptive, 1.0, 4),
            (IndirectMode::Patch, 1.0, 1),
        ] {
            let low = image(mode, scale, ADAPTIVE_SPP, 1);
            // 4x the samples: one render at 4x spp, or 4 progressive frames.
            let high =
                if frames == 1 { image(mode, scale, 4 * ADAPTIVE_SPP, 1) } else { image(mode, scale, ADAPTIVE_SPP, 4) };
            let ratio = relmse(&high) / relmse(&low);
            let (a, b) = (mean(&high), mean(&theirs));
            let deviation: [f64; 3] = std::array::from_fn(|c| if b[c] < BLACK { 0.0 } else { a[c] / b[c] - 1.0 });
            let how = if frames == 1 { format!("at {}", 4 * ADAPTIVE_SPP) } else { format!("in {frames} frames") };
            lines.push(format!(
                "{name:<16} {mode:?} model x{scale}: relMSE {:.3e} at {ADAPTIVE_SPP} spp, {:.3e} {how} (ratio {ratio:.3}); \
                 mean {:+.3} % {:+.3} % {:+.3} %",
                relmse(&low),
                relmse(&high),
                100.0 * deviation[0],
                100.0 * deviation[1],
                100.0 * deviation[2]
            ));
            if mode == IndirectMode::Patch {
                // The planted defect: a method that does not converge must fail the ratio.
                floors.push((name.clone(), ratio));
                continue;
            }
            if ratio > ADAPTIVE_RATIO {
                failures
                    .push(format!("{name} (model x{scale}): relMSE ratio {ratio:.3} {how} (limit {ADAPTIVE_RATIO})"));
            }
            for c in 0..3 {
                if judge_mean && deviation[c].abs() > MEAN_TOLERANCE {
                    failures.push(format!(
                        "{name} (model x{scale}): channel {c}: mean {:+.3} % from Mitsuba's (limit {} %)",
                        100.0 * deviation[c],
                        100.0 * MEAN_TOLERANCE
                    ));
                }
            }
        }
        drop(buffer);
        drop(session);
        common::assert_no_validation_messages();
    }
    eprintln!(
        "--indirect adaptive against Mitsuba ({METHOD_MITSUBA_SPP} spp), {METHOD_WIDTH} pixels wide:\n{}",
        lines.join("\n")
    );
    assert!(failures.is_empty(), "--indirect adaptive does not converge to Mitsuba's image:\n{}", failures.join("\n"));
    let fig3 = floors.iter().find(|(name, _)| name == "fig3_spheres").expect("fig3_spheres was rendered");
    assert!(fig3.1 > ADAPTIVE_RATIO, "`patch`, which has an error floor, passed the convergence check: {fig3:?}");
}

// ---------------------------------------------------------------------------------------
// The commands a user runs with the peer
// ---------------------------------------------------------------------------------------

/// `radioray export-mitsuba` from the command line, rendered by Mitsuba here (never from a
/// shipped reference): the same files as the library's export of the same scene (the same
/// reference key), and the same image as that reference, which the repository ships
/// (ci/mitsuba/references): so a shipped reference is what Mitsuba renders. Not black.
#[test]
fn export_mitsuba_from_the_command_line_renders_in_mitsuba() {
    let Some(m) = mitsuba_scripts() else { return };
    let dir = work_dir("cli-export-soft_shadow");
    let _ = std::fs::remove_dir_all(&dir);
    let (w, h, spp) = ("48", "36", 256);
    let out = common::radioray(&[
        "export-mitsuba",
        common::repo_path("scenes/soft_shadow.toml").to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--width",
        w,
        "--height",
        h,
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let live_cache = work_dir("cli-export-live-cache");
    let _ = std::fs::remove_dir_all(&live_cache);
    let live = radioray::peer::Mitsuba { shipped: None, ..m.clone() };
    let answer = live
        .reference(&dir, spp, 0, &live_cache, false)
        .unwrap_or_else(|e| panic!("Mitsuba on the command line's export: {e}"));
    assert!(answer.rendered, "rendered here, not read from a cache: {answer:?}");
    let (_, _, theirs) = radioray::image_io::read_rgb(&answer.exr).expect("the EXR");
    let mut s = scene::load_scene(&common::repo_path("scenes/soft_shadow.toml")).expect("scene");
    (s.camera.width, s.camera.height) = (48, 36);
    let library_dir = work_dir("library-export-soft_shadow");
    let _ = std::fs::remove_dir_all(&library_dir);
    radioray::peer::export_to_dir(&s, &library_dir).expect("export");
    let library = m
        .reference(&library_dir, spp, 0, &common::repo_path("target/peer-test/cache"), false)
        .unwrap_or_else(|e| panic!("Mitsuba on the library's export: {e}"));
    assert_eq!(answer.key, library.key, "the command line's export differs from the library's");
    let (_, _, library_image) = radioray::image_io::read_rgb(&library.exr).expect("the EXR");
    assert!(mean(&theirs).min_element() > 0.01, "Mitsuba's render of the export is black: {}", mean(&theirs));
    // Bit for bit on the machine that rendered the shipped one; another CPU's vector width
    // may round otherwise, so: the same image to within rounding.
    let (a, b) = (mean(&theirs), mean(&library_image));
    let flip = radioray::bench::metrics::flip_mean(&theirs, &library_image, 48, 36);
    assert!(
        ((a - b) / b).abs().max_element() < 1e-4 && flip < 0.005,
        "Mitsuba renders the export otherwise than the reference for its key ({}): means {a} and {b}, FLIP {flip}",
        library.exr.display()
    );
}

/// `radioray bench --preset quick` end to end on a small image of the built-in box: the
/// sweep (every configuration, its CSV, charts and Pareto fronts), the throughput figures
/// and the rays bench with Mitsuba's rows (the full preset at 64 pixels takes minutes;
/// measured 386 s at 16 pixels wide with both scenes, 50 s like this).
#[test]
fn bench_quick_preset_runs_end_to_end() {
    if mitsuba_scripts().is_none() || common::gpu_tests_skipped() {
        return;
    }
    let out = work_dir("bench-quick");
    let _ = std::fs::remove_dir_all(&out);
    let cache = out.join("mitsuba-cache");
    let result = common::radioray(&[
        "bench",
        "--preset",
        "quick",
        "--scene",
        "builtin",
        "--width",
        "8",
        "--runs",
        "3",
        "--reference-spp",
        "64",
        "--rays",
        "4096",
        "--mitsuba-cache",
        cache.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let said = format!("{}{}", String::from_utf8_lossy(&result.stdout), String::from_utf8_lossy(&result.stderr));
    assert!(result.status.success(), "radioray bench --preset quick: {said}");
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}\n{said}"));
    let bench = read("bench.csv");
    let configs =
        radioray::bench::presets::Preset::new(radioray::bench::presets::PresetName::Quick).configurations().len();
    assert_eq!(bench.lines().count(), 1 + configs, "a header and the quick preset's {configs} configurations: {bench}");
    assert!(configs >= 95, "the quick preset lost configurations: {configs}");
    assert!(read("pareto.md").contains("cornell"), "pareto.md names the scene");
    for chart in ["cornell-relmse.png", "cornell-flip.png", "throughput.png"] {
        let (w, h) = image::image_dimensions(out.join(chart)).unwrap_or_else(|e| panic!("{chart}: {e}"));
        assert!(w >= 400 && h >= 300, "{chart}: {w}x{h}");
    }
    assert!(read("throughput.csv").lines().count() > 1, "throughput.csv has rows");
    let rays = read("rays.csv");
    for traversal in ["bvh", "mitsuba"] {
        assert!(rays.lines().filter(|l| l.contains(traversal)).count() >= 2, "rays.csv lacks {traversal} rows: {rays}");
    }
}

/// Mitsuba's path depth at which glass_tir's light has converged and its trapped paths
/// have not yet leaked. Measured, our (unbounded) path tracer's means against Mitsuba's at
/// 32 × 24, 16384 spp: max_depth 12 +2.5 %, 16 +0.8 %, 20 +0.3 %, 24 +0.0 %, 30 −0.2 %,
/// unbounded −7.2 %: Mitsuba converges onto ours and then leaps past it.
const GLASS_TIR_MITSUBA_DEPTH: u32 = 24;

/// glass_tir, where Mitsuba's unbounded paths are wrong (README, "glass_tir: Mitsuba is
/// wrong": its paths trapped by total internal reflection drift out by float error and
/// Russian roulette gives the few survivors large weights): our path tracer against
/// Mitsuba bounded at GLASS_TIR_MITSUBA_DEPTH, every channel's mean within MEAN_TOLERANCE;
/// the same check against Mitsuba unbounded must fail (the whole −7 % is light Mitsuba
/// finds past that depth). No FLIP bound: at this budget both are noise-limited there.
#[test]
fn glass_tir_agrees_with_mitsuba_bounded_where_its_trapped_paths_leak() {
    let Some(m) = mitsuba_scripts() else { return };
    let (s, _) = shipped_scene("scenes/stress/glass_tir.toml", WIDTH);
    let Some(ours) = ours(&s, OURS_SPP) else { return };
    let theirs = |max_depth: Option<u32>, name: &str| {
        let dir = work_dir(name);
        let _ = std::fs::remove_dir_all(&dir);
        radioray::peer::export_to_dir_with(&s, &dir, &radioray::peer::ExportOptions { max_depth }).expect("export");
        let answer = m
            .reference(&dir, MITSUBA_SPP, 0, &common::repo_path("target/peer-test/cache"), false)
            .unwrap_or_else(|e| panic!("{name}: Mitsuba: {e}"));
        radioray::image_io::read_rgb(&answer.exr).expect("the EXR").2
    };
    let deviation = |theirs: &[[f32; 3]]| {
        let (a, b) = (mean(&ours), mean(theirs));
        [a.x / b.x - 1.0, a.y / b.y - 1.0, a.z / b.z - 1.0]
    };
    let bounded = deviation(&theirs(Some(GLASS_TIR_MITSUBA_DEPTH), "glass_tir-bounded"));
    let unbounded = deviation(&theirs(None, "glass_tir-unbounded"));
    let pct = |d: [f64; 3]| format!("{:+.3} % {:+.3} % {:+.3} %", 100.0 * d[0], 100.0 * d[1], 100.0 * d[2]);
    eprintln!(
        "glass_tir, our path tracer ({OURS_SPP} spp) against Mitsuba ({MITSUBA_SPP} spp) at max_depth \
         {GLASS_TIR_MITSUBA_DEPTH}: {}; unbounded: {}",
        pct(bounded),
        pct(unbounded)
    );
    assert!(bounded.iter().all(|d| d.abs() <= MEAN_TOLERANCE), "glass_tir against Mitsuba bounded: {}", pct(bounded));
    assert!(
        unbounded.iter().any(|d| d.abs() > MEAN_TOLERANCE),
        "glass_tir against Mitsuba unbounded passed too ({}): the check sees nothing",
        pct(unbounded)
    );
}

// ---------------------------------------------------------------------------------------
// Caustics against Mitsuba's particle tracer
// ---------------------------------------------------------------------------------------

const CAUSTIC_WIDTH: u32 = 80;
const CAUSTIC_MITSUBA_SPP: u32 = 4096;
/// relMSE over the pixels the particle-tracer reference holds every path of (where the
/// camera sees the floor): measured 0.0076 at the default seed, 0.0070-0.0076 over seeds
/// 0-3; without the caustic map (the caustic binned on the patches under it) 0.0094-0.0128.
/// (Before the patch cells were smoothed for their noise: 0.0074-0.0083 and 0.0109-0.0141.)
const CAUSTIC_RELMSE: f64 = 0.0085;
/// Mean FLIP there: measured 0.0610 (0.0579-0.0633 over seeds). Without the map it is no
/// worse since the cells are smoothed (0.0571-0.0592): the map's kernels keep the focus,
/// which relMSE sees, and add grain, which FLIP sees; only relMSE tells the two apart.
const CAUSTIC_FLIP: f64 = 0.0675;
/// Each channel's mean there: measured within ±0.5 % over seeds.
const CAUSTIC_MEAN: f64 = 0.01;

/// (relMSE, FLIP, worst channel mean deviation) of `ours` against the reference inside
/// its mask.
fn caustic_metrics(ours: &[[f32; 3]], reference: &[[f32; 3]], mask: &[[f32; 3]], width: u32) -> (f64, f64, f64) {
    use radioray::bench::metrics::{flip_mean, inside_mask, masked, relmse};
    let (judged, share) = masked(ours, reference, mask);
    let height = ours.len() as u32 / width;
    let inside = |img: &[[f32; 3]], c: usize| -> f64 {
        img.iter().zip(mask).filter(|(_, m)| inside_mask(m)).map(|(p, _)| p[c] as f64).sum()
    };
    let mean = (0..3).map(|c| (inside(ours, c) / inside(reference, c) - 1.0).abs()).fold(0.0, f64::max);
    (relmse(&judged, reference) / share, flip_mean(&judged, reference, width, height) / share, mean)
}

/// A point light's caustic through a glass ball (scenes/caustics.toml) against Mitsuba's
/// particle tracer, which, unlike a path tracer, finds it: on the floor the camera sees,
/// the default render (patches and the caustic map) is within what was measured. Planted
/// defect: with the caustic spread over the patches it landed in (`--no-caustic-map`, the
/// term before the map) the same check fails (by relMSE).
#[test]
fn a_point_lights_caustic_agrees_with_mitsubas_particle_tracer() {
    let Some(m) = mitsuba_scripts() else { return };
    let Some(mut renderer) = common::renderer() else { return };
    let (s, name) = shipped_scene("scenes/caustics.toml", CAUSTIC_WIDTH);
    let dir = work_dir(&format!("light-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    radioray::peer::export_to_dir(&s, &dir).expect("export");
    let answer = m
        .light_reference(&dir, CAUSTIC_MITSUBA_SPP, 0, &common::repo_path("target/peer-test/cache"))
        .unwrap_or_else(|e| panic!("{name}: Mitsuba: {e}"));
    assert_eq!(answer.reference, "light");
    let (_, _, theirs) = radioray::image_io::read_rgb(&answer.exr).expect("the EXR");
    let mask_path = answer.mask.expect("a light reference names its mask");
    let (_, _, mask) = radioray::image_io::read_rgb(&mask_path).expect("the mask");
    let floor = mask.iter().filter(|p| radioray::bench::metrics::inside_mask(p)).count();
    assert!(floor > mask.len() / 2, "{name}: the camera sees the floor in most pixels: {floor} of {}", mask.len());

    let mut session = Session::new(&mut *renderer, &s).expect("prepare");
    let mut render = |caustic_map: bool| {
        let radiosity = RadiositySettings { caustic_map, ..Default::default() };
        let options = FrameOptions { radiosity, ..Default::default() };
        session.render(&s.camera, &s.settings, &options).unwrap_or_else(|e| panic!("{name}: {e}")).pixels
    };
    let (with, without) = (render(true), render(false));
    drop(session);
    common::assert_no_validation_messages();
    let verdict = |(relmse, flip, mean): (f64, f64, f64)| {
        let mut failures = Vec::new();
        if relmse > CAUSTIC_RELMSE {
            failures.push(format!("relMSE {relmse:.5} > {CAUSTIC_RELMSE}"));
        }
        if flip > CAUSTIC_FLIP {
            failures.push(format!("FLIP {flip:.4} > {CAUSTIC_FLIP}"));
        }
        if mean > CAUSTIC_MEAN {
            failures.push(format!("a channel's mean {:.2} % off", 100.0 * mean));
        }
        failures
    };
    let (ours, planted) = (
        caustic_metrics(&with, &theirs, &mask, CAUSTIC_WIDTH),
        caustic_metrics(&without, &theirs, &mask, CAUSTIC_WIDTH),
    );
    eprintln!("{name} against Mitsuba's particle tracer ({CAUSTIC_MITSUBA_SPP} spp), on the floor: caustic map {ours:?}, without {planted:?}");
    let failures = verdict(ours);
    assert!(failures.is_empty(), "{name}: the caustic moved from what was measured: {}", failures.join("; "));
    assert!(!verdict(planted).is_empty(), "{name}: the caustic binned on patches passed the check: {planted:?}");
}
