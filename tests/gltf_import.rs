//! glTF 2.0 import from the outside: small files written by the tests (embedded base64
//! `.gltf`, `.gltf` + external `.bin`, binary `.glb`), each mapping rule of the README's
//! "glTF 2.0 import" section, the native `[[include]]`, every kind of bad file (an
//! `Error::Input` naming the file, the mesh or node and the fault), and a Cornell box
//! exported to glTF that must render like the native one (GPU).

mod common;
// Not tests/builder.rs: cargo would take that for a test binary of its own.
#[path = "gltf_import/builder.rs"]
mod builder;

use std::path::Path;

use builder::*;
use glam::Vec3;
use radioray::scene::{self, load_gltf, GltfOptions, Material, Object, Scene, Shape};
use radioray::Error;
use serde_json::json;

fn load(path: &Path) -> (Scene, Vec<String>) {
    load_gltf(path, &GltfOptions::default()).unwrap_or_else(|e| panic!("rejected {}: {e}", path.display()))
}

fn load_with_camera(path: &Path, camera: &str) -> radioray::Result<(Scene, Vec<String>)> {
    load_gltf(path, &GltfOptions { camera: Some(camera.to_string()) })
}

/// The input error for `path`, checked to name the file and contain every part.
fn rejects(path: &Path, parts: &[&str]) -> String {
    let m = match load_gltf(path, &GltfOptions::default()) {
        Ok(_) => panic!("accepted the bad file {}", path.display()),
        Err(Error::Input(m)) => m,
        Err(e) => panic!("not an input error: {e:?}"),
    };
    eprintln!("{m}\n");
    assert!(m.starts_with(&path.display().to_string()), "the message does not start with the file: {m}");
    for part in parts {
        assert!(m.contains(part), "the message lacks {part:?}: {m}");
    }
    m
}

fn object<'a>(scene: &'a Scene, name: &str) -> &'a Object {
    scene.objects.iter().find(|o| o.name == name).unwrap_or_else(|| {
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        panic!("no object '{name}'; the objects are {names:?}")
    })
}

fn mesh(o: &Object) -> (&[Vec3], &[[u32; 3]], &[[f32; 2]]) {
    match &o.shape {
        Shape::Mesh { vertices, triangles, uvs } => (vertices, triangles, uvs),
        other => panic!("{}: not a mesh: {other:?}", o.name),
    }
}

fn material<'a>(scene: &'a Scene, o: &Object) -> &'a Material {
    &scene.materials[o.material]
}

/// Front normals (b − a) × (c − a), normalized, of an object's triangles.
fn normals(o: &Object) -> Vec<Vec3> {
    let (v, t, _) = mesh(o);
    t.iter()
        .map(|t| (v[t[1] as usize] - v[t[0] as usize]).cross(v[t[2] as usize] - v[t[0] as usize]).normalize())
        .collect()
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() <= 1e-4 * (1.0 + b.length())
}

fn assert_close(a: Vec3, b: Vec3, what: &str) {
    assert!(close(a, b), "{what}: {a} ≠ {b}");
}

fn has_warning(warnings: &[String], part: &str) -> bool {
    warnings.iter().any(|w| w.contains(part))
}

/// A file with one quad mesh on one node, for tests that vary something else.
fn quad_file(node: serde_json::Value, material: Option<serde_json::Value>) -> Gltf {
    let mut g = Gltf::new();
    let m = material.map(|m| g.material(m));
    let prim = g.primitive(&QUAD, Some(&QUAD_TRIANGLES), TRIANGLES, m);
    let mesh = g.mesh("Quad", vec![prim]);
    let mut node = node;
    node["mesh"] = json!(mesh);
    let n = g.node(node);
    g.scene(&[n]);
    g
}

// ---- geometry ----

#[test]
fn hierarchy_transforms_matrix_and_trs() {
    let dir = temp_dir("hierarchy");
    let mut g = Gltf::new();
    let prim = g.primitive(&QUAD, Some(&QUAD_TRIANGLES), TRIANGLES, None);
    let quad = g.mesh("Quad", vec![prim]);
    // Child: scale 2 then translate (0, 0, 1), as a column-major matrix.
    let child = g.node(json!({ "name": "child", "mesh": quad,
        "matrix": [2, 0, 0, 0,  0, 2, 0, 0,  0, 0, 2, 0,  0, 0, 1, 1] }));
    // Parent: 90° about +y (quaternion [0, sin 45°, 0, cos 45°]), then translate (10, 0, 0).
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let parent =
        g.node(json!({ "name": "parent", "children": [child], "translation": [10, 0, 0], "rotation": [0, s, 0, s] }));
    g.scene(&[parent]);
    let (scene, _) = load(&g.write_embedded(&dir.join("h.gltf")));
    let o = object(&scene, "child/0");
    let (v, t, _) = mesh(o);
    // p → child: 2p + (0,0,1) → parent: R_y(90°)(x, y, z) = (z, y, −x), + (10, 0, 0).
    let expect = |p: [f32; 3]| {
        let c = Vec3::new(2.0 * p[0], 2.0 * p[1], 2.0 * p[2] + 1.0);
        Vec3::new(c.z + 10.0, c.y, -c.x)
    };
    assert_eq!(t.len(), 2);
    for (k, p) in QUAD.iter().enumerate() {
        assert_close(v[k], expect(*p), &format!("vertex {k}"));
    }
    // The front (+z locally) turns to +x.
    for n in normals(o) {
        assert_close(n, Vec3::X, "front normal");
    }
}

