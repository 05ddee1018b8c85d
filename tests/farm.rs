//! Render farms through the command line: views (`[[cameras]]`, a camera path, `--view`),
//! frame numbers in output names, `prepare`, row tiles (`--tile I/N`) and `merge`: merged
//! tiles equal a single render bit for bit, views from a shared cache equal views rendered
//! alone, and every mistake is a one-line input error. (ci/slurm/test.sh runs the same
//! through a real single-node Slurm.) Every render here is a child process; under
//! ci/test.sh it runs with the validation layers on and fails on any message.

mod common;

use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn gpu() -> bool {
    !common::gpu_tests_skipped()
}

const SMALL: [&str; 8] = ["--width", "32", "--height", "24", "--spp", "1", "--shadow-rays", "4"];

/// A copy of the Cornell box with two more views, as `name` (each test its own file: the
/// tests run in parallel).
fn cornell_with_views(name: &str) -> PathBuf {
    let text = std::fs::read_to_string(common::repo_path("scenes/cornell.toml")).expect("cornell.toml");
    let views = r#"
[[cameras]]
name = "closer"
eye = [278, 273, -400]
target = [278, 250, 280]
up = [0, 1, 0]
fov_y_deg = 45
width = 32
height = 24

[[cameras]]
name = "left"
eye = [450, 300, -350]
target = [250, 200, 300]
up = [0, 1, 0]
fov_y_deg = 45
width = 32
height = 24
"#;
    let path = common::temp(name);
    std::fs::write(&path, format!("{text}\n{views}")).expect("write scene");
    path
}

#[test]
fn merged_tiles_are_the_single_render_bit_for_bit() {
    if !gpu() {
        return;
    }
    let cache = common::temp("tiles.rrcache");
    let _ = std::fs::remove_file(&cache);
    let summary = common::ok(&[&["prepare", "--cache", s(&cache), "-q"][..], &SMALL].concat());
    assert!(summary.contains("saved"), "prepare: {summary}");
    let mut tiles = Vec::new();
    for i in 0..3 {
        let tile = common::temp(&format!("tile_{i}.exr"));
        let spec = format!("{i}/3");
        let line = common::ok(
            &[&["render", "--cache", s(&cache), "--tile", &spec, "-o", s(&tile), "-q"][..], &SMALL].concat(),
        );
        assert!(line.contains("(loaded"), "tile {i} did not load the prepared pass 1: {line}");
        tiles.push(tile);
    }
    let merged = common::temp("merged.exr");
    let mut args = vec!["merge", "-o", s(&merged)];
    // Any order.
    args.extend([s(&tiles[2]), s(&tiles[0]), s(&tiles[1])]);
    common::ok(&args);
    let single = common::temp("single.exr");
    common::ok(&[&["render", "--no-cache", "-o", s(&single), "-q"][..], &SMALL].concat());
    assert!(
        std::fs::read(&merged).unwrap() == std::fs::read(&single).unwrap(),
        "merged tiles differ from the single render"
    );

    // A missing tile is named; a tile of another render (more samples) is refused.
    common::input_error(
        &["merge", "-o", s(&common::temp("m.exr")), s(&tiles[0]), s(&tiles[2])],
        &["1 of 3 tiles missing: 1"],
    );
    let other = common::temp("other_1.exr");
    let mut more = SMALL.to_vec();
    more[5] = "2";
    common::ok(&[&["render", "--no-cache", "--tile", "1/3", "-o", s(&other), "-q"][..], &more].concat());
    common::input_error(
        &["merge", "-o", s(&common::temp("m.exr")), s(&tiles[0]), s(&other), s(&tiles[2])],
        &["other_1.exr", "does not belong with", "render settings"],
    );
    common::input_error(&["merge", "-o", s(&common::temp("m.exr")), s(&tiles[0]), s(&tiles[0])], &["tile 0 is also"]);

    // Tiles traced by the two traversals do not merge (they may differ in a rare edge pixel).
    if common::skipped(common::Skip::RayQuery) {
        return;
    }
    let traced: Vec<PathBuf> = ["bvh", "rayquery", "bvh"]
        .iter()
        .enumerate()
        .map(|(i, accel)| {
            let tile = common::temp(&format!("accel_{i}.exr"));
            let index = format!("{i}/3");
            common::ok(
                &[&["render", "--no-cache", "--tile", &index, "--accel", accel, "-o", s(&tile), "-q"][..], &SMALL]
                    .concat(),
            );
            tile
        })
        .collect();
    common::input_error(
        &["merge", "-o", s(&common::temp("m.exr")), s(&traced[0]), s(&traced[1]), s(&traced[2])],
        &["accel_1.exr", "does not belong with", "render settings"],
    );
}

