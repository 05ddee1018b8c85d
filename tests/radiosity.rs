//! The RadioRay method's analytic and bookkeeping checks: the closed sphere, energy
//! conservation in a closed box, the fixed number of steps, and bad input.

mod common;

use glam::Vec3;
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::radiosity::{IndirectMode, RadiositySettings, SourceLimit};
use radioray::render::frame::{render, FrameOptions};
use radioray::render::probe::ProbeRequest;
use radioray::render::Session;
use radioray::scene::*;

fn material(name: &str, rho: f32, emission: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: Vec3::splat(rho),
        emission: Vec3::splat(emission),
        mirror: Vec3::ZERO,
        transmission: Vec3::ZERO,
        ior: 1.5,
        texture: None,
    }
}

fn object(name: &str, material: usize, shape: Shape) -> Object {
    Object { name: name.into(), material, shape, source: None }
}

fn camera() -> Camera {
    Camera { eye: Vec3::new(0.0, 0.0, -0.5), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 60.0, width: 16, height: 16 }
}

/// A closed analytic sphere of radius 1 and reflectance ρ, with a small square emitter of
/// side `a` just inside its bottom (corners a hair inside the sphere), facing up.
fn sphere_scene(rho: f32, a: f32, radiance: f32) -> Scene {
    let y = -(1.0 - a * a / 2.0).sqrt() + 1e-4;
    Scene {
        origin: "sphere test".into(),
        camera: camera(),
        materials: vec![material("wall", rho, 0.0), material("patch", rho, radiance)],
        objects: vec![
            object("sphere", 0, Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }),
            object(
                "patch",
                1,
                Shape::Quad {
                    origin: Vec3::new(-a / 2.0, y, -a / 2.0),
                    edge_u: Vec3::new(0.0, 0.0, a),
                    edge_v: Vec3::new(a, 0.0, 0.0),
                },
            ),
        ],
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { form_factor: FormFactorEstimator::Analytic, shadow_rays: 16, ..Default::default() },
    }
}

#[test]
fn sphere_interior_matches_the_closed_form() {
    let a = 0.1f32;
    let radiance = 100.0;
    let e = std::f64::consts::PI * radiance as f64;
    let a_e = (a * a) as f64;
    let a_total = 4.0 * std::f64::consts::PI;
    for rho in [0.3f32, 0.5, 0.8] {
        let scene = sphere_scene(rho, a, radiance);
        let Some(mut renderer) = common::renderer() else { return };
        // Points on the sphere away from the patch, normals facing inwards.
        let mut queries = Vec::new();
        for i in 0..64 {
            let theta = 0.35 + 2.4 * (i as f32 + 0.5) / 64.0; // from the pole, radians
            let phi = i as f32 * 2.399;
            let d = Vec3::new(theta.sin() * phi.cos(), -theta.cos(), theta.sin() * phi.sin());
            let x = d * (1.0 - 1e-4);
            // Face 0 (the sphere), its back side (the inside): a.w = 2·0 + 1.
            queries.push(GpuProbeQuery { a: [x.x, x.y, x.z, 1.0], b: [-d.x, -d.y, -d.z, 0.0] });
        }
        let request = ProbeRequest {
            mode: probe_mode::RADIOSITY,
            source: 0,
            seed: 1,
            shadow_rays: 16,
            form_factor: FormFactorEstimator::Analytic,
            adaptive_shadow_rays: false,
            queries: &queries,
        };
        let mut session = Session::new(&mut *renderer, &scene).expect("prepare");
        let out = session.probe(&scene.camera, &scene.settings, &FrameOptions::default(), &request).expect("probe");
        drop(session);
        common::assert_no_validation_messages();
        let rho = rho as f64;
        let want = rho * e * a_e / (a_total * (1.0 - rho));
        let tolerance = a_e / a_total;
        let (mut worst, mut worst_ideal) = (0.0f64, 0.0f64);
        for (q, r) in queries.iter().zip(&out) {
            // The closed form assumes the emitter lies on the sphere, where F = A_e / A_total
            // from every point. A flat square bulges in by its sagitta a²/(4R), which moves
            // F by up to π·A_e/A_total; so the direct part is taken exactly (Lambert, f64)
            // for the flat square, and the method (pass 1, reduction, pass 2) is held to
            // A_e/A_total against that.
            let x = glam::DVec3::new(q.a[0] as f64, q.a[1] as f64, q.a[2] as f64);
            let n = glam::DVec3::new(q.b[0] as f64, q.b[1] as f64, q.b[2] as f64);
            let f = lambert_square(&scene, x, n);
            let exact_direct = rho * e * f;
            let ideal_direct = rho * e * a_e / a_total;
            let expected = want - ideal_direct + exact_direct;
            worst = worst.max((r[1] as f64 - expected).abs() / expected);
            worst_ideal = worst_ideal.max((r[1] as f64 - want).abs() / want);
        }
        eprintln!(
            "sphere interior rho = {rho}: B = {want:.5}; worst relative error {worst:.2e} with the flat emitter's exact \
             direct term, {worst_ideal:.2e} against the ideal closed form (tolerance {tolerance:.2e})"
        );
        assert!(worst < tolerance, "rho = {rho}: worst relative error {worst:.3e} > A_e/A_total = {tolerance:.3e}");
        let bulge = std::f64::consts::PI * tolerance;
        assert!(worst_ideal < tolerance + bulge, "rho = {rho}: {worst_ideal:.3e} from the ideal closed form");
    }
}