#[test]
fn a_mirroring_transform_keeps_the_front_face() {
    let dir = temp_dir("mirror_transform");
    // Mirrored in z: the local front +z must become −z (the normal transforms with the node).
    let g = quad_file(json!({ "name": "m", "scale": [1, 1, -1] }), None);
    let (scene, _) = load(&g.write_embedded(&dir.join("m.gltf")));
    for n in normals(object(&scene, "m/0")) {
        assert_close(n, -Vec3::Z, "front of the mirrored quad");
    }
}

#[test]
fn several_primitives_indexed_and_not() {
    let dir = temp_dir("primitives");
    let mut g = Gltf::new();
    let indexed = g.primitive(&QUAD, Some(&QUAD_TRIANGLES), TRIANGLES, None);
    let tri = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 0.0, 2.0], [1.0, 1.0, 2.0], [0.0, 1.0, 2.0]];
    let plain = g.primitive(&tri, None, TRIANGLES, None);
    // u16 indices, sharing nothing.
    let p = g.positions(&QUAD);
    let i = g.indices_u16(&[0, 1, 2]);
    let small = json!({ "attributes": { "POSITION": p }, "indices": i });
    let m = g.mesh("Parts", vec![indexed, plain, small]);
    let n = g.node(json!({ "mesh": m })); // no node name: the mesh's name is used
    g.scene(&[n]);
    let (scene, warnings) = load(&g.write_embedded(&dir.join("p.gltf")));
    assert_eq!(scene.objects.len(), 3);
    assert_eq!(mesh(object(&scene, "Parts/0")).1.len(), 2);
    let (v, t, _) = mesh(object(&scene, "Parts/1"));
    assert_eq!((v.len(), t.len()), (6, 2));
    let (v, t, _) = mesh(object(&scene, "Parts/2"));
    assert_eq!((v.len(), t.len()), (3, 1), "only the used vertices are kept");
    assert!(warnings.iter().all(|w| w.contains("no perspective camera")), "only the framing note: {warnings:?}");
    // No material: a light grey diffuser (README).
    let m = material(&scene, object(&scene, "Parts/0"));
    assert_eq!((m.name.as_str(), m.diffuse, m.mirror), ("default", Vec3::splat(0.8), Vec3::ZERO));
}

#[test]
fn strips_and_fans_become_lists_with_fronts_kept() {
    let dir = temp_dir("strips");
    let mut g = Gltf::new();
    // The quad as a strip (0, 1, 3, 2) and as a fan (0, 1, 2, 3): both face +z.
    let strip = g.primitive(&[QUAD[0], QUAD[1], QUAD[3], QUAD[2]], None, TRIANGLE_STRIP, None);
    let fan = g.primitive(&QUAD, Some(&[0, 1, 2, 3]), TRIANGLE_FAN, None);
    let m = g.mesh("S", vec![strip, fan]);
    let n = g.node(json!({ "name": "s", "mesh": m }));
    g.scene(&[n]);
    let (scene, _) = load(&g.write_glb(&dir.join("s.glb")));
    for name in ["s/0", "s/1"] {
        let o = object(&scene, name);
        assert_eq!(mesh(o).1.len(), 2, "{name}");
        for n in normals(o) {
            assert_close(n, Vec3::Z, name);
        }
    }
}

#[test]
fn points_and_lines_are_skipped_with_one_warning() {
    let dir = temp_dir("points");
    let mut g = Gltf::new();
    let tris = g.primitive(&QUAD, Some(&QUAD_TRIANGLES), TRIANGLES, None);
    let points = g.primitive(&QUAD, None, POINTS, None);
    let lines = g.primitive(&QUAD, None, 1, None);
    let m = g.mesh("Mixed", vec![tris, points, lines]);
    let n = g.node(json!({ "name": "mixed", "mesh": m }));
    g.scene(&[n]);
    let (scene, warnings) = load(&g.write_embedded(&dir.join("p.gltf")));
    assert_eq!(scene.objects.len(), 1);
    let w: Vec<&String> = warnings.iter().filter(|w| w.contains("points or lines")).collect();
    assert_eq!(w.len(), 1, "{warnings:?}");
    assert!(w[0].contains("(2: 'mixed/1', 'mixed/2')") && w[0].contains("skipped"), "{}", w[0]);
}

#[test]
fn the_three_file_forms_give_the_same_scene() {
    let dir = temp_dir("forms");
    let g = quad_file(
        json!({ "name": "q", "translation": [1, 2, 3] }),
        Some(json!({ "name": "red",
        "pbrMetallicRoughness": { "baseColorFactor": [0.8, 0.1, 0.1, 1], "metallicFactor": 0, "roughnessFactor": 1 } })),
    );
    let files = [
        g.write_embedded(&dir.join("embedded.gltf")),
        g.write_external(&dir.join("external.gltf"), "external data.bin"),
        g.write_glb(&dir.join("binary.glb")),
    ];
    let scenes: Vec<Scene> = files.iter().map(|f| load(f).0).collect();
    for s in &scenes[1..] {
        assert_eq!(mesh(&s.objects[0]).0, mesh(&scenes[0].objects[0]).0);
        assert_eq!(s.materials, scenes[0].materials);
    }
    assert_close(mesh(&scenes[0].objects[0]).0[2], Vec3::new(2.0, 3.0, 3.0), "translated");
    // load_scene dispatches on the extension.
    for f in &files {
        assert_eq!(scene::load_scene(f).expect("loads").objects.len(), 1);
    }
}

