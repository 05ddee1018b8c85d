//! The native scene format from the outside: the shipped scenes parse, and every kind of
//! bad input gives an `Error::Input` whose message names the file, the object and the
//! fault. No GPU needed.

use std::path::{Path, PathBuf};

use radioray::scene::{cornell_box, load_scene, parse_scene, Scene, Shape};
use radioray::Error;

const FILE: &str = "test.toml";

/// A small valid scene that the bad inputs below are edits of.
const BASE: &str = r#"
[camera]
eye = [0, 1, -5]
target = [0, 1, 0]
up = [0, 1, 0]
fov_y_deg = 40
width = 64
height = 48

[materials.white]
diffuse = [0.7, 0.7, 0.7]

[materials.lamp]
emission = [10, 10, 10]

[[objects]]
name = "floor"
type = "quad"
material = "white"
origin = [-2, 0, -2]
edge_u = [0, 0, 4]
edge_v = [4, 0, 0]

[[objects]]
name = "ball"
type = "sphere"
material = "white"
center = [0, 1, 0]
radius = 1
"#;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// `BASE` with `from` replaced by `to`; panics if `from` is not there, so a test
/// cannot pass by editing nothing.
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in the base scene");
    BASE.replacen(from, to, 1)
}

/// `BASE` plus one more `[[objects]]` entry.
fn with_object(object: &str) -> String {
    format!("{BASE}\n[[objects]]\n{object}\n")
}

/// The message of the input error `text` must give; fails on success or another variant.
fn message(text: &str) -> String {
    match parse_scene(text, FILE) {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(Error::Input(m)) => m,
        Err(e) => panic!("not an input error: {e:?}"),
    }
}

/// Asserts that the message for `text` names the file and contains every part.
fn rejects(text: &str, parts: &[&str]) {
    let m = message(text);
    // Shown with `--nocapture`, to read what users will see.
    eprintln!("{m}\n");
    assert!(m.starts_with(&format!("{FILE}: ")), "message does not start with the file name: {m}");
    for part in parts {
        assert!(m.contains(part), "message lacks {part:?}: {m}");
    }
}

fn parses(text: &str) -> Scene {
    parse_scene(text, FILE).unwrap_or_else(|e| panic!("rejected a good scene: {e}\n{text}"))
}

// ---- good input ----

#[test]
fn cornell_box_parses() {
    for scene in [cornell_box(), load_scene(&repo("scenes/cornell.toml")).expect("file parses")] {
        assert_eq!(scene.objects.len(), 8);
        assert_eq!(scene.materials.len(), 4);
        assert!(scene.point_lights.is_empty());
        assert_eq!((scene.camera.width, scene.camera.height), (256, 256));
        let light = scene.objects.iter().find(|o| o.name == "light").expect("a light object");
        assert!(scene.materials[light.material].is_emissive());
        let Shape::Quad { edge_u, edge_v, .. } = light.shape else { panic!("the light is a quad") };
        assert!(edge_u.cross(edge_v).normalize().y < -0.999, "the light faces down");
        let emitters = scene.objects.iter().filter(|o| scene.materials[o.material].is_emissive());
        assert_eq!(emitters.count(), 1);
    }
    assert_eq!(cornell_box().origin, "<built-in Cornell box>");
}

#[test]
fn shipped_scenes_parse() {
    // Every .toml under scenes/, so a scene added later cannot be left unchecked.
    let mut pending = vec![repo("scenes")];
    let mut count = 0;
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir).expect("scenes/ exists").flatten() {
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
                assert!(scene.origin.ends_with(path.file_name().unwrap().to_str().unwrap()));
                count += 1;
            }
        }
    }
    assert!(count >= 20, "only {count} scenes found under scenes/");
}

/// The example in README.md parses and uses every object type, so the
/// documentation cannot drift from the parser.
#[test]
fn docs_example_parses() {
    let doc = std::fs::read_to_string(repo("README.md")).expect("docs exist");
    let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let end = start + doc[start..].find("```").expect("the block ends");
    let scene = parses(&doc[start..end]);
    for kind in ["quad", "polygon", "mesh", "sphere", "cylinder", "box"] {
        assert!(
            scene.objects.iter().any(|o| format!("{:?}", o.shape).to_lowercase().starts_with(kind)),
            "the docs example has no {kind}"
        );
    }
    assert!(!scene.point_lights.is_empty());
}

