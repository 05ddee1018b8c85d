//! Malformed input of every kind through the command line, as a user meets it: native
//! scenes, glTF files, command-line values and cache files. Each must end in exit code 1
//! with a message naming the file (or option), the object where there is one and the
//! fault, and none may panic. No GPU needed: every fault is found before the device starts.

#[path = "gltf_import/builder.rs"]
#[allow(dead_code)]
mod builder;
mod common;

use std::path::PathBuf;
use std::process::Command;

use builder::*;
use serde_json::json;

/// A small valid scene; the TOML cases are edits of it.
const BASE: &str = r#"
[camera]
eye = [0, 1, -5]
target = [0, 1, 0]
up = [0, 1, 0]
fov_y_deg = 40
width = 16
height = 12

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
name = "lamp"
type = "quad"
material = "lamp"
origin = [-0.5, 3, -0.5]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]

[[objects]]
name = "ball"
type = "sphere"
material = "white"
center = [0, 1, 0]
radius = 1
"#;

fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in the base scene");
    BASE.replacen(from, to, 1)
}

fn with(extra: &str) -> String {
    format!("{BASE}\n{extra}\n")
}

/// One malformed input: files to write (name, bytes), the arguments (`{dir}` is the
/// case's folder), and what the message must contain.
struct Case {
    name: String,
    files: Vec<(String, Vec<u8>)>,
    args: Vec<String>,
    expect: Vec<String>,
}