// ---- cameras ----

/// Two perspective cameras: "Front" on node "front_cam" at z = 5 looking down −z, and
/// "Side" on node "side_cam" at x = 5 turned 90° about y (looking down −x), aspect 2.
fn two_cameras() -> Gltf {
    let mut g = quad_file(json!({ "name": "q" }), None);
    let front = g.push(
        "cameras",
        json!({ "name": "Front", "type": "perspective",
        "perspective": { "yfov": 0.5, "znear": 0.1, "aspectRatio": 1.5 } }),
    );
    let side = g.push(
        "cameras",
        json!({ "name": "Side", "type": "perspective",
        "perspective": { "yfov": 1.0, "znear": 0.1, "aspectRatio": 2.0 } }),
    );
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let a = g.node(json!({ "name": "front_cam", "camera": front, "translation": [0, 0, 5] }));
    let b = g.node(json!({ "name": "side_cam", "camera": side, "translation": [5, 0, 0], "rotation": [0, s, 0, s] }));
    g.root["scenes"][0]["nodes"] = json!([0, a, b]);
    g
}

#[test]
fn the_first_camera_by_default() {
    let dir = temp_dir("camera_default");
    let (scene, _) = load(&two_cameras().write_embedded(&dir.join("c.gltf")));
    let c = &scene.camera;
    assert_close(c.eye, Vec3::new(0.0, 0.0, 5.0), "eye");
    assert_close((c.target - c.eye).normalize(), -Vec3::Z, "view direction");
    assert_close(c.up, Vec3::Y, "up");
    assert!((c.fov_y_deg - 0.5f32.to_degrees()).abs() < 1e-4, "yfov is the full vertical fov: {}", c.fov_y_deg);
    assert_eq!((c.width, c.height), (720, 480), "height 480, width 480 × aspectRatio");
}

#[test]
fn a_camera_chosen_by_camera_or_node_name() {
    let dir = temp_dir("camera_named");
    let path = two_cameras().write_embedded(&dir.join("c.gltf"));
    for name in ["Side", "side_cam"] {
        let (scene, _) = load_with_camera(&path, name).unwrap_or_else(|e| panic!("{e}"));
        let c = &scene.camera;
        assert_close(c.eye, Vec3::new(5.0, 0.0, 0.0), "eye");
        // R_y(90°) turns −z into −x.
        assert_close((c.target - c.eye).normalize(), -Vec3::X, "view direction");
        assert_eq!((c.width, c.height), (960, 480));
        assert!((c.fov_y_deg - 1.0f32.to_degrees()).abs() < 1e-4);
    }
    let Err(Error::Input(m)) = load_with_camera(&path, "Top") else {
        panic!("an unknown camera must be an input error")
    };
    assert!(
        m.contains("'Top'") && m.contains("'Front' (node 'front_cam')") && m.contains("'Side' (node 'side_cam')"),
        "{m}"
    );
}

#[test]
fn without_a_camera_the_view_frames_the_scene() {
    let dir = temp_dir("camera_framing");
    let g = quad_file(json!({ "name": "q", "translation": [10, 0, 0] }), None);
    let (scene, warnings) = load(&g.write_embedded(&dir.join("f.gltf")));
    let c = &scene.camera;
    let center = Vec3::new(10.5, 0.5, 0.0);
    let radius = 0.5 * 2f32.sqrt();
    assert_close(c.target, center, "looks at the bounding box's centre");
    assert_close((c.eye - center).normalize(), Vec3::Z, "from +z");
    assert_eq!(c.fov_y_deg, 45.0);
    // The bounding sphere just fits the vertical field of view.
    let half = ((radius / (c.eye - center).length()).asin()).to_degrees();
    assert!((half - 22.5).abs() < 1e-3, "half angle {half}");
    assert_eq!((c.width, c.height), (640, 480));
    assert!(has_warning(&warnings, "no perspective camera"), "{warnings:?}");
}

// ---- materials ----

/// One quad per material, on nodes named after the materials.
fn material_file(materials: &[serde_json::Value]) -> Gltf {
    let mut g = Gltf::new();
    let mut roots = Vec::new();
    for (k, m) in materials.iter().enumerate() {
        let mi = g.material(m.clone());
        let prim = g.primitive(&QUAD, Some(&QUAD_TRIANGLES), TRIANGLES, Some(mi));
        let mesh = g.mesh(&format!("mesh{k}"), vec![prim]);
        let name = m["name"].as_str().expect("named").to_string();
        roots.push(g.node(json!({ "name": name, "mesh": mesh, "translation": [0, 0, k as f32] })));
    }
    g.scene(&roots);
    g
}

fn pbr(name: &str, base: [f32; 3], metallic: f32, roughness: f32) -> serde_json::Value {
    json!({ "name": name, "pbrMetallicRoughness": {
        "baseColorFactor": [base[0], base[1], base[2], 1.0], "metallicFactor": metallic, "roughnessFactor": roughness } })
}