#[test]
fn integers_parse_as_floats_and_defaults_apply() {
    let scene = parses(&with_object(
        "type = \"cylinder\"\nmaterial = \"white\"\nbase = [1, 0, 0]\ntop = [1, 2, 0]\nradius = 0.5",
    ));
    assert_eq!(scene.camera.eye, glam::Vec3::new(0.0, 1.0, -5.0));
    assert_eq!(scene.camera.fov_y_deg, 40.0);
    assert_eq!(scene.objects[2].name, "cylinder #3", "unnamed objects count from 1");
    assert!(matches!(scene.objects[2].shape, Shape::Cylinder { caps: true, .. }));
    let defaults = radioray::scene::RenderSettings::default();
    assert_eq!(scene.settings.spp, defaults.spp);
    assert_eq!(scene.settings.shadow_rays, defaults.shadow_rays);
    let lamp = scene.materials.iter().find(|m| m.name == "lamp").expect("lamp");
    assert_eq!((lamp.diffuse, lamp.ior), (glam::Vec3::ZERO, 1.5));
}

#[test]
fn render_settings_are_read() {
    let scene = parses(&format!(
        "{BASE}\n[render]\nspp = 9\nmax_depth = 2\nseed = 7\nform_factor = \"analytic\"\nshadow_rays = 3\nexposure = -1"
    ));
    let s = scene.settings;
    assert_eq!((s.spp, s.max_depth, s.seed, s.shadow_rays, s.exposure), (9, 2, 7, 3, -1.0));
    assert_eq!(s.form_factor, radioray::scene::FormFactorEstimator::Analytic);
}

// ---- the file ----

#[test]
fn missing_file() {
    let path = repo("scenes/no_such_scene.toml");
    let Err(Error::Input(m)) = load_scene(&path) else { panic!("a missing file must be an input error") };
    assert!(m.contains("no_such_scene.toml") && m.contains("cannot read"), "{m}");
}

#[test]
fn not_toml() {
    rejects(&edit("width = 64", "width = = 64"), &["line 7", "column"]);
    rejects("this is not toml", &["line 1, column"]);
}

#[test]
fn wrong_type_has_line_and_column() {
    rejects(&edit("radius = 1", "radius = \"big\""), &["line 29, column 10", "radius = \"big\"", "invalid type"]);
    rejects(&edit("width = 64", "width = -64"), &["line 7", "u32"]);
}

// ---- keys ----

#[test]
fn unknown_key_suggests_the_right_one() {
    rejects(&edit("radius = 1", "radus = 1"), &["object 'ball'", "unknown key 'radus'", "did you mean 'radius'?"]);
    rejects(&edit("fov_y_deg", "fov_deg"), &["camera", "'fov_deg'", "did you mean 'fov_y_deg'?"]);
    rejects(
        &edit("[materials.white]\n", "[materials.white]\ndifuse = [0, 0, 0]\n"),
        &["material 'white'", "'difuse'", "did you mean 'diffuse'?"],
    );
    rejects(&edit("[camera]", "[camra]"), &["unknown key 'camra'", "did you mean 'camera'?"]);
    // No suggestion when nothing is close, but the list of keys the object takes.
    rejects(&edit("radius = 1", "colour = 1"), &["object 'ball'", "'colour'", "center, radius"]);
    // A key that belongs to another object type.
    rejects(
        &edit("radius = 1", "radius = 1\nedge_u = [1, 0, 0]"),
        &["object 'ball'", "'edge_u'", "the keys of a sphere are"],
    );
}

#[test]
fn unknown_type_and_missing_keys() {
    rejects(
        &edit("type = \"sphere\"", "type = \"shpere\""),
        &["object 'ball'", "unknown type 'shpere'", "did you mean 'sphere'?"],
    );
    rejects(&edit("radius = 1\n", ""), &["object 'ball'", "missing key 'radius'"]);
    rejects(&edit("height = 48\n", ""), &["camera", "missing key 'height'"]);
    rejects(&edit("name = \"ball\"\ntype = \"sphere\"\n", ""), &["object 'object #2'", "missing key 'type'"]);
}

#[test]
fn unknown_material_lists_known_ones() {
    rejects(
        &edit("material = \"white\"\ncenter", "material = \"whte\"\ncenter"),
        &["object 'ball'", "unknown material 'whte'", "did you mean 'white'?", "known materials: lamp, white"],
    );
}

// ---- numbers ----