#[test]
fn views_from_one_prepared_cache_are_the_views_rendered_alone() {
    if !gpu() {
        return;
    }
    let scene = cornell_with_views("views.toml");
    let cache = common::temp("views.rrcache");
    let _ = std::fs::remove_file(&cache);
    common::ok(&["prepare", s(&scene), "--cache", s(&cache), "-q", "--spp", "1", "--shadow-rays", "4"]);
    let pattern = common::temp("frame_###.exr");
    for (v, name) in [(0, "0"), (1, "closer"), (2, "2")] {
        let line = common::ok(&[
            "render",
            s(&scene),
            "--cache",
            s(&cache),
            "--view",
            name,
            "-o",
            s(&pattern),
            "-q",
            "--spp",
            "1",
            "--shadow-rays",
            "4",
        ]);
        assert!(line.contains("(loaded"), "view {name}: {line}");
        let alone = common::temp(&format!("alone_{v}.exr"));
        common::ok(&[
            "render",
            s(&scene),
            "--no-cache",
            "--view",
            name,
            "-o",
            s(&alone),
            "-q",
            "--spp",
            "1",
            "--shadow-rays",
            "4",
        ]);
        let framed = common::temp(&format!("frame_00{v}.exr"));
        assert!(
            std::fs::read(&framed).unwrap() == std::fs::read(&alone).unwrap(),
            "view {name} from the cache differs"
        );
    }
}

#[test]
fn farm_mistakes_are_input_errors() {
    let scene = cornell_with_views("mistakes.toml");
    let out = common::temp("x.exr");
    common::input_error(
        &["render", s(&scene), "--view", "3", "-o", s(&out)],
        &["--view 3", "3 views", "0 'camera'", "1 'closer'", "2 'left'"],
    );
    common::input_error(
        &["render", s(&scene), "--view", "top", "-o", s(&out)],
        &["--view 'top'", "no view of that name"],
    );
    common::input_error(&["render", "--tile", "3/3", "-o", s(&out)], &["--tile 3/3", "not below"]);
    common::input_error(&["render", "--tile", "1", "-o", s(&out)], &["--tile 1", "I/N"]);
    common::input_error(&["render", "--tile", "0/2", "-o", s(&common::temp("x.png"))], &["x.png", "OpenEXR"]);
    common::input_error(&["prepare"], &["--cache FILE"]);
    common::input_error(
        &["merge", "-o", s(&common::temp("m.exr")), s(&common::temp("no-such-tile.exr"))],
        &["no-such-tile.exr", "cannot read"],
    );
    // Views in a scene: names unique, keys checked.
    let text = std::fs::read_to_string(&scene).unwrap();
    let twice = common::temp("twice.toml");
    std::fs::write(&twice, text.replace("name = \"left\"", "name = \"closer\"")).unwrap();
    common::input_error(&["render", s(&twice), "-o", s(&out)], &["twice.toml", "view 'closer'", "used by view 1 too"]);
    let typo = common::temp("typo.toml");
    std::fs::write(&typo, text.replace("name = \"left\"\neye", "name = \"left\"\neyes")).unwrap();
    common::input_error(&["render", s(&typo), "-o", s(&out)], &["typo.toml", "view 'left'", "eyes"]);
    // A camera path: only [[cameras]], each complete.
    let path = common::temp("path.toml");
    std::fs::write(&path, "[camera]\neye = [0, 0, 0]\n").unwrap();
    common::input_error(&["render", "--camera-path", s(&path), "-o", s(&out)], &["path.toml", "only [[cameras]]"]);
    std::fs::write(&path, "[[cameras]]\nname = \"a\"\neye = [0, 0, 0]\n").unwrap();
    common::input_error(&["render", "--camera-path", s(&path), "-o", s(&out)], &["path.toml", "view 'a'", "target"]);
    common::input_error(
        &["render", "--camera-path", s(&common::temp("none.toml")), "-o", s(&out)],
        &["none.toml", "cannot read"],
    );
}
