//! Golden images: small renders of the test scenes compared with checked-in linear float
//! references (tests/golden/NAME.exr): channel means and pixels relative, and nv-flip (mean
//! and 99th percentile) on their sRGB (tests/common/mod.rs, check_golden). Every indirect
//! mode, the path tracer and a textured scene have one. Regenerate a reference only for a
//! change that was meant: `RADIORAY_BLESS=1 cargo test --test golden`, then look at it.

mod common;

use glam::Vec3;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions, Method};
use radioray::scene::{self, FormFactorEstimator, Material, Object, PointLight, Scene, Shape, Texture};

fn load(file: &str) -> Scene {
    scene::load_scene(&common::repo_path(file)).unwrap_or_else(|e| panic!("{e}"))
}

/// Pass 2's features in isolation (issue #2's images) use `IndirectMode::None`.
fn golden(name: &str, scene: Scene, width: u32, height: u32, spp: u32, shadow_rays: u32) {
    golden_with(name, scene, width, height, spp, shadow_rays, IndirectMode::None);
}

fn golden_with(name: &str, scene: Scene, width: u32, height: u32, spp: u32, shadow_rays: u32, indirect: IndirectMode) {
    let options =
        FrameOptions { radiosity: RadiositySettings { indirect, ..Default::default() }, ..Default::default() };
    golden_options(name, scene, width, height, spp, shadow_rays, &options);
}

fn golden_options(
    name: &str,
    mut scene: Scene,
    width: u32,
    height: u32,
    spp: u32,
    shadow_rays: u32,
    options: &FrameOptions,
) {
    scene.camera.width = width;
    scene.camera.height = height;
    scene.settings.spp = spp;
    scene.settings.shadow_rays = shadow_rays;
    scene::validate(&scene).expect("valid test scene");
    let Some(mut renderer) = common::renderer() else { return };
    let out = render(&mut renderer, &scene, options).unwrap_or_else(|e| panic!("{name}: {e}"));
    common::assert_no_validation_messages();
    common::check_golden(name, width, height, &out.pixels, scene.settings.exposure);
}

#[test]
fn cornell_direct_light() {
    golden("cornell_direct", scene::cornell_box(), 128, 128, 4, 16);
}

#[test]
fn mirror_and_glass_spheres_under_a_point_light() {
    golden("mirror_glass", load("scenes/mirror_glass.toml"), 160, 120, 4, 1);
}

#[test]
fn soft_shadow_area_estimator() {
    let mut s = load("scenes/soft_shadow.toml");
    s.settings.form_factor = FormFactorEstimator::Area;
    golden("soft_shadow_area", s, 160, 120, 2, 16);
}

#[test]
fn soft_shadow_disc_estimator() {
    let mut s = load("scenes/soft_shadow.toml");
    s.settings.form_factor = FormFactorEstimator::Disc;
    golden("soft_shadow_disc", s, 160, 120, 2, 16);
}

#[test]
fn soft_shadow_analytic_estimator() {
    let mut s = load("scenes/soft_shadow.toml");
    s.settings.form_factor = FormFactorEstimator::Analytic;
    golden("soft_shadow_analytic", s, 160, 120, 2, 16);
}

#[test]
fn spheres_and_cylinders_on_a_floor() {
    golden("primitives", load("scenes/primitives.toml"), 160, 120, 4, 16);
}

#[test]
fn cornell_with_the_indirect_component() {
    golden_with("cornell_indirect", scene::cornell_box(), 128, 128, 4, 16, IndirectMode::Face);
}

#[test]
fn room_lit_through_a_lamp_shade_marked_as_a_source() {
    golden_with("lamp_shade_room", load("scenes/lamp_shade_room.toml"), 160, 120, 2, 16, IndirectMode::Face);
}

#[test]
fn cornell_with_the_indirect_term_on_patches() {
    golden_with("cornell_patch", scene::cornell_box(), 128, 128, 4, 16, IndirectMode::Patch);
}

#[test]
fn cornell_with_the_vertex_indirect_term() {
    golden_with("cornell_vertex", scene::cornell_box(), 96, 96, 4, 16, IndirectMode::Vertex);
}

#[test]
fn cornell_with_the_gathered_indirect_term() {
    golden_with("cornell_gather", scene::cornell_box(), 96, 96, 4, 16, IndirectMode::Gather);
}

#[test]
fn cornell_by_the_path_tracer() {
    let options = FrameOptions { method: Method::Path, ..Default::default() };
    golden_options("cornell_path", scene::cornell_box(), 64, 64, 64, 1, &options);
}

