//! Golden images: small renders of the test scenes compared with checked-in references
//! through nv-flip (mean and 99th percentile). Regenerate a reference only for a change
//! that was meant: `RADIORAY_BLESS=1 cargo test --test golden`, then look at it.

mod common;

use radioray::image_io::to_srgb8;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions};
use radioray::scene::{self, FormFactorEstimator, Scene};

fn load(file: &str) -> Scene {
    scene::load_scene(&common::repo_path(file)).unwrap_or_else(|e| panic!("{e}"))
}

/// Pass 2's features in isolation (issue #2's images) use `IndirectMode::None`.
fn golden(name: &str, scene: Scene, width: u32, height: u32, spp: u32, shadow_rays: u32) {
    golden_with(name, scene, width, height, spp, shadow_rays, IndirectMode::None);
}

fn golden_with(
    name: &str,
    mut scene: Scene,
    width: u32,
    height: u32,
    spp: u32,
    shadow_rays: u32,
    indirect: IndirectMode,
) {
    scene.camera.width = width;
    scene.camera.height = height;
    scene.settings.spp = spp;
    scene.settings.shadow_rays = shadow_rays;
    scene::validate(&scene).expect("valid test scene");
    let Some(mut renderer) = common::renderer() else { return };
    let options =
        FrameOptions { radiosity: RadiositySettings { indirect, ..Default::default() }, ..Default::default() };
    let out = render(&mut renderer, &scene, &options).unwrap_or_else(|e| panic!("{name}: {e}"));
    common::assert_no_validation_messages();
    assert!(out.pixels.iter().flatten().all(|c| c.is_finite()), "{name}: non-finite pixels");
    let srgb = to_srgb8(&out.pixels, scene.settings.exposure);
    common::check_golden(name, width, height, &srgb);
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
