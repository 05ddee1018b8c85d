//! Pass-1 sample points where vertex sampling leaks: a box standing on a floor. The box's
//! bottom lies in the floor's plane and floor vertices lie under the box; neither may
//! receive light through the contact, and the box's lower corners may not be shadowed by
//! the floor they stand on, in any channel. (README: "Sample points".)

mod common;

use glam::Vec3;
use radioray::render::frame::FrameOptions;
use radioray::render::Session;
use radioray::resident::arrays::SceneArrays;
use radioray::scene::*;

fn scene() -> Scene {
    let m = |name: &str, rho: f32, e: f32| Material {
        name: name.into(),
        diffuse: Vec3::splat(rho),
        emission: Vec3::splat(e),
        mirror: Vec3::ZERO,
        transmission: Vec3::ZERO,
        ior: 1.5,
        texture: None,
    };
    // A 4 × 4 grid floor: its vertex at the origin lies under the box.
    let mut vertices = Vec::new();
    for j in 0..5 {
        for i in 0..5 {
            vertices.push(Vec3::new(i as f32 - 2.0, 0.0, j as f32 - 2.0));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..4u32 {
        for i in 0..4u32 {
            let a = j * 5 + i;
            triangles.push([a, a + 5, a + 1]);
            triangles.push([a + 1, a + 5, a + 6]);
        }
    }
    Scene {
        origin: "box on floor".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 2.0, -4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 50.0,
            width: 8,
            height: 8,
        },
        // Grey surfaces under a coloured light: see [`contact_verdict`].
        materials: vec![
            m("floor", 0.5, 0.0),
            m("box", 0.5, 0.0),
            Material { emission: Vec3::from(LIGHT), ..m("light", 0.5, 0.0) },
        ],
        objects: vec![
            Object {
                name: "floor".into(),
                material: 0,
                shape: Shape::Mesh { vertices, triangles, uvs: vec![] },
                source: None,
            },
            Object {
                name: "box".into(),
                material: 1,
                shape: Shape::Box {
                    min: Vec3::new(-0.5, 0.0, -0.5),
                    max: Vec3::new(0.5, 0.6, 0.5),
                    rotate_y_deg: 30.0,
                },
                source: None,
            },
            Object {
                name: "light".into(),
                material: 2,
                // Above and to the side, so the box's sides facing it are lit to the ground.
                shape: Shape::Quad { origin: Vec3::new(-2.0, 2.5, -2.0), edge_u: Vec3::X, edge_v: Vec3::Z },
                source: None,
            },
        ],
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { form_factor: FormFactorEstimator::Analytic, shadow_rays: 16, ..Default::default() },
    }
}

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// The light's colour: the surfaces are grey, so every point's radiosity has it.
const LIGHT: [f32; 3] = [10.0, 6.0, 3.0];

/// The sample points the test is about.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Role {
    /// On the box's bottom, pressed against the floor: its outside is the floor, its inside the box.
    BoxBottom,
    /// On the floor, under the box.
    UnderBox,
    /// A lower corner of a box side facing the light: lit, not shadowed by the floor.
    LowerLitCorner,
}

/// Every sample point: its index, position and role, if any.
fn sample_points(scene: &Scene, arrays: &SceneArrays) -> Vec<(usize, Vec3, Option<Role>)> {
    let mut points = Vec::new();
    for face in &arrays.faces {
        let name = &scene.objects[face.object as usize].name;
        for k in face.first_sample..face.first_sample + face.sample_count {
            let s = &arrays.samples[k as usize];
            let p = Vec3::new(s.position[0], s.position[1], s.position[2]);
            let n = Vec3::new(s.normal[0], s.normal[1], s.normal[2]);
            let role = if name == "box" && n.y < -0.9 {
                Some(Role::BoxBottom)
            } else if name == "floor" && p.x.abs() < 0.3 && p.z.abs() < 0.3 {
                Some(Role::UnderBox)
            } else if name == "box" && n.y.abs() < 0.1 && p.y < 0.01 && n.dot(Vec3::new(-1.0, 0.0, -1.0)) > 0.0 {
                Some(Role::LowerLitCorner)
            } else {
                None
            };
            points.push((k as usize, p, role));
        }
    }
    points
}

/// How far a point's B_c / E_c may be from their mean over the channels: f32 rounding
/// (measured: 8e-8).
const COLOUR_TOLERANCE: f64 = 1e-5;