/// Lambert's contour formula (f64) for the emitting square of `sphere_scene` seen from x.
fn lambert_square(scene: &Scene, x: glam::DVec3, n: glam::DVec3) -> f64 {
    let Shape::Quad { origin, edge_u, edge_v } = &scene.objects[1].shape else { unreachable!() };
    let (o, u, v) = (origin.as_dvec3(), edge_u.as_dvec3(), edge_v.as_dvec3());
    let corners = [o, o + u, o + u + v, o + v];
    let mut sum = 0.0;
    for i in 0..4 {
        let (a, b) = ((corners[i] - x).normalize(), (corners[(i + 1) % 4] - x).normalize());
        let c = a.cross(b);
        sum += c.length().atan2(a.dot(b)) * n.dot(c.normalize());
    }
    sum.abs() / (2.0 * std::f64::consts::PI)
}

/// The Cornell box closed with a front wall: every watt lands somewhere.
fn closed_cornell() -> Scene {
    let mut s = cornell_box();
    let white = s.materials.iter().position(|m| m.name == "white").expect("white");
    s.objects.push(Object {
        name: "front wall".into(),
        material: white,
        // Exactly the opening at z = 0 (the red wall leans), facing +z into the box.
        shape: Shape::Polygon {
            vertices: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(552.8, 0.0, 0.0),
                Vec3::new(556.0, 548.8, 0.0),
                Vec3::new(0.0, 548.8, 0.0),
            ],
        },
        source: None,
    });
    s.camera.eye = Vec3::new(278.0, 273.0, 10.0);
    s.camera.fov_y_deg = 80.0;
    s.camera.width = 16;
    s.camera.height = 16;
    s
}