#[test]
fn material_rules() {
    let dir = temp_dir("materials");
    let mut glass = pbr("glass", [1.0, 1.0, 1.0], 0.0, 0.0);
    glass["extensions"] =
        json!({ "KHR_materials_transmission": { "transmissionFactor": 0.9 }, "KHR_materials_ior": { "ior": 1.33 } });
    let mut frosted = pbr("frosted", [0.5, 0.5, 0.5], 0.0, 0.0);
    frosted["extensions"] = json!({ "KHR_materials_transmission": { "transmissionFactor": 0.5 } });
    let mut lamp = pbr("lamp", [0.5, 0.5, 0.5], 0.0, 1.0);
    lamp["emissiveFactor"] = [1.0, 0.5, 0.25].into();
    lamp["extensions"] = json!({ "KHR_materials_emissive_strength": { "emissiveStrength": 8.0 } });
    let mut rusty = pbr("rusty", [0.5, 0.3, 0.2], 1.0, 1.0);
    rusty["extensions"] = json!({ "KHR_materials_clearcoat": { "clearcoatFactor": 1.0 } });
    let mut g = material_file(&[
        pbr("clay", [0.6, 0.4, 0.2], 0.0, 1.0),
        pbr("chrome", [0.9, 0.8, 0.7], 1.0, 0.05),
        pbr("brushed", [0.9, 0.9, 0.9], 1.0, 0.5),
        rusty,
        pbr("half", [0.8, 0.8, 0.8], 0.5, 0.0),
        glass,
        frosted,
        lamp,
    ]);
    for e in [
        "KHR_materials_transmission",
        "KHR_materials_ior",
        "KHR_materials_emissive_strength",
        "KHR_materials_clearcoat",
    ] {
        g.uses(e);
    }
    let (scene, warnings) = load(&g.write_embedded(&dir.join("m.gltf")));
    let m = |node: &str| material(&scene, object(&scene, &format!("{node}/0"))).clone();
    let v = Vec3::new;

    let clay = m("clay");
    assert_eq!((clay.diffuse, clay.mirror, clay.transmission), (v(0.6, 0.4, 0.2), Vec3::ZERO, Vec3::ZERO));
    let chrome = m("chrome");
    assert_eq!((chrome.diffuse, chrome.mirror), (Vec3::ZERO, v(0.9, 0.8, 0.7)), "a polished metal is a mirror (M1)");
    let brushed = m("brushed");
    assert_eq!((brushed.diffuse, brushed.mirror), (Vec3::ZERO, Vec3::splat(0.9)), "roughness 0.5, metallic 1 (M3)");
    let rusty = m("rusty");
    assert_eq!((rusty.diffuse, rusty.mirror), (v(0.5, 0.3, 0.2), Vec3::ZERO), "a rough metal is diffuse (M2)");
    let half = m("half");
    assert_eq!((half.diffuse, half.mirror), (Vec3::splat(0.4), Vec3::splat(0.4)), "metallic 0.5 splits (M3)");
    let glass = m("glass");
    assert!(close(glass.diffuse, Vec3::splat(0.1)) && close(glass.transmission, Vec3::splat(0.9)), "{glass:?}");
    assert_eq!(glass.ior, 1.33);
    let frosted = m("frosted");
    assert!(close(frosted.diffuse, Vec3::splat(0.25)) && close(frosted.transmission, Vec3::splat(0.5)), "{frosted:?}");
    assert_eq!(frosted.ior, 1.5, "the default ior");
    let lamp = m("lamp");
    assert_eq!(lamp.emission, v(8.0, 4.0, 2.0), "emissiveFactor × emissiveStrength, as radiance");
    let lamp_object = object(&scene, "lamp/0");
    assert!(lamp_object.source.unwrap_or(lamp.is_emissive()), "an emitter is a source surface");
    for mat in &scene.materials {
        let sum = mat.diffuse + mat.mirror + mat.transmission;
        assert!(sum.max_element() <= 1.0 + 1e-6, "{}: weights sum to {sum}", mat.name);
    }
    // One warning per kind, naming the materials it applies to.
    for (part, names) in [
        ("roughness between 0.1 and 0.9", vec!["'brushed'"]),
        ("rough metals", vec!["'rusty'"]),
        ("metallic between 0.1 and 0.9", vec!["'half'"]),
        ("coloured base colour", vec!["'frosted'"]),
        ("extensions radioray does not read", vec!["'rusty: KHR_materials_clearcoat'"]),
    ] {
        let w: Vec<&String> = warnings.iter().filter(|w| w.contains(part)).collect();
        assert_eq!(w.len(), 1, "{part}: {warnings:?}");
        for n in names {
            assert!(w[0].contains(n), "{}", w[0]);
        }
    }
    assert!(
        !warnings.iter().any(|w| w.contains("'clay'") || w.contains("'chrome'") || w.contains("'glass'")),
        "{warnings:?}"
    );
}

#[test]
fn source_marks_in_extras() {
    let dir = temp_dir("extras");
    let mut lamp = pbr("lamp", [0.5, 0.5, 0.5], 0.0, 1.0);
    lamp["emissiveFactor"] = [1.0, 1.0, 1.0].into();
    lamp["extras"] = json!({ "radioray": { "source": false }, "author": "someone" });
    let mut g =
        material_file(&[pbr("shade", [0.8, 0.8, 0.8], 0.0, 1.0), lamp, pbr("plain", [0.5, 0.5, 0.5], 0.0, 1.0)]);
    g.root["nodes"][0]["extras"] = json!({ "radioray": { "source": true } });
    // A marked parent marks its children.
    let group = g.node(json!({ "name": "group", "children": [2], "extras": { "radioray": { "source": true } } }));
    g.root["scenes"][0]["nodes"] = json!([0, 1, group]);
    let (scene, _) = load(&g.write_embedded(&dir.join("x.gltf")));
    assert_eq!(object(&scene, "shade/0").source, Some(true));
    assert_eq!(object(&scene, "lamp/0").source, Some(false));
    assert_eq!(object(&scene, "plain/0").source, Some(true));

    g.root["nodes"][0]["extras"] = json!({ "radioray": { "sorce": true } });
    rejects(
        &g.write_embedded(&dir.join("typo.gltf")),
        &["node 0 ('shade')", "unknown key 'sorce'", "did you mean 'source'"],
    );
}

