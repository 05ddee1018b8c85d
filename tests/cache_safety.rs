//! The pass-1 cache never costs the user a file: `--cache` refuses what is not a cache,
//! the default cache lives in the user's cache folder (never beside the scene), and a cache
//! that cannot be written only warns.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("radioray-cache-safety-{}", std::process::id())).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// radioray with its cache folder set to `cache_dir` (the suite's own is left alone).
fn radioray(args: &[&str], cache_dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(args)
        .env("RADIORAY_CACHE_DIR", cache_dir)
        .output()
        .expect("run radioray")
}

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A copy of the small shipped Cornell box, 16x16, in its own folder.
fn scene_copy(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(common::repo_path("scenes/cornell.toml")).expect("cornell.toml");
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write scene");
    path
}

const SMALL: [&str; 7] = ["--width", "16", "--height", "16", "--spp", "1", "-q"];

#[test]
fn cache_named_as_the_scene_is_refused_and_the_scene_survives() {
    let dir = temp_dir("refuse");
    let scene = scene_copy(&dir);
    let before = std::fs::read(&scene).expect("scene");
    let out_png = dir.join("out.png");
    for command in ["render", "prepare"] {
        let mut args = vec![command, scene.to_str().unwrap(), "--cache", scene.to_str().unwrap()];
        if command == "render" {
            args.extend(["-o", out_png.to_str().unwrap()]);
        }
        args.extend(SMALL);
        let out = radioray(&args, &dir.join("cache"));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{command}: want exit 1: {stderr}");
        assert!(stderr.contains("scene.toml") && stderr.contains("not a radioray pass-1 cache"), "{command}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert_eq!(std::fs::read(&scene).expect("scene"), before, "{command}: the scene file was changed");
    }
    assert_eq!(listing(&dir), ["scene.toml"], "nothing else may appear beside the scene");
}

#[test]
fn any_non_cache_file_is_refused_even_a_one_byte_one() {
    let dir = temp_dir("one-byte");
    let precious = dir.join("notes.rrcache");
    std::fs::write(&precious, b"x").expect("write");
    let out =
        radioray(&["render", "-o", dir.join("o.png").to_str().unwrap(), "--cache", precious.to_str().unwrap()], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("notes.rrcache") && stderr.contains("refusing to overwrite"), "{stderr}");
    assert_eq!(std::fs::read(&precious).expect("file"), b"x");
}

#[test]
fn default_cache_goes_to_the_cache_folder_and_the_scene_folder_stays_untouched() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = temp_dir("untouched");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).expect("mkdir");
    let scene = scene_copy(&scenes);
    let cache = dir.join("cache");
    let out_png = dir.join("out.png");
    // A read-only scene folder (root ignores the mode; the listing below checks either way).
    let mut perms = std::fs::metadata(&scenes).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    std::fs::set_permissions(&scenes, perms).expect("chmod");
    let mut args = vec!["render", scene.to_str().unwrap(), "-o", out_png.to_str().unwrap()];
    args.extend(SMALL);
    let first = radioray(&args, &cache);
    assert!(first.status.success(), "render: {}", String::from_utf8_lossy(&first.stderr));
    let second = radioray(&args, &cache);
    assert!(second.status.success(), "render: {}", String::from_utf8_lossy(&second.stderr));
    let (a, b) = (String::from_utf8_lossy(&first.stdout), String::from_utf8_lossy(&second.stdout));
    assert!(a.contains("(saved ") && a.contains("pass1-"), "first render did not save the default cache: {a}");
    assert!(b.contains("(loaded "), "second render did not load it: {b}");
    assert_eq!(listing(&scenes), ["scene.toml"], "a render wrote beside the scene");
    let cached = listing(&cache);
    assert!(cached.iter().any(|n| n.starts_with("pass1-") && n.ends_with(".rrcache")), "{cached:?}");
    assert!(!cached.iter().any(|n| n.ends_with(".tmp")), "a temporary file was left: {cached:?}");
    // The same scene moved elsewhere finds the same cache (content key, not the path).
    let moved = dir.join("moved.toml");
    std::fs::copy(&scene, &moved).expect("copy");
    args[1] = moved.to_str().unwrap();
    let third = radioray(&args, &cache);
    assert!(String::from_utf8_lossy(&third.stdout).contains("(loaded "), "{}", String::from_utf8_lossy(&third.stdout));
}