fn case(name: &str, files: Vec<(&str, Vec<u8>)>, args: &[&str], expect: &[&str]) -> Case {
    Case {
        name: name.into(),
        files: files.into_iter().map(|(n, b)| (n.to_string(), b)).collect(),
        args: args.iter().map(|s| s.to_string()).collect(),
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

/// A native scene `scene.toml` rendered to out.png.
fn toml(name: &str, text: String, expect: &[&str]) -> Case {
    let mut e = vec!["scene.toml"];
    e.extend(expect);
    case(name, vec![("scene.toml", text.into_bytes())], &["render", "{dir}/scene.toml", "-o", "{dir}/out.png"], &e)
}

/// A glTF file rendered to out.png.
fn gltf(name: &str, file: &str, bytes: Vec<u8>, expect: &[&str]) -> Case {
    let path = format!("{{dir}}/{file}");
    let mut e = vec![file];
    e.extend(expect);
    case(name, vec![(file, bytes)], &["render", &path, "-o", "{dir}/out.png"], &e)
}

/// A command line on the built-in box.
fn cli(name: &str, args: &[&str], expect: &[&str]) -> Case {
    let mut a = vec!["render", "-o", "{dir}/out.png"];
    a.extend(args);
    case(name, vec![], &a, expect)
}

const QUAD_P: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
const QUAD_I: [u32; 6] = [0, 1, 2, 0, 2, 3];

/// A one-quad glTF with a camera, as bytes of an embedded .gltf; `f` edits it first.
fn quad_gltf(positions: &[[f32; 3]], indices: &[u32], f: impl FnOnce(&mut Gltf)) -> Gltf {
    let mut g = Gltf::new();
    let m = g.material(json!({ "name": "paint", "pbrMetallicRoughness": { "baseColorFactor": [0.8, 0.8, 0.8, 1.0] } }));
    let prim = g.primitive(positions, Some(indices), TRIANGLES, Some(m));
    let mesh = g.mesh("Panel", vec![prim]);
    let cam = g.push("cameras", json!({ "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1 } }));
    let n = g.node(json!({ "name": "panel", "mesh": mesh }));
    let c = g.node(json!({ "name": "eye", "camera": cam, "translation": [0.5, 0.5, 3.0] }));
    g.scene(&[n, c]);
    f(&mut g);
    g
}

fn embedded(g: &Gltf) -> Vec<u8> {
    let dir = temp_dir("malformed-build");
    std::fs::read(g.write_embedded(&dir.join("x.gltf"))).expect("read")
}

fn glb(g: &Gltf) -> Vec<u8> {
    let dir = temp_dir("malformed-build-glb");
    std::fs::read(g.write_glb(&dir.join("x.glb"))).expect("read")
}

fn cases() -> Vec<Case> {
    let mut c = Vec::new();
    // ---- native scenes ----
    c.push(toml("toml syntax", edit("width = 16", "width = = 16"), &["line", "column"]));
    c.push(toml("not toml at all", "\u{0}\u{1}binary".into(), &["line 1"]));
    c.push(toml("unknown top key", edit("[camera]", "[camra]"), &["camra", "camera"]));
    c.push(toml("unknown object key", edit("radius = 1", "radius = 1\ncolour = 1"), &["ball", "colour"]));
    c.push(toml("wrong type", edit("width = 16", "width = \"wide\""), &["width"]));
    c.push(toml("negative width", edit("width = 16", "width = -16"), &["width"]));
    c.push(toml("zero width", edit("width = 16", "width = 0"), &["width", "1 to"]));
    c.push(toml("huge width", edit("width = 16", "width = 100000"), &["width", "16384"]));
    c.push(toml("fov zero", edit("fov_y_deg = 40", "fov_y_deg = 0"), &["fov_y_deg"]));
    c.push(toml("fov nan", edit("fov_y_deg = 40", "fov_y_deg = nan"), &["fov_y_deg", "finite"]));
    c.push(toml("eye at target", edit("eye = [0, 1, -5]", "eye = [0, 1, 0]"), &["eye and target"]));
    c.push(toml("up parallel", edit("up = [0, 1, 0]", "up = [0, 0, 1]"), &["parallel"]));
    c.push(toml("eye beyond f32 range", edit("eye = [0, 1, -5]", "eye = [0, 1, -1e20]"), &["eye", "1e9"]));
    c.push(toml("eye infinite", edit("eye = [0, 1, -5]", "eye = [0, 1, -inf]"), &["eye", "finite"]));
    c.push(toml("missing camera key", edit("height = 12\n", ""), &["height"]));
    c.push(toml(
        "unknown material",
        edit("material = \"white\"\norigin", "material = \"chalk\"\norigin"),
        &["floor", "chalk"],
    ));
    c.push(toml(
        "diffuse above one",
        edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [1.7, 0.7, 0.7]"),
        &["white", "diffuse", "≤ 1"],
    ));
    c.push(toml(
        "diffuse negative",
        edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [-0.1, 0.7, 0.7]"),
        &["white", "diffuse", "≥ 0"],
    ));
    c.push(toml(
        "weights above one",
        edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [0.7, 0.7, 0.7]\nmirror = [0.5, 0.5, 0.5]"),
        &["white", "sum"],
    ));
    c.push(toml(
        "emission huge",
        edit("emission = [10, 10, 10]", "emission = [1e20, 10, 10]"),
        &["lamp", "emission", "1e12"],
    ));
    c.push(toml("emission nan", edit("emission = [10, 10, 10]", "emission = [nan, 10, 10]"), &["lamp", "emission"]));
    c.push(toml(
        "ior zero",
        edit("diffuse = [0.7, 0.7, 0.7]", "diffuse = [0.2, 0.2, 0.2]\ntransmission = [0.5, 0.5, 0.5]\nior = 0"),
        &["white", "ior"],
    ));
    c.push(toml("quad zero area", edit("edge_v = [4, 0, 0]", "edge_v = [0, 0, 8]"), &["floor", "zero area"]));
    c.push(toml("quad f32 sliver", edit("edge_v = [4, 0, 0]", "edge_v = [1e-7, 0, 4]"), &["floor", "zero area"]));
    c.push(toml("quad far away", edit("origin = [-2, 0, -2]", "origin = [-2e12, 0, -2]"), &["floor", "origin", "1e9"]));
    c.push(toml("sphere radius zero", edit("radius = 1", "radius = 0"), &["ball", "radius"]));
    c.push(toml("sphere radius huge", edit("radius = 1", "radius = 1e30"), &["ball", "radius", "1e9"]));
    c.push(toml("sphere center nan", edit("center = [0, 1, 0]", "center = [0, nan, 0]"), &["ball", "center"]));
    c.push(toml("no objects", BASE[..BASE.find("[[objects]]").unwrap()].to_string(), &["no objects"]));
    let tri = |v: &str, t: &str| {
        with(&format!(
            "[[objects]]\nname = \"tri\"\ntype = \"mesh\"\nmaterial = \"white\"\nvertices = {v}\ntriangles = {t}"
        ))
    };
    c.push(toml(
        "mesh index out of range",
        tri("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", "[[0, 1, 7]]"),
        &["tri", "vertex index 7"],
    ));
    c.push(toml("mesh degenerate", tri("[[0, 0, 0], [1, 0, 0], [2, 0, 0]]", "[[0, 1, 2]]"), &["tri", "degenerate"]));
    c.push(toml(
        "mesh f32 degenerate",
        tri("[[0, 0, 0], [1, 0, 0], [0.5, 1e-8, 0]]", "[[0, 1, 2]]"),
        &["tri", "degenerate in f32"],
    ));
    c.push(toml("mesh no triangles", tri("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", "[]"), &["tri", "no triangles"]));
    c.push(toml(
        "mesh vertex huge",
        tri("[[0, 0, 0], [1e20, 0, 0], [0, 1, 0]]", "[[0, 1, 2]]"),
        &["tri", "vertex 1", "1e9"],
    ));
    c.push(toml("mesh uv count", with("[[objects]]\nname = \"tri\"\ntype = \"mesh\"\nmaterial = \"white\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nuvs = [[0, 0]]"), &["tri", "uvs"]));
    let poly = |v: &str| {
        with(&format!("[[objects]]\nname = \"panel\"\ntype = \"polygon\"\nmaterial = \"white\"\nvertices = {v}"))
    };
    c.push(toml("polygon two vertices", poly("[[0, 0, 0], [1, 0, 0]]"), &["panel", "at least 3"]));
    c.push(toml(
        "polygon not planar",
        poly("[[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0]]"),
        &["panel", "not planar"],
    ));
    c.push(toml(
        "polygon not convex",
        poly("[[0, 0, 0], [2, 0, 0], [1, 0.5, 0], [1, 2, 0]]"),
        &["panel", "not convex"],
    ));
    c.push(toml("cylinder no axis", with("[[objects]]\nname = \"pipe\"\ntype = \"cylinder\"\nmaterial = \"white\"\nbase = [0, 0, 0]\ntop = [0, 0, 0]\nradius = 1"), &["pipe", "no axis"]));
    c.push(toml(
        "box empty",
        with("[[objects]]\nname = \"crate\"\ntype = \"box\"\nmaterial = \"white\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]"),
        &["crate", "empty"],
    ));
    c.push(toml(
        "emissive sphere source",
        edit("material = \"white\"\ncenter", "material = \"lamp\"\ncenter"),
        &["ball", "planar"],
    ));
    c.push(toml(
        "point light huge",
        with("[[point_lights]]\nname = \"bulb\"\nposition = [0, 2, 0]\nintensity = [1e25, 1, 1]"),
        &["bulb", "intensity", "1e18"],
    ));
    c.push(toml(
        "point light far",
        with("[[point_lights]]\nname = \"bulb\"\nposition = [0, 2e15, 0]\nintensity = [1, 1, 1]"),
        &["bulb", "position", "1e9"],
    ));
    c.push(toml("spp zero", with("[render]\nspp = 0"), &["spp"]));
    c.push(toml("depth huge", with("[render]\nmax_depth = 1000"), &["max_depth"]));
    c.push(toml("include missing", with("[[include]]\nfile = \"nowhere.gltf\""), &["nowhere.gltf"]));
    c.push(toml("duplicate view names", with("[[cameras]]\nname = \"a\"\neye = [0, 1, -5]\ntarget = [0, 1, 0]\nup = [0, 1, 0]\nfov_y_deg = 40\nwidth = 16\nheight = 12\n\n[[cameras]]\nname = \"a\"\neye = [0, 1, -5]\ntarget = [0, 1, 0]\nup = [0, 1, 0]\nfov_y_deg = 40\nwidth = 16\nheight = 12"), &["view 'a'", "used by view 1"]));

    // ---- glTF ----
    c.push(gltf("gltf not json", "bad.gltf", b"{ this is not json".to_vec(), &[]));
    c.push(gltf("gltf empty file", "empty.gltf", Vec::new(), &[]));
    c.push(gltf("gltf no version", "noversion.gltf", br#"{"asset": {}}"#.to_vec(), &[]));
    c.push(gltf("gltf no scene", "noscene.gltf", br#"{"asset": {"version": "2.0"}}"#.to_vec(), &[]));
    let mut g = quad_gltf(&QUAD_P, &QUAD_I, |_| {});
    let good = embedded(&g);
    let text = String::from_utf8(good.clone()).unwrap();
    c.push(gltf("gltf truncated", "cut.gltf", good[..good.len() / 2].to_vec(), &[]));
    c.push(gltf(
        "gltf index out of range",
        "index.gltf",
        embedded(&quad_gltf(&QUAD_P, &[0, 1, 9], |_| {})),
        &["Panel", "9"],
    ));
    c.push(gltf(
        "gltf degenerate only",
        "flat.gltf",
        embedded(&quad_gltf(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], &[0, 1, 2], |_| {})),
        &[],
    ));
    c.push(gltf(
        "gltf huge coordinates",
        "huge.gltf",
        embedded(&quad_gltf(&[[0.0; 3], [1e20, 0.0, 0.0], [0.0, 1e20, 0.0]], &[0, 1, 2], |_| {})),
        &["1e9"],
    ));
    c.push(gltf(
        "gltf huge scale",
        "scale.gltf",
        embedded(&quad_gltf(&QUAD_P, &QUAD_I, |g| g.root["nodes"][0]["scale"] = json!([1e30, 1e30, 1e30]))),
        &["1e9"],
    ));
    c.push(gltf(
        "gltf nan matrix",
        "matrix.gltf",
        text.replace("\"name\": \"panel\"", "\"name\": \"panel\", \"matrix\": [1e39,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]")
            .into_bytes(),
        &[],
    ));
    c.push(gltf(
        "gltf accessor past buffer",
        "acc.gltf",
        text.replacen("\"count\": 4", "\"count\": 4000", 1).into_bytes(),
        &[],
    ));
    c.push(gltf(
        "gltf view past buffer",
        "view.gltf",
        text.replacen("\"byteLength\": 48", "\"byteLength\": 480000", 1).into_bytes(),
        &[],
    ));
    c.push(gltf("gltf bad base64", "b64.gltf", text.replacen("base64,", "base64,!!!!", 1).into_bytes(), &[]));
    c.push(gltf(
        "gltf missing bin",
        "ext.gltf",
        {
            let dir = temp_dir("malformed-ext");
            let p = g.write_external(&dir.join("ext.gltf"), "ext.bin");
            std::fs::read(p).unwrap()
        },
        &["ext.bin"],
    ));
    c.push(gltf(
        "gltf bad material index",
        "mat.gltf",
        text.replacen("\"material\": 0", "\"material\": 5", 1).into_bytes(),
        &[],
    ));
    // Found by the fuzzer: gltf-json 1.4 panicked on this in its own validation.
    c.push(gltf(
        "gltf position accessor out of range",
        "pos.gltf",
        text.replacen("\"POSITION\": 0", "\"POSITION\": 65536", 1).into_bytes(),
        &["POSITION", "65536", "out of range"],
    ));
    c.push(gltf("gltf bad mesh index", "mesh.gltf", text.replacen("\"mesh\": 0", "\"mesh\": 3", 1).into_bytes(), &[]));
    c.push(gltf(
        "gltf node cycle",
        "cycle.gltf",
        embedded(&quad_gltf(&QUAD_P, &QUAD_I, |g| g.root["nodes"][0]["children"] = json!([0]))),
        &[],
    ));
    c.push(gltf(
        "gltf missing image",
        "img.gltf",
        embedded(&quad_gltf(&QUAD_P, &QUAD_I, |g| {
            g.push("images", json!({ "uri": "nowhere.png" }));
            g.push("textures", json!({ "source": 0 }));
            g.root["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": 0 });
        })),
        &["nowhere.png"],
    ));
    c.push(gltf(
        "gltf bad texture index",
        "tex.gltf",
        embedded(&quad_gltf(&QUAD_P, &QUAD_I, |g| {
            g.root["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": 4 });
        })),
        &[],
    ));
    c.push(gltf(
        "gltf required extension",
        "extreq.gltf",
        embedded(&quad_gltf(&QUAD_P, &QUAD_I, |g| {
            g.push("extensionsRequired", json!("KHR_draco_mesh_compression"));
            g.push("extensionsUsed", json!("KHR_draco_mesh_compression"));
        })),
        &["KHR_draco_mesh_compression"],
    ));
    g = quad_gltf(&QUAD_P, &QUAD_I, |_| {});
    let good_glb = glb(&g);
    c.push(gltf("glb bad magic", "magic.glb", [b"glTX".as_slice(), &good_glb[4..]].concat(), &[]));
    c.push(gltf("glb truncated", "cut.glb", good_glb[..good_glb.len() - 9].to_vec(), &[]));
    c.push(gltf(
        "glb length lies",
        "len.glb",
        {
            let mut b = good_glb.clone();
            b[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
            b
        },
        &[],
    ));
    c.push(gltf(
        "glb chunk length lies",
        "chunk.glb",
        {
            let mut b = good_glb.clone();
            b[12..16].copy_from_slice(&0x7fff_fff0u32.to_le_bytes());
            b
        },
        &[],
    ));
    c.push(gltf("glb only header", "header.glb", good_glb[..12].to_vec(), &[]));

    // ---- command line ----
    c.push(cli("width not a number", &["--width", "wide"], &["--width", "wide"]));
    c.push(cli("spp zero", &["--spp", "0"], &["spp"]));
    c.push(cli("gather rays zero", &["--gather-rays", "0"], &["--gather-rays 0"]));
    c.push(cli("photons too few", &["--photons", "1"], &["--photons 1"]));
    c.push(cli("unshot target one", &["--unshot-target", "1"], &["--unshot-target"]));
    c.push(cli("unknown method", &["--method", "magic"], &["magic"]));
    c.push(case("tile past the count", vec![], &["render", "-o", "{dir}/t.exr", "--tile", "5/4"], &["5/4"]));
    c.push(case("tile garbage", vec![], &["render", "-o", "{dir}/t.exr", "--tile", "x"], &["--tile"]));
    c.push(cli("tile as png", &["--tile", "0/4"], &["out.png", "OpenEXR"]));
    c.push(cli("view out of range", &["--view", "99"], &["99"]));
    c.push(cli("camera path missing", &["--camera-path", "{dir}/nowhere.toml"], &["nowhere.toml"]));
    c.push(case("output extension", vec![], &["render", "-o", "{dir}/out.bmp"], &["out.bmp", ".png or .exr"]));
    c.push(case("output folder missing", vec![], &["render", "-o", "{dir}/no/such/out.png"], &["does not exist"]));
    c.push(case("merge no tiles that exist", vec![], &["merge", "-o", "{dir}/m.exr", "{dir}/t0.exr"], &["t0.exr"]));
    c.push(case(
        "merge a non-exr tile",
        vec![("t0.exr", b"not an exr".to_vec())],
        &["merge", "-o", "{dir}/m.exr", "{dir}/t0.exr"],
        &["t0.exr"],
    ));

    // ---- cache files given as --cache (never overwritten unless they are caches) ----
    for (label, file, bytes) in [
        ("cache is a scene", "c.toml", BASE.as_bytes().to_vec()),
        ("cache is a png", "c.png", vec![0x89, b'P', b'N', b'G', 13, 10, 26, 10, 0, 0]),
        ("cache is one byte", "c.rrcache", b"x".to_vec()),
        ("cache is half a magic", "c.rrcache", b"RRPAS".to_vec()),
        ("cache has another magic", "c.rrcache", b"RRPASS2\0 and more bytes".to_vec()),
    ] {
        c.push(case(
            label,
            vec![(file, bytes)],
            &["render", "-o", "{dir}/o.png", "--cache", &format!("{{dir}}/{file}")],
            &[file, "refusing to overwrite"],
        ));
    }
    c.push(case(
        "cache is a folder",
        vec![("c.rrcache/keep", b"x".to_vec())],
        &["render", "-o", "{dir}/o.png", "--cache", "{dir}/c.rrcache"],
        &["c.rrcache", "directory"],
    ));
    c.push(case(
        "prepare with a scene as cache",
        vec![("s.toml", BASE.as_bytes().to_vec())],
        &["prepare", "{dir}/s.toml", "--cache", "{dir}/s.toml"],
        &["s.toml", "refusing to overwrite"],
    ));
    c
}

fn root() -> PathBuf {
    std::env::temp_dir().join(format!("radioray-malformed-{}", std::process::id()))
}

fn run(case: &Case, index: usize) -> Result<(), String> {
    let dir = root().join(format!("case{index:03}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let mut before = Vec::new();
    for (name, bytes) in &case.files {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).map_err(|e| e.to_string())?;
        std::fs::write(&path, bytes).map_err(|e| e.to_string())?;
        before.push((path, bytes.clone()));
    }
    let d = dir.to_str().unwrap();
    let args: Vec<String> = case.args.iter().map(|a| a.replace("{dir}", d)).collect();
    let out = Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(&args)
        .env("RADIORAY_CACHE_DIR", dir.join("user-cache"))
        .output()
        .map_err(|e| e.to_string())?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut faults = Vec::new();
    if out.status.code() != Some(1) {
        faults.push(format!("exit {:?}, want 1", out.status.code()));
    }
    if stderr.contains("panicked") {
        faults.push("panicked".into());
    }
    for e in &case.expect {
        if !stderr.contains(e.as_str()) {
            faults.push(format!("message lacks {e:?}"));
        }
    }
    for (path, bytes) in &before {
        if std::fs::read(path).ok().as_deref() != Some(bytes.as_slice()) {
            faults.push(format!("{} was changed", path.display()));
        }
    }
    eprintln!("{:<32} {}", case.name, stderr.trim());
    if faults.is_empty() {
        Ok(())
    } else {
        Err(format!("{}: {} (stderr: {})", case.name, faults.join("; "), stderr.trim()))
    }
}

#[test]
fn every_malformed_input_is_an_input_error_naming_the_fault() {
    let cases = cases();
    assert!(cases.len() >= 60, "only {} malformed inputs", cases.len());
    let failures: Vec<String> = cases.iter().enumerate().filter_map(|(i, c)| run(c, i).err()).collect();
    let _ = std::fs::remove_dir_all(root());
    assert!(
        failures.is_empty(),
        "{} of {} malformed inputs handled badly:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!("{} malformed inputs, each exit 1 with its fault named", cases.len());
}