/// An RGBA PNG of `w` × `h` texels.
fn png(w: u32, h: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
    let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(texel(x, y)));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).expect("encode png");
    out.into_inner()
}

fn textured_file(image: serde_json::Value, g: &mut Gltf) {
    let img = g.push("images", image);
    let tex = g.push("textures", json!({ "source": img }));
    let mat = g.material(json!({ "name": "wood", "pbrMetallicRoughness": {
        "baseColorFactor": [0.5, 0.5, 0.5, 1], "baseColorTexture": { "index": tex }, "metallicFactor": 0 } }));
    let p = g.positions(&QUAD);
    let i = g.indices_u16(&[0, 1, 2, 0, 2, 3]);
    let uv = g.uvs(&[[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
    let m = g.mesh(
        "Board",
        vec![json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv }, "indices": i, "material": mat })],
    );
    let n = g.node(json!({ "name": "board", "mesh": m }));
    g.scene(&[n]);
}

#[test]
fn base_colour_texture_is_decoded_with_its_coordinates() {
    let dir = temp_dir("texture");
    let texel = |x: u32, y: u32| [(x * 100) as u8, (y * 100) as u8, 7, 255];
    let mut g = Gltf::new();
    let view = g.view(&png(3, 2, texel));
    textured_file(json!({ "name": "grain", "bufferView": view, "mimeType": "image/png" }), &mut g);
    let (scene, _) = load(&g.write_glb(&dir.join("t.glb")));
    assert_eq!(scene.textures.len(), 1);
    let t = &scene.textures[0];
    assert_eq!((t.width, t.height, t.name.as_str()), (3, 2, "grain"));
    assert_eq!(t.texels[0], [0, 0, 7, 255], "row 0 is the top row, texels kept sRGB");
    assert_eq!(t.texels[5], [200, 100, 7, 255]);
    let o = object(&scene, "board/0");
    let m = material(&scene, o);
    assert_eq!((m.texture, m.diffuse), (Some(0), Vec3::splat(0.5)), "the factor multiplies the texture");
    assert_eq!(mesh(o).2, &[[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);

    // A JPEG from a file beside the glTF decodes too.
    let jpeg = {
        let img = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 100, 50]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Jpeg).expect("encode jpeg");
        out.into_inner()
    };
    std::fs::write(dir.join("grain.jpg"), jpeg).expect("write");
    let mut g = Gltf::new();
    textured_file(json!({ "uri": "grain.jpg" }), &mut g);
    let (scene, _) = load(&g.write_embedded(&dir.join("j.gltf")));
    let t = &scene.textures[0];
    assert_eq!((t.width, t.height, t.name.as_str()), (8, 8, "grain.jpg"));
    let [r, g_, b, a] = t.texels[27];
    assert!(r.abs_diff(200) < 4 && g_.abs_diff(100) < 4 && b.abs_diff(50) < 4 && a == 255, "{:?}", t.texels[27]);
}

// ---- lights ----

#[test]
fn punctual_lights_in_watts_per_steradian() {
    let dir = temp_dir("lights");
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.uses("KHR_lights_punctual");
    g.root["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
        { "name": "bulb", "type": "point", "color": [1.0, 0.5, 0.25], "intensity": 683.0 },
        { "name": "spot", "type": "spot", "intensity": 1366.0, "spot": { "outerConeAngle": 0.5 } },
        { "name": "sun", "type": "directional", "intensity": 3.0 },
    ] } });
    let mut roots = vec![0];
    for (k, pos) in [[1.0, 2.0, 3.0], [0.0, 4.0, 0.0], [0.0, 9.0, 0.0]].iter().enumerate() {
        roots.push(g.node(json!({ "translation": pos, "extensions": { "KHR_lights_punctual": { "light": k } } })));
    }
    let parent = g.node(json!({ "children": [roots[2]], "translation": [1, 0, 0] }));
    g.root["scenes"][0]["nodes"] = json!([0, roots[1], parent, roots[3]]);
    let (scene, warnings) = load(&g.write_embedded(&dir.join("l.gltf")));
    assert_eq!(scene.point_lights.len(), 2, "the directional light is skipped");
    let bulb = &scene.point_lights[0];
    assert_eq!(bulb.name, "bulb");
    assert_close(bulb.position, Vec3::new(1.0, 2.0, 3.0), "position");
    assert_close(bulb.intensity, Vec3::new(1.0, 0.5, 0.25), "683 cd = 1 W/sr, times the colour");
    let spot = &scene.point_lights[1];
    assert_close(spot.position, Vec3::new(1.0, 4.0, 0.0), "under its parent's transform");
    assert_close(spot.intensity, Vec3::splat(2.0), "white");
    assert!(has_warning(&warnings, "spot lights (1: 'spot'): rendered as point lights"), "{warnings:?}");
    assert!(has_warning(&warnings, "directional lights (1: 'sun'): skipped"), "{warnings:?}");
}