#[test]
fn negative_number() {
    rejects(
        &edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [0.7, -0.1, 0.7]"),
        &["material 'white'", "diffuse", "-0.1 in the green channel", "≥ 0"],
    );
    rejects(&edit("emission = [10, 10, 10]", "emission = [10, 10, -1]"), &["material 'lamp'", "emission", "blue"]);
    rejects(
        &format!("{BASE}\n[[point_lights]]\nname = \"bulb\"\nposition = [0, 3, 0]\nintensity = [-5, 1, 1]"),
        &["point light 'bulb'", "intensity", "≥ 0"],
    );
    rejects(
        &edit("[materials.white]\n", "[materials.white]\nior = -1.5\n"),
        &["material 'white'", "ior = -1.5", "> 0"],
    );
}

#[test]
fn nan_number() {
    rejects(&edit("center = [0, 1, 0]", "center = [0, nan, 0]"), &["object 'ball'", "center", "NaN", "not a finite"]);
    rejects(&edit("fov_y_deg = 40", "fov_y_deg = nan"), &["camera", "fov_y_deg", "not a finite"]);
    rejects(&edit("edge_u = [0, 0, 4]", "edge_u = [0, 0, inf]"), &["object 'floor'", "edge_u", "not a finite"]);
}

#[test]
fn reflectance_above_one() {
    rejects(
        &edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [1.2, 0.7, 0.7]"),
        &["material 'white'", "diffuse is 1.2 in the red channel, must be ≤ 1"],
    );
}

#[test]
fn mix_weights_above_one() {
    rejects(
        &edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [0.7, 0.7, 0.7]\nmirror = [0.5, 0.2, 0.2]"),
        &["material 'white'", "weights diffuse + mirror + transmission sum to 1.2 in the red channel, must be ≤ 1"],
    );
    // Exactly 1 is fine, even where f32 rounds 0.7 + 0.3 above it.
    parses(&edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [0.7, 0.7, 0.7]\ntransmission = [0.3, 0.3, 0.3]"));
}

// ---- geometry ----

#[test]
fn zero_area_quad() {
    rejects(&edit("edge_v = [4, 0, 0]", "edge_v = [0, 0, 2]"), &["object 'floor'", "zero area"]);
    rejects(&edit("edge_v = [4, 0, 0]", "edge_v = [0, 0, 0]"), &["object 'floor'", "zero area"]);
}

#[test]
fn degenerate_mesh_triangle() {
    let mesh = "name = \"tri\"\ntype = \"mesh\"\nmaterial = \"white\"\n\
                vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]\ntriangles = [[0, 1, 2], [0, 1, 3]]";
    rejects(&with_object(mesh), &["object 'tri'", "triangle 1 [0, 1, 3]", "degenerate"]);
    rejects(&with_object(&mesh.replace("[0, 1, 3]", "[2, 2, 0]")), &["object 'tri'", "triangle 1", "degenerate"]);
    rejects(&with_object(&mesh.replace("[[0, 1, 2], [0, 1, 3]]", "[]")), &["object 'tri'", "no triangles"]);
}

#[test]
fn mesh_index_out_of_range() {
    let mesh = "name = \"tri\"\ntype = \"mesh\"\nmaterial = \"white\"\n\
                vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2], [0, 1, 3]]";
    rejects(&with_object(mesh), &["object 'tri'", "triangle 1", "index 3", "out of range", "3 vertices"]);
}

fn polygon(vertices: &str) -> String {
    with_object(&format!("name = \"panel\"\ntype = \"polygon\"\nmaterial = \"white\"\nvertices = {vertices}"))
}

#[test]
fn non_planar_polygon() {
    rejects(&polygon("[[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]]"), &["object 'panel'", "not planar", "vertex"]);
}

#[test]
fn non_convex_polygon() {
    rejects(&polygon("[[0, 0, 0], [2, 0, 0], [1, 0.5, 0], [1, 2, 0]]"), &["object 'panel'", "not convex", "vertex 2"]);
    // Same turns everywhere but twice around: a pentagram.
    let star = "[[1, 0, 0], [-0.809, 0.588, 0], [0.309, -0.951, 0], [0.309, 0.951, 0], [-0.809, -0.588, 0]]";
    rejects(&polygon(star), &["object 'panel'", "self-intersecting"]);
    rejects(&polygon("[[0, 0, 0], [1, 0, 0]]"), &["object 'panel'", "at least 3 vertices"]);
    let many: Vec<String> = (0..65)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 65.0;
            format!("[{}, {}, 1]", a.cos(), a.sin())
        })
        .collect();
    rejects(&polygon(&format!("[{}]", many.join(", "))), &["object 'panel'", "at most 64 vertices"]);
    // Either winding is a valid front; a convex polygon parses.
    parses(&polygon("[[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]]"));
}

