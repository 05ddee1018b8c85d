//! The paper's figures re-modelled as native scenes (`scenes/paper/`): each renders at a
//! small size and is compared with a golden reference, and each has the object count and
//! the number of source surfaces that shot which the paper gives (section 5).
//! Regenerate a reference only for a change that was meant:
//! `RADIORAY_BLESS=1 cargo test --test paper_scenes`, then look at it.

mod common;

use radioray::render::frame::{render, FrameOptions};
use radioray::scene::{self, Scene};

fn load(file: &str) -> Scene {
    scene::load_scene(&common::repo_path(file)).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders `scenes/paper/NAME.toml` small with the paper's method as the CLI runs it
/// (the indirect component on, no cache), checks the counts and compares it with
/// `tests/golden/paper_NAME.exr`.
fn paper_golden(name: &str, objects: usize, sources: usize, spp: u32, shadow_rays: u32) {
    let mut scene = load(&format!("scenes/paper/{name}.toml"));
    assert_eq!(scene.objects.len(), objects, "{name}: [[objects]] entries");
    let (width, height) = (96, 72);
    scene.camera.width = width;
    scene.camera.height = height;
    scene.settings.spp = spp;
    scene.settings.shadow_rays = shadow_rays;
    scene::validate(&scene).expect("valid test scene");
    let Some(mut renderer) = common::renderer() else { return };
    let out = render(&mut renderer, &scene, &FrameOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    common::assert_no_validation_messages();
    assert_eq!(out.stats.sources, sources, "{name}: source surfaces that shot in pass 1");
    common::check_golden(&format!("paper_{name}"), width, height, &out.pixels, scene.settings.exposure);
}

/// Figure 2: 25 objects, seven source surfaces (two lights and the five faces of the
/// opaque shade), as in the paper.
#[test]
fn fig2_room_with_a_cabinet_and_a_lamp() {
    paper_golden("fig2_room", 25, 7, 2, 8);
}

/// Figure 3: 24 objects, as in the paper. The paper gives no source count; the scene's
/// luminaire has two tubes.
#[test]
fn fig3_five_spheres_on_a_table_and_a_plane_mirror() {
    paper_golden("fig3_spheres", 24, 2, 2, 8);
}

/// Figure 4: 43 objects and 11 source surfaces (four luminaire tubes, the lamp's two lights
/// and its shade's five faces), as in the paper.
#[test]
fn fig4_mirrors_cabinet_luminaire_and_lamp() {
    paper_golden("fig4_mirrors", 43, 11, 2, 4);
}

/// Figure 5: classical ray tracing, one point light in place of the luminaire, no source
/// surfaces (a point light shoots in pass 1 but is not a source surface, so none is
/// counted). The paper gives no counts; the scene keeps figure 4's 43 objects.
#[test]
fn fig5_classical_ray_tracing_with_a_point_light() {
    paper_golden("fig5_whitted", 43, 0, 2, 4);
}