// ---- the native include ----

#[test]
fn native_include_with_a_transform() {
    let dir = temp_dir("include");
    let texel = |_, _| [255, 0, 0, 255];
    let mut g = Gltf::new();
    let view = g.view(&png(1, 1, texel));
    textured_file(json!({ "bufferView": view, "mimeType": "image/png" }), &mut g);
    g.uses("KHR_lights_punctual");
    g.root["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "type": "point", "intensity": 683.0 }] } });
    let light = g.node(json!({ "translation": [1, 0, 0], "extensions": { "KHR_lights_punctual": { "light": 0 } } }));
    g.root["scenes"][0]["nodes"] = json!([0, light]);
    g.write_glb(&dir.join("board.glb"));
    let toml = r#"
[camera]
eye = [0, 1, -5]
target = [0, 1, 0]
up = [0, 1, 0]
fov_y_deg = 40
width = 64
height = 48

[materials.white]
diffuse = [0.7, 0.7, 0.7]

[[objects]]
name = "floor"
type = "quad"
material = "white"
origin = [-2, 0, -2]
edge_u = [0, 0, 4]
edge_v = [4, 0, 0]

[[include]]
file = "board.glb"
translate = [10, 0, 0]
rotate_y_deg = 90
scale = 2
"#;
    let path = dir.join("room.toml");
    std::fs::write(&path, toml).expect("write");
    let (scene, warnings) = scene::load_scene_reporting(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(warnings.is_empty(), "an included model's camera is not used, so no camera note: {warnings:?}");
    assert_eq!(scene.objects.len(), 2);
    let board = object(&scene, "board/0");
    let m = material(&scene, board);
    assert_eq!(m.name, "board/wood");
    assert_eq!(m.texture, Some(0));
    assert_eq!(scene.textures.len(), 1);
    // p → 2p, R_y(90°)(x, y, z) = (z, y, −x), + (10, 0, 0).
    let (v, _, uvs) = mesh(board);
    assert_close(v[2], Vec3::new(10.0, 2.0, -2.0), "vertex (1, 1, 0)");
    assert_eq!(uvs.len(), 4);
    for n in normals(board) {
        assert_close(n, Vec3::X, "the front turns with the include");
    }
    assert_eq!(scene.point_lights.len(), 1);
    assert_close(scene.point_lights[0].position, Vec3::new(10.0, 0.0, -2.0), "the light moves with it");

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, toml.replace("scale = 2", "scael = 2")).expect("write");
    let Err(Error::Input(msg)) = scene::load_scene(&bad) else { panic!("a typo must be an input error") };
    assert!(msg.contains("include #1 ('board.glb')") && msg.contains("did you mean 'scale'?"), "{msg}");
    std::fs::write(&bad, toml.replace("board.glb", "missing.glb")).expect("write");
    let Err(Error::Input(msg)) = scene::load_scene(&bad) else { panic!("a missing include must be an input error") };
    assert!(
        msg.starts_with(&bad.display().to_string()) && msg.contains("missing.glb") && msg.contains("cannot read"),
        "{msg}"
    );
}

/// The `[[include]]` example in the README's glTF section parses (with a model made here).
#[test]
fn readme_include_example_parses() {
    let doc = std::fs::read_to_string(common::repo_path("README.md")).expect("README");
    let section = &doc[doc.find("## glTF 2.0 import").expect("the glTF section")..];
    let start = section.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &section[start..start + section[start..].find("```").expect("the block ends")];
    let rest = block.lines().find_map(|l| l.strip_prefix("file = \"")).expect("a file key");
    let file = &rest[..rest.find('"').expect("a closing quote")];
    let dir = temp_dir("readme");
    let path = dir.join(file);
    std::fs::create_dir_all(path.parent().expect("folder")).expect("mkdir");
    quad_file(json!({ "name": "q" }), None).write_glb(&path);
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, block).expect("write");
    scene::load_scene(&scene_path).unwrap_or_else(|e| panic!("the README example: {e}"));
}

// ---- bad files ----

#[test]
fn missing_file_and_missing_buffer() {
    let dir = temp_dir("missing");
    rejects(&dir.join("nothing.gltf"), &["cannot read the glTF file"]);
    let g = quad_file(json!({ "name": "q" }), None);
    let path = g.write_external(&dir.join("e.gltf"), "e.bin");
    std::fs::remove_file(dir.join("e.bin")).expect("remove");
    rejects(&path, &["buffer 0", "uri 'e.bin'", "cannot read"]);
}

#[test]
fn short_buffer() {
    let dir = temp_dir("short");
    let g = quad_file(json!({ "name": "q" }), None);
    let path = g.write_external(&dir.join("s.gltf"), "s.bin");
    let bin = std::fs::read(dir.join("s.bin")).expect("read");
    std::fs::write(dir.join("s.bin"), &bin[..bin.len() - 10]).expect("write");
    rejects(&path, &["buffer 0", "byteLength", "short"]);
}