#[test]
fn an_unwritable_cache_is_a_warning_for_render_and_an_error_for_prepare() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = temp_dir("unwritable");
    let scene = scene_copy(&dir);
    // A folder below a plain file cannot be created, not even by root.
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, b"").expect("write");
    let cache = blocker.join("cache");
    let out_png = dir.join("out.png");
    let mut args = vec!["render", scene.to_str().unwrap(), "-o", out_png.to_str().unwrap()];
    args.extend(SMALL);
    let out = radioray(&args, &cache);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "a cache write failure aborted the render: {stderr}");
    assert!(stderr.contains("warning") && stderr.contains("cannot write the pass-1 cache"), "{stderr}");
    assert!(out_png.exists(), "no image");

    let target = cache.join("farm.rrcache");
    let mut args = vec!["prepare", scene.to_str().unwrap(), "--cache", target.to_str().unwrap()];
    args.extend(SMALL);
    let out = radioray(&args, &cache);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("farm.rrcache") && stderr.contains("prepare could not write"), "{stderr}");
}

#[test]
fn four_renders_at_once_share_one_cache_folder() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = temp_dir("four_at_once");
    let cache = dir.join("cache");
    std::fs::create_dir_all(&cache).expect("cache dir");
    // A scene file: the built-in box has no file to key a default cache by.
    let scene = scene_copy(&dir);
    let size = ["--width", "32", "--height", "32", "--spp", "2", "--shadow-rays", "4"];
    let render_args = |out: &Path| -> Vec<String> {
        let mut a: Vec<String> = vec!["render".into(), scene.to_string_lossy().into_owned(), "-o".into()];
        a.push(out.to_string_lossy().into_owned());
        a.extend(size.iter().map(|s| s.to_string()));
        a
    };
    let alone = dir.join("alone.exr");
    let mut args = render_args(&alone);
    args.push("--no-cache".into());
    let out = radioray(&args.iter().map(String::as_str).collect::<Vec<_>>(), &cache);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected = std::fs::read(&alone).expect("alone");
    // Four processes at once, one cache folder, none of them finding a cache yet.
    let outputs: Vec<PathBuf> = (0..4).map(|i| dir.join(format!("together_{i}.exr"))).collect();
    let children: Vec<std::process::Child> = outputs
        .iter()
        .map(|o| {
            Command::new(env!("CARGO_BIN_EXE_radioray"))
                .args(render_args(o))
                .env("RADIORAY_CACHE_DIR", &cache)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("run radioray")
        })
        .collect();
    for child in children {
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && !stderr.contains("warning"), "a render beside three others: {stderr}");
    }
    for o in &outputs {
        assert!(std::fs::read(o).expect("output") == expected, "{} differs from the render alone", o.display());
    }
    // The cache they left is whole: a fifth render loads it and gives the same bits.
    let fifth = dir.join("fifth.exr");
    let out = radioray(&render_args(&fifth).iter().map(String::as_str).collect::<Vec<_>>(), &cache);
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && said.contains("loaded") && !said.contains("warning"), "{said}");
    assert!(std::fs::read(&fifth).expect("fifth") == expected, "the render from the shared cache differs");
    let names = listing(&cache);
    assert_eq!(names.iter().filter(|n| n.ends_with(".rrcache")).count(), 1, "one pass-1 cache: {names:?}");
    assert!(!names.iter().any(|n| n.ends_with(".tmp")), "temporary files left: {names:?}");
}