#[test]
fn sphere_radius_not_positive() {
    rejects(&edit("radius = 1", "radius = 0"), &["object 'ball'", "radius = 0 must be > 0"]);
    rejects(&edit("radius = 1", "radius = -2.5"), &["object 'ball'", "radius = -2.5 must be > 0"]);
}

#[test]
fn other_degenerate_primitives() {
    let cyl =
        "name = \"pipe\"\ntype = \"cylinder\"\nmaterial = \"white\"\nbase = [1, 0, 0]\ntop = [1, 0, 0]\nradius = 0.5";
    rejects(&with_object(cyl), &["object 'pipe'", "base and top are the same point"]);
    let bx = "name = \"crate\"\ntype = \"box\"\nmaterial = \"white\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]";
    rejects(&with_object(bx), &["object 'crate'", "min.y = 0 is not less than max.y = 0"]);
}

#[test]
fn unnamed_object_is_named_by_type_and_position() {
    rejects(&edit("name = \"ball\"\n", "").replace("radius = 1", "radius = 0"), &["object 'sphere #2'", "radius"]);
}

// ---- camera and render settings ----

#[test]
fn camera_eye_equals_target() {
    rejects(&edit("target = [0, 1, 0]", "target = [0, 1, -5]"), &["camera", "eye and target are the same point"]);
}

#[test]
fn camera_up_parallel_to_view() {
    rejects(&edit("up = [0, 1, 0]", "up = [0, 0, 2]"), &["camera", "up = [0, 0, 2] is parallel to the view direction"]);
    rejects(&edit("up = [0, 1, 0]", "up = [0, 0, 0]"), &["camera", "up is the zero vector"]);
}

#[test]
fn camera_fov_out_of_range() {
    for fov in ["0", "180", "-10", "200"] {
        rejects(
            &edit("fov_y_deg = 40", &format!("fov_y_deg = {fov}")),
            &["camera", &format!("fov_y_deg = {fov} is outside the open interval (0, 180)")],
        );
    }
}

#[test]
fn camera_size_out_of_range() {
    rejects(&edit("width = 64", "width = 0"), &["camera", "width = 0 is out of range", "16384"]);
    rejects(&edit("width = 64", "width = 100000"), &["camera", "width = 100000 is out of range"]);
    rejects(&edit("height = 48", "height = 0"), &["camera", "height = 0"]);
}

#[test]
fn render_settings_out_of_range() {
    rejects(&format!("{BASE}\n[render]\nspp = 0"), &["render settings", "spp = 0 is out of range", "65536"]);
    rejects(&format!("{BASE}\n[render]\nmax_depth = 17"), &["render settings", "max_depth = 17"]);
    rejects(&format!("{BASE}\n[render]\nshadow_rays = 0"), &["render settings", "shadow_rays = 0"]);
    rejects(&format!("{BASE}\n[render]\nform_factor = \"aera\""), &["form_factor", "area"]);
    rejects(&format!("{BASE}\n[render]\nsamples = 4"), &["render settings", "'samples'"]);
}

// ---- sources and emitters ----

#[test]
fn emissive_sphere() {
    let lamp = edit("material = \"white\"\ncenter", "material = \"lamp\"\ncenter");
    rejects(
        &lamp,
        &["object 'ball'", "emissive spheres cannot light the scene: sources must be planar polygons; set source = false to keep it as a visible-only emitter"],
    );
    // Allowed as a visible-only emitter.
    let scene = parses(&lamp.replace("radius = 1", "radius = 1\nsource = false"));
    assert_eq!(scene.objects[1].source, Some(false));
}

#[test]
fn source_must_be_planar() {
    rejects(&edit("radius = 1", "radius = 1\nsource = true"), &["object 'ball'", "a source surface must be planar"]);
    // A non-emitting planar reflector may be a source.
    parses(&edit("edge_v = [4, 0, 0]", "edge_v = [4, 0, 0]\nsource = true"));
}

#[test]
fn emissive_polygon_vertex_limit() {
    let ring: Vec<String> = (0..9)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 9.0;
            format!("[{}, 2, {}]", a.cos(), -a.sin())
        })
        .collect();
    let lamp = with_object(&format!(
        "name = \"ring\"\ntype = \"polygon\"\nmaterial = \"lamp\"\nvertices = [{}]",
        ring.join(", ")
    ));
    rejects(&lamp, &["object 'ring'", "at most 8 vertices", "MAX_SOURCE_VERTICES", "has 9"]);
    parses(&lamp.replace("material = \"lamp\"", "material = \"white\""));
}

#[test]
fn no_objects() {
    let (head, _) = BASE.split_once("[[objects]]").expect("base has objects");
    rejects(head, &["no objects"]);
}