#[test]
fn accessor_past_its_view_and_view_past_its_buffer() {
    let dir = temp_dir("ranges");
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.root["accessors"][0]["count"] = json!(40);
    rejects(
        &g.write_embedded(&dir.join("a.gltf")),
        &["mesh 0 ('Quad') on node 0 ('q'), primitive 0", "POSITION accessor 0", "only 48 bytes"],
    );
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.root["bufferViews"][0]["byteOffset"] = json!(1000);
    rejects(&g.write_embedded(&dir.join("v.gltf")), &["mesh 0 ('Quad')", "buffer view 0", "which has only"]);
}

#[test]
fn out_of_range_vertex_index() {
    let dir = temp_dir("index");
    let mut g = Gltf::new();
    let prim = g.primitive(&QUAD, Some(&[0, 1, 2, 0, 2, 7]), TRIANGLES, None);
    let m = g.mesh("Broken", vec![prim]);
    let n = g.node(json!({ "name": "b", "mesh": m }));
    g.scene(&[n]);
    rejects(
        &g.write_glb(&dir.join("i.glb")),
        &["mesh 0 ('Broken') on node 0 ('b')", "primitive 0", "index 5 is 7, out of range", "4 vertices"],
    );
}

#[test]
fn a_mesh_of_only_points_is_an_error() {
    let dir = temp_dir("only_points");
    let mut g = Gltf::new();
    let prim = g.primitive(&QUAD, None, POINTS, None);
    let m = g.mesh("Cloud", vec![prim]);
    let n = g.node(json!({ "name": "c", "mesh": m }));
    g.scene(&[n]);
    rejects(
        &g.write_embedded(&dir.join("p.gltf")),
        &["mesh 0 ('Cloud') on node 0 ('c')", "points or lines", "needs triangles"],
    );
}

#[test]
fn nan_vertex() {
    let dir = temp_dir("nan");
    let mut g = Gltf::new();
    let prim = g.primitive(&[[0.0, 0.0, 0.0], [1.0, f32::NAN, 0.0], [0.0, 1.0, 0.0]], None, TRIANGLES, None);
    let m = g.mesh("Bad", vec![prim]);
    let n = g.node(json!({ "name": "bad_node", "mesh": m }));
    g.scene(&[n]);
    rejects(&g.write_glb(&dir.join("n.glb")), &["mesh 0 ('Bad') on node 0 ('bad_node')", "vertex 1", "NaN"]);
}

#[test]
fn an_accessor_claiming_two_gigabytes_is_refused_before_reading() {
    let dir = temp_dir("huge");
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.root["accessors"][0]["count"] = json!(178_956_971u64); // × 12 bytes ≈ 2 GiB
    rejects(
        &g.write_embedded(&dir.join("h.gltf")),
        &["mesh 0 ('Quad')", "accessor 0", "claims 2147483652 bytes", "1 GiB limit"],
    );
}

#[test]
fn bad_texture_image() {
    let dir = temp_dir("bad_image");
    let mut g = Gltf::new();
    let view = g.view(b"this is not a PNG file at all");
    textured_file(json!({ "name": "junk", "bufferView": view, "mimeType": "image/png" }), &mut g);
    rejects(
        &g.write_glb(&dir.join("b.glb")),
        &["mesh 0 ('Board') on node 0 ('board')", "material 'wood'", "image 0 ('junk')", "cannot decode"],
    );
    let mut g = Gltf::new();
    textured_file(json!({ "name": "nowhere" }), &mut g);
    rejects(
        &g.write_glb(&dir.join("n.glb")),
        &["material 'wood'", "image 0 ('nowhere') has neither a uri nor a bufferView"],
    );
}