/// Judges pass 1's radiosity per sample point and side (index 2·point + side) in each
/// channel: the box's bottom and the floor under the box receive nothing, the lower corners
/// of the box's lit sides something, and every point's light has the light's colour (the
/// surfaces are grey: a channel that reads another's value, or leaks into it, changes the
/// ratio). Ok: what was measured.
fn contact_verdict(scene: &Scene, arrays: &SceneArrays, radiosity: &[[f32; 4]]) -> Result<String, String> {
    let mut failures = Vec::new();
    let (mut box_bottom, mut under_box, mut lower_lit_corners) = (0, 0, 0);
    let mut worst_colour = 0.0f64;
    for (k, p, role) in sample_points(scene, arrays) {
        // Both sides together: what the point received from anywhere.
        let b: [f32; 3] = std::array::from_fn(|c| radiosity[2 * k][c] + radiosity[2 * k + 1][c]);
        match role {
            Some(Role::BoxBottom) => {
                box_bottom += 1;
                if b != [0.0; 3] {
                    failures.push(format!("box bottom sample {p} received {b:?} through the floor"));
                }
            }
            Some(Role::UnderBox) => {
                under_box += 1;
                if b != [0.0; 3] {
                    failures.push(format!("floor sample {p} under the box received {b:?}"));
                }
            }
            Some(Role::LowerLitCorner) => {
                lower_lit_corners += 1;
                if !b.iter().all(|&v| v > 0.0) {
                    failures.push(format!("box side sample {p} next to the floor is in a false shadow: {b:?}"));
                }
            }
            None => {}
        }
        let per_watt: [f64; 3] = std::array::from_fn(|c| b[c] as f64 / LIGHT[c] as f64);
        let level = per_watt.iter().sum::<f64>() / 3.0;
        if level > 0.0 {
            let colour = per_watt.iter().map(|&v| (v / level - 1.0).abs()).fold(0.0, f64::max);
            worst_colour = worst_colour.max(colour);
            if !(colour <= COLOUR_TOLERANCE) {
                failures.push(format!("sample {p} received {b:?}, not the light's colour {LIGHT:?}"));
            }
        }
    }
    if box_bottom != 9 {
        failures
            .push(format!("{box_bottom} box bottom sample points, not 9 (4 corners, the centroid, 4 half-way to it)"));
    }
    if under_box < 1 {
        failures.push("no floor sample under the box: the test would check nothing".into());
    }
    if lower_lit_corners < 2 {
        failures.push(format!("{lower_lit_corners} lower corners of lit sides found"));
    }
    let measured = format!(
        "{box_bottom} box bottom and {under_box} floor samples under the box dark, {lower_lit_corners} lower lit corners lit, \
         colour within {worst_colour:.1e} of the light's"
    );
    if failures.is_empty() {
        Ok(measured)
    } else {
        Err(format!("{} ({measured})", failures.join("; ")))
    }
}

/// The scene's arrays and pass 1's radiosity per sample point and side; None when the GPU
/// tests are skipped.
fn solved() -> Option<(Scene, SceneArrays, Vec<[f32; 4]>)> {
    let scene = scene();
    let mut renderer = common::renderer()?;
    let mut session = Session::new(&mut *renderer, &scene).expect("prepare");
    session.solve(&scene.camera, &scene.settings, &FrameOptions::default()).expect("solve");
    common::assert_no_validation_messages();
    let radiosity = session.pass1().expect("pass 1 ran").sample_radiosity.clone();
    Some((scene, session.arrays().clone(), radiosity))
}

#[test]
fn a_box_standing_on_a_floor_leaks_neither_light_nor_shadow() {
    let Some((scene, arrays, radiosity)) = solved() else { return };
    match contact_verdict(&scene, &arrays, &radiosity) {
        Ok(measured) => eprintln!("box on a floor: {measured}"),
        Err(failure) => panic!("box on a floor: {failure}"),
    }
}

#[test]
fn contact_verdict_rejects_a_planted_defect() {
    // Pass 1's radiosity as solved, and with one defect each, in each channel: a point that
    // must stay dark receiving the least light there is (a leak of any size is one), a lit
    // corner dark, and one channel 0.1 % off at every point (7e-4 off the channels' mean,
    // 70 times the colour tolerance).
    let Some((scene, arrays, radiosity)) = solved() else { return };
    contact_verdict(&scene, &arrays, &radiosity).expect("the radiosity as solved");
    let points = sample_points(&scene, &arrays);
    let first = |role: Role| points.iter().find(|p| p.2 == Some(role)).expect("a sample point of each role").0;
    let plant = |k: usize, c: usize, value: f32| {
        let mut r = radiosity.clone();
        r[2 * k][c] = value;
        r[2 * k + 1][c] = 0.0;
        contact_verdict(&scene, &arrays, &r)
    };
    for c in 0..3 {
        for (role, value, found) in [
            (Role::BoxBottom, f32::MIN_POSITIVE, "through the floor"),
            (Role::UnderBox, f32::MIN_POSITIVE, "under the box received"),
            (Role::LowerLitCorner, 0.0, "false shadow"),
        ] {
            let verdict = plant(first(role), c, value);
            assert!(
                verdict.as_ref().is_err_and(|e| e.contains(found)),
                "{role:?} sample's {} set to {value:e} was not found: {verdict:?}",
                CHANNELS[c]
            );
        }
        for scale in [1.001f32, 0.999] {
            let r: Vec<[f32; 4]> = radiosity
                .iter()
                .map(|v| {
                    let mut v = *v;
                    v[c] *= scale;
                    v
                })
                .collect();
            let verdict = contact_verdict(&scene, &arrays, &r);
            assert!(
                verdict.as_ref().is_err_and(|e| e.contains("not the light's colour")),
                "{} × {scale} passed: {verdict:?}",
                CHANNELS[c]
            );
        }
    }
}