/// A floor textured with a 4 × 4 checker of mid-range sRGB texels (a missing sRGB decode
/// or a wrong texel lookup changes the linear values), under a point light and a small
/// area source, with the indirect term (pass 1 uses the texture's mean).
fn textured_floor() -> Scene {
    let mut scene = scene::cornell_box();
    scene.camera.eye = Vec3::new(0.0, 2.0, -3.0);
    scene.camera.target = Vec3::ZERO;
    scene.camera.up = Vec3::Y;
    scene.camera.fov_y_deg = 45.0;
    let texels =
        (0..16).map(|i| if (i % 4 + i / 4) % 2 == 0 { [200, 120, 40, 255] } else { [40, 90, 160, 255] }).collect();
    let vertices = vec![
        Vec3::new(-2.0, 0.0, -2.0),
        Vec3::new(-2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, -2.0),
    ];
    scene.materials = vec![
        Material {
            name: "checker".into(),
            diffuse: Vec3::splat(0.9),
            ior: 1.5,
            texture: Some(0),
            ..Default::default()
        },
        Material { name: "lamp".into(), emission: Vec3::splat(40.0), ior: 1.5, ..Default::default() },
        Material { name: "wall".into(), diffuse: Vec3::splat(0.6), ior: 1.5, ..Default::default() },
    ];
    scene.objects = vec![
        Object {
            name: "floor".into(),
            material: 0,
            shape: Shape::Mesh {
                vertices,
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                uvs: vec![[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]],
            },
            source: None,
        },
        Object {
            name: "back wall".into(),
            material: 2,
            shape: Shape::Quad {
                origin: Vec3::new(-2.0, 0.0, 2.0),
                edge_u: Vec3::new(0.0, 2.0, 0.0),
                edge_v: Vec3::new(4.0, 0.0, 0.0),
            },
            source: None,
        },
        // Faces down: (0.5, 0, 0) × (0, 0, 0.5) points −y.
        Object {
            name: "lamp".into(),
            material: 1,
            shape: Shape::Quad {
                origin: Vec3::new(-0.25, 1.8, -0.25),
                edge_u: Vec3::new(0.5, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 0.5),
            },
            source: None,
        },
    ];
    scene.point_lights =
        vec![PointLight { name: "bulb".into(), position: Vec3::new(1.2, 1.5, -1.0), intensity: Vec3::splat(3.0) }];
    scene.textures = vec![Texture { name: "checker".into(), width: 4, height: 4, texels }];
    scene
}

#[test]
fn textured_floor_with_the_indirect_component() {
    golden_with("textured_floor", textured_floor(), 96, 72, 4, 16, IndirectMode::Face);
}

/// The golden check itself, on a real golden with planted defects (no GPU): the unchanged
/// image passes; a thin object lost over 10 pixels of the 128² image fails (the limits
/// before this allowed 82); a uniform 0.1 % shift fails the channel means.
#[test]
fn golden_check_fails_on_planted_localised_and_uniform_errors() {
    let (w, h, reference) = common::read_golden("cornell_indirect");
    assert_eq!((w, h), (128, 128));
    let verdict = |pixels: &[[f32; 3]]| common::golden_verdict(w, h, pixels, &reference, 0.0).failures;
    assert!(verdict(&reference).is_empty(), "the golden against itself: {:?}", verdict(&reference));

    // A thin dark object missing: a vertical run of 10 pixels on the back wall (x = 64,
    // rows 40-49) lit 1.5x (its shadow gone).
    let mut leak = reference.clone();
    for y in 40..50 {
        for c in 0..3 {
            leak[y * 128 + 64][c] *= 1.5;
        }
    }
    let failures = verdict(&leak);
    assert!(failures.iter().any(|f| f.contains("10 pixels differ")), "10 wrong pixels passed: {failures:?}");

    let mut brighter = reference.clone();
    brighter.iter_mut().flatten().for_each(|c| *c *= 1.001);
    let failures = verdict(&brighter);
    assert!(failures.iter().filter(|f| f.starts_with("channel")).count() == 3, "a 0.1 % shift passed: {failures:?}");
}

/// scenes/whitted.toml, the classical ray-tracing scene (a point light, a glass ball and
/// mirrors), with the default indirect term.
#[test]
fn whitted_scene_with_glass_and_mirrors() {
    golden_with("whitted", load("scenes/whitted.toml"), 128, 96, 4, 1, IndirectMode::Face);
}