#[test]
fn energy_is_conserved_at_every_step_in_a_closed_box() {
    // Every material of the closed Cornell box has one lobe (diffuse), so each photon's
    // deposits add up to its power exactly: the measured balance must be zero to rounding
    // at every step, automatic sources (which pass light on) included, and next to nothing
    // may escape. Measured: imbalance below 1e-7 per channel.
    let scene = closed_cornell();
    let Some(mut renderer) = common::renderer() else { return };
    let options = FrameOptions {
        radiosity: RadiositySettings { sources: SourceLimit::Auto, unshot_target: 0.1, ..Default::default() },
        ..Default::default()
    };
    let out = render(&mut renderer, &scene, &options).expect("render");
    common::assert_no_validation_messages();
    let report = out.stats.energy.expect("pass 1 ran");
    assert!(report.steps.len() > 2, "auto sources must take several steps: {}", report.steps.len());
    for (i, step) in report.steps.iter().enumerate() {
        for c in 0..3 {
            // The walls are separate meshes meeting at edges, which the f32 ray-triangle
            // test does not make watertight: a few photons in a million slip through an
            // edge (measured: 0.35 W of 1.0e5 W shot, 3.5e-6, at one step of five).
            let escaped = step.photons.escaped[c] / step.photons.shot[c];
            assert!(escaped < 1e-5, "step {i} ({}): {escaped:.2e} of the light escaped a closed box", step.shooter);
            let im = step.photons.imbalance()[c];
            assert!(im.abs() < 1e-6, "step {i} ({}): channel {c} imbalance {im:.2e}", step.shooter);
        }
    }
    for (c, im) in report.imbalance().iter().enumerate() {
        assert!(im.abs() < 1e-6, "channel {c}: final imbalance {im:.2e}");
    }
    // What the automatic sources were passed is what they shot beyond their emission.
    let (passed, reshot) = (report.photons.passed[1], report.reshot[1]);
    assert!(passed > 0.0 && (reshot - passed).abs() / passed < 1e-5, "passed {passed:.4e} W, reshot {reshot:.4e} W");
    eprintln!(
        "closed box: {} steps, final imbalance {:?}, passed {passed:.4e} W, reshot {reshot:.4e} W",
        report.steps.len(),
        report.imbalance()
    );
}

#[test]
fn the_balance_fails_when_a_photon_is_lost() {
    // Fault injection: photon 0 of every shooter vanishes after its power was counted as
    // shot. Its share, 1/65536 of the step, must show as an imbalance (far above the
    // rounding the test above allows), so the check can fail on physics.
    let scene = closed_cornell();
    let Some(mut renderer) = common::renderer() else { return };
    let options = FrameOptions {
        radiosity: RadiositySettings { inject_photon_loss: true, ..Default::default() },
        ..Default::default()
    };
    let report = render(&mut renderer, &scene, &options).expect("render").stats.energy.expect("pass 1");
    common::assert_no_validation_messages();
    let share = 1.0 / RadiositySettings::default().photons as f64;
    for (c, im) in report.imbalance().iter().enumerate() {
        eprintln!("lost photon: channel {c} imbalance {im:.3e} (one photon's share {share:.3e})");
        assert!(*im > 0.5 * share && *im < 2.0 * share, "channel {c}: imbalance {im:.3e}, one photon is {share:.3e}");
    }
}

#[test]
fn auto_sources_reach_the_unshot_target() {
    let scene = closed_cornell();
    let Some(mut renderer) = common::renderer() else { return };
    let options = FrameOptions {
        radiosity: RadiositySettings { sources: SourceLimit::Auto, unshot_target: 0.3, ..Default::default() },
        ..Default::default()
    };
    let report = render(&mut renderer, &scene, &options).expect("render").stats.energy.expect("pass 1");
    let fractions: Vec<f64> = report.steps.iter().map(|s| s.unshot_fraction).collect();
    assert!(*fractions.last().unwrap() < 0.3, "auto stopped above the target: {fractions:?}");
    assert!(fractions[..fractions.len() - 1].iter().all(|&f| f >= 0.3), "auto went on past the target: {fractions:?}");
}

fn image_distance(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs() as f64).sum::<f64>()).sum::<f64>() / a.len() as f64
}