#[test]
fn malformed_containers_and_required_extensions() {
    let dir = temp_dir("containers");
    let g = quad_file(json!({ "name": "q" }), None);
    let glb = std::fs::read(g.write_glb(&dir.join("ok.glb"))).expect("read");
    std::fs::write(dir.join("cut.glb"), &glb[..glb.len() / 2]).expect("write");
    rejects(&dir.join("cut.glb"), &["declares"]);
    std::fs::write(dir.join("junk.gltf"), "{ not json").expect("write");
    rejects(&dir.join("junk.gltf"), &["not a glTF 2.0 file"]);
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.root["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    g.uses("KHR_draco_mesh_compression");
    rejects(&g.write_embedded(&dir.join("draco.gltf")), &["requires the extension KHR_draco_mesh_compression"]);
    let mut g = two_cameras();
    g.root["cameras"][0] = json!({ "name": "Odd", "type": "perspective", "orthographic": { "xmag": 1, "ymag": 1, "znear": 0, "zfar": 1 } });
    rejects(
        &g.write_embedded(&dir.join("odd_camera.gltf")),
        &["camera 'Odd' on node 1 ('front_cam')", "no 'perspective' object"],
    );
    let mut g = quad_file(json!({ "name": "q" }), None);
    g.root["nodes"][0]["mesh"] = json!(5);
    rejects(&g.write_embedded(&dir.join("dangling.gltf")), &["nodes[0].mesh"]);
}

// ---- the command line ----

#[test]
fn cli_camera_option_errors() {
    let dir = temp_dir("cli");
    let path = two_cameras().write_embedded(&dir.join("c.gltf"));
    let out_png = dir.join("out.png");
    let out = common::radioray(&[
        "render",
        path.to_str().expect("utf-8"),
        "--camera",
        "Nope",
        "-o",
        out_png.to_str().expect("utf-8"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("'Nope'") && stderr.contains("'Side' (node 'side_cam')"), "{stderr}");
    let toml = common::repo_path("scenes/cornell.toml");
    let out = common::radioray(&[
        "render",
        toml.to_str().expect("utf-8"),
        "--camera",
        "Side",
        "-o",
        out_png.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--camera"));
}

// ---- on the GPU ----

#[test]
fn cli_renders_a_gltf_file_with_a_named_camera() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = temp_dir("cli_render");
    let mut g = two_cameras();
    g.root["materials"] =
        json!([{ "name": "glossy", "pbrMetallicRoughness": { "metallicFactor": 1, "roughnessFactor": 0.5 } }]);
    g.root["meshes"][0]["primitives"][0]["material"] = json!(0);
    let path = g.write_embedded(&dir.join("c.gltf"));
    let out_png = dir.join("out.png");
    let mut args =
        vec!["render", path.to_str().expect("utf-8"), "--camera", "Front", "-o", out_png.to_str().expect("utf-8")];
    args.extend(["--width", "16", "--height", "16", "--spp", "1", "-q", "--no-cache"]);
    let out = common::radioray(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_eq!(stderr.matches("radioray: warning:").count(), 1, "one warning, printed once: {stderr}");
    assert!(stderr.contains("roughness between 0.1 and 0.9"), "{stderr}");
    assert!(out_png.exists());
}

/// The built-in Cornell box exported as glTF: one mesh per object, one material per
/// native material, the light quad as two emissive triangles, the camera on a node at the
/// eye turned 180° about y (glTF cameras look down −z; the native one looks down +z).
fn cornell_as_gltf() -> Gltf {
    let native = scene::cornell_box();
    let mut g = Gltf::new();
    for m in &native.materials {
        let mut mat = pbr(&m.name, m.diffuse.to_array(), 0.0, 1.0);
        let peak = m.emission.max_element();
        if peak > 0.0 {
            // glTF keeps emissiveFactor in [0, 1]; the strength extension carries the rest.
            mat["emissiveFactor"] = json!((m.emission / peak).to_array());
            mat["extensions"] = json!({ "KHR_materials_emissive_strength": { "emissiveStrength": peak } });
        }
        g.material(mat);
    }
    g.uses("KHR_materials_emissive_strength");
    let mut roots = Vec::new();
    for o in &native.objects {
        let (vertices, triangles): (Vec<[f32; 3]>, Vec<u32>) = match &o.shape {
            Shape::Mesh { vertices, triangles, .. } => {
                (vertices.iter().map(|v| v.to_array()).collect(), triangles.iter().flatten().copied().collect())
            }
            // (o, o+u, o+u+v) and (o, o+u+v, o+v): the same front as edge_u × edge_v.
            Shape::Quad { origin, edge_u, edge_v } => (
                [*origin, *origin + *edge_u, *origin + *edge_u + *edge_v, *origin + *edge_v]
                    .map(|v| v.to_array())
                    .to_vec(),
                vec![0, 1, 2, 0, 2, 3],
            ),
            other => panic!("the Cornell box has only meshes and quads, not {other:?}"),
        };
        let prim = g.primitive(&vertices, Some(&triangles), TRIANGLES, Some(o.material));
        let mesh = g.mesh(&o.name, vec![prim]);
        roots.push(g.node(json!({ "name": o.name, "mesh": mesh })));
    }
    let c = &native.camera;
    let cam = g.push("cameras", json!({ "name": "native", "type": "perspective",
        "perspective": { "yfov": c.fov_y_deg.to_radians(), "znear": 1.0, "aspectRatio": c.width as f32 / c.height as f32 } }));
    roots.push(
        g.node(json!({ "name": "camera", "camera": cam, "translation": c.eye.to_array(), "rotation": [0, 1, 0, 0] })),
    );
    g.scene(&roots);
    g
}

#[test]
fn cornell_box_as_gltf_matches_the_native_one() {
    let dir = temp_dir("cornell");
    let (mut imported, warnings) = load(&cornell_as_gltf().write_glb(&dir.join("cornell.glb")));
    assert!(warnings.is_empty(), "{warnings:?}");
    let mut native = scene::cornell_box();
    assert_eq!(imported.objects.len(), native.objects.len());
    assert_close(imported.camera.eye, native.camera.eye, "eye");
    assert_close((imported.camera.target - imported.camera.eye).normalize(), Vec3::Z, "view direction");
    assert!((imported.camera.fov_y_deg - native.camera.fov_y_deg).abs() < 1e-4);
    let light = object(&imported, "light/0");
    assert!(close(material(&imported, light).emission, Vec3::new(17.0, 12.0, 4.0)));
    for n in normals(light) {
        assert_close(n, -Vec3::Y, "the light faces down");
    }

    let Some(mut renderer) = common::renderer() else { return };
    let mut images = Vec::new();
    for s in [&mut native, &mut imported] {
        s.camera.width = 64;
        s.camera.height = 64;
        s.settings.spp = 2;
        scene::validate(s).expect("valid");
        let out =
            radioray::render::frame::render(&mut renderer, s, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
        common::assert_no_validation_messages();
        images.push(radioray::image_io::to_srgb8(&out.pixels, s.settings.exposure));
    }
    let (mean, p99, _) = common::flip_error(&images[0], &images[1], 64, 64);
    eprintln!("Cornell box, native vs glTF: FLIP mean {mean:.5}, 99th percentile {p99:.5}");
    assert!(mean < 0.02, "FLIP mean {mean} (99th percentile {p99})");
}
