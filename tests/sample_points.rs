//! Pass-1 sample points where vertex sampling leaks: a box standing on a floor. The box's
//! bottom lies in the floor's plane and floor vertices lie under the box; neither may
//! receive light through the contact, and the box's lower corners may not be shadowed by
//! the floor they stand on. (README: "Sample points".)

mod common;

use glam::Vec3;
use radioray::render::frame::FrameOptions;
use radioray::render::Session;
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
        materials: vec![m("floor", 0.5, 0.0), m("box", 0.5, 0.0), m("light", 0.5, 10.0)],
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

#[test]
fn a_box_standing_on_a_floor_leaks_neither_light_nor_shadow() {
    let scene = scene();
    let Some(mut renderer) = common::renderer() else { return };
    let mut session = Session::new(&mut *renderer, &scene).expect("prepare");
    session.solve(&scene.camera, &scene.settings, &FrameOptions::default()).expect("solve");
    common::assert_no_validation_messages();
    let arrays = session.arrays();
    let radiosity = &session.pass1().expect("pass 1 ran").sample_radiosity;
    // Green, both sides together: what the point received from anywhere.
    let lum = |i: usize| radiosity[2 * i][1] + radiosity[2 * i + 1][1];
    let mut box_bottom = 0;
    let mut under_box = 0;
    let mut lower_lit_corners = 0;
    for face in &arrays.faces {
        for k in face.first_sample..face.first_sample + face.sample_count {
            let s = &arrays.samples[k as usize];
            let p = Vec3::new(s.position[0], s.position[1], s.position[2]);
            let n = Vec3::new(s.normal[0], s.normal[1], s.normal[2]);
            let name = &scene.objects[face.object as usize].name;
            if name == "box" && n.y < -0.9 {
                // The bottom, pressed against the floor: its outside is the floor, its inside the box.
                box_bottom += 1;
                assert_eq!(lum(k as usize), 0.0, "box bottom sample {p} received light through the floor");
            }
            if name == "floor" && p.x.abs() < 0.3 && p.z.abs() < 0.3 {
                under_box += 1;
                assert_eq!(lum(k as usize), 0.0, "floor sample {p} under the box received light");
            }
            if name == "box" && n.y.abs() < 0.1 && p.y < 0.01 && n.dot(Vec3::new(-1.0, 0.0, -1.0)) > 0.0 {
                // A lower corner of a side facing the light: lit, not shadowed by the floor.
                lower_lit_corners += 1;
                assert!(lum(k as usize) > 0.0, "box side sample {p} next to the floor is in a false shadow");
            }
        }
    }
    assert_eq!(box_bottom, 9, "the box bottom's 9 sample points (4 corners, the centroid, 4 half-way to it)");
    assert!(under_box >= 1, "no floor sample under the box: the test would check nothing");
    assert!(lower_lit_corners >= 2, "{lower_lit_corners} lower corners of lit sides found");
}