#[test]
fn fixed_steps_shoot_the_strongest_first_and_approach_all_sources() {
    let mut scene = load_scene(&common::repo_path("scenes/lamp_shade_room.toml")).expect("scene");
    scene.camera.width = 40;
    scene.camera.height = 30;
    scene.settings.spp = 1;
    scene.settings.shadow_rays = 8;
    let Some(mut renderer) = common::renderer() else { return };
    let with =
        |sources| FrameOptions { radiosity: RadiositySettings { sources, ..Default::default() }, ..Default::default() };
    let all = render(&mut renderer, &scene, &with(SourceLimit::All)).expect("render");
    let steps = all.stats.energy.as_ref().expect("pass 1").steps.len() as u32;
    assert_eq!(steps, 6, "two bulbs and four shade faces");
    let mut previous = f64::INFINITY;
    let mut distances = Vec::new();
    for k in 1..=steps {
        let out = render(&mut renderer, &scene, &with(SourceLimit::Count(k))).expect("render");
        let report = out.stats.energy.expect("pass 1");
        // k vertex-radiosity steps; the emitters past k still light the room (pass 2 and
        // photons), as photon-only steps after them.
        let vertex_steps = report.steps.iter().filter(|s| s.vertex_step).count() as u32;
        assert_eq!(vertex_steps, k);
        assert!(report.steps.iter().skip(k as usize).all(|s| !s.vertex_step && s.shooter.starts_with("bulb")));
        if k == 1 {
            // The bulbs tie in power; the tie goes to the one declared first.
            assert_eq!(report.steps[0].shooter, "bulb down");
        }
        let d = image_distance(&out.pixels, &all.pixels);
        distances.push(d);
        // Step 2 (the other bulb) changes nothing but float rounding: a bulb past
        // --sources N lights pass 2 and shoots photons all the same (measured: distances
        // 0.0650177 at k = 1 and 2, 6e-9 apart).
        assert!(d <= previous * (1.0 + 1e-6), "{k} sources moved away from the all-sources image: {distances:?}");
        previous = d;
    }
    assert_eq!(*distances.last().unwrap(), 0.0, "all steps must give the all-sources image exactly");
    common::assert_no_validation_messages();
}

#[test]
fn a_scene_that_reflects_all_light_is_an_input_error() {
    // A closed sphere that absorbs nothing: the indirect light grows without bound. The
    // photons measure each bounce keeping all the power; the paper's R = 1/(1 − ρ_avg) is
    // undefined. Both are bad input, named.
    let mut scene = sphere_scene(1.0, 0.1, 10.0);
    scene.materials[1].diffuse = Vec3::ONE;
    let Some(mut renderer) = common::renderer() else { return };
    for indirect in [IndirectMode::Face, IndirectMode::Paper] {
        let options =
            FrameOptions { radiosity: RadiositySettings { indirect, ..Default::default() }, ..Default::default() };
        let err = match render(&mut renderer, &scene, &options) {
            Ok(_) => panic!("{indirect:?}: rho = 1 in a closed sphere must be refused"),
            Err(e) => e,
        };
        assert_eq!(err.exit_code(), 1);
        let msg = err.to_string();
        assert!(msg.contains("sphere test") && msg.contains("reflects all light"), "{indirect:?}: {msg}");
    }
}

#[test]
fn a_source_that_is_a_sphere_is_an_input_error() {
    let mut scene = sphere_scene(0.5, 0.1, 10.0);
    scene.objects[0].source = Some(true);
    let err = validate(&scene).expect_err("a sphere cannot be a source");
    assert!(err.to_string().contains("sphere") && err.to_string().contains("planar"), "{err}");
}

#[test]
fn a_non_planar_source_is_an_input_error() {
    let mut scene = sphere_scene(0.5, 0.1, 10.0);
    scene.objects.push(Object {
        name: "bent".into(),
        material: 0,
        shape: Shape::Polygon {
            vertices: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.2, 0.0, 0.0),
                Vec3::new(0.2, 0.1, 0.2),
                Vec3::new(0.0, 0.0, 0.2),
            ],
        },
        source: Some(true),
    });
    let err = validate(&scene).expect_err("a bent polygon cannot be a source");
    assert!(err.to_string().contains("bent") && err.to_string().contains("planar"), "{err}");
}
