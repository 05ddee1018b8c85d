//! Base-colour textures: a textured mesh shows its texture in pass 2, the indirect term
//! follows the texel's reflectance, and pass 1 uses the texture's mean.

mod common;

use glam::Vec3;
use radioray::render::frame::{render, FrameOptions};
use radioray::scene::*;

/// A camera-facing square textured with a 2 × 1 texture: red on the left half of the
/// texture, blue on the right, under a point light at the camera.
fn scene() -> Scene {
    let vertices = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    // The camera looks along +z with up +y, so image right is world −x: texture u = 0 at x = +1.
    let uvs = vec![[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];
    Scene {
        origin: "texture test".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 0.0, -3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            width: 32,
            height: 32,
        },
        materials: vec![Material {
            name: "checker".into(),
            diffuse: Vec3::splat(0.8),
            ior: 1.5,
            texture: Some(0),
            ..Default::default()
        }],
        objects: vec![Object {
            name: "card".into(),
            material: 0,
            shape: Shape::Mesh { vertices, triangles: vec![[0, 2, 1], [0, 3, 2]], uvs },
            source: None,
        }],
        point_lights: vec![PointLight {
            name: "flash".into(),
            position: Vec3::new(0.0, 0.0, -3.0),
            intensity: Vec3::splat(20.0),
        }],
        textures: vec![Texture {
            name: "red-blue".into(),
            width: 2,
            height: 1,
            texels: vec![[255, 0, 0, 255], [0, 0, 255, 255]],
        }],
        views: vec![],
        settings: RenderSettings { spp: 1, ..Default::default() },
    }
}

#[test]
fn a_textured_mesh_shows_its_texture() {
    let scene = scene();
    validate(&scene).expect("valid");
    let Some(mut renderer) = common::renderer() else { return };
    let out = render(&mut renderer, &scene, &FrameOptions::default()).expect("render");
    common::assert_no_validation_messages();
    let px = |x: u32, y: u32| out.pixels[(y * out.width + x) as usize];
    // Texel centres u = 0.25 (red) and 0.75 (blue) are at world x = ±0.5, pixels 8 and 23
    // (between them the bilinear filter blends the two).
    let left = px(8, 16);
    let right = px(23, 16);
    assert!(left[0] > 10.0 * left[2].max(1e-6), "left of the card should be red: {left:?}");
    assert!(right[2] > 10.0 * right[0].max(1e-6), "right of the card should be blue: {right:?}");
    assert!(left[1] < 0.05 * left[0] && right[1] < 0.05 * right[2], "no green in either texel: {left:?} {right:?}");
}

/// The texels and texture coordinates read through device addresses (as a scene past
/// maxStorageBufferRange reads them) give the bound render's bits (tests/determinism.rs
/// checks the other arrays).
#[test]
fn addressed_texels_and_coordinates_give_the_bound_bits() {
    let scene = scene();
    let Some(mut renderer) = common::renderer() else { return };
    if !renderer.ctx.info.buffer_device_address {
        assert!(!common::in_ci(), "CI's lavapipe has bufferDeviceAddress");
        eprintln!("{} has no bufferDeviceAddress: only the bound path exists here", renderer.ctx.info.name);
        return;
    }
    let mut images = Vec::new();
    for addressed in [false, true] {
        renderer.ctx.force_scene_addresses(Some(addressed));
        let out = render(&mut renderer, &scene, &FrameOptions::default());
        renderer.ctx.force_scene_addresses(None);
        images.push(out.expect("render").pixels);
    }
    common::assert_no_validation_messages();
    let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    assert!(images[0].iter().any(|p| p[0] > 10.0 * p[2].max(1e-6)), "no red texel in sight");
    let differ = bits(&images[0]).iter().zip(bits(&images[1])).filter(|(a, b)| *a != b).count();
    assert_eq!(differ, 0, "the addressed texture differs from the bound one in {differ} channels");
}

#[test]
fn texels_are_decoded_from_srgb() {
    // A one-texel texture of mid-range codes on a white card renders as the untextured card
    // whose reflectance is the codes' sRGB decode (the IEC 61966-2-1 curve, computed here);
    // the red/blue test above uses codes 0 and 255, which decode to themselves either way.
    let codes = [128u8, 64, 200];
    let decode = |c: u8| {
        let v = c as f64 / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let mut textured = scene();
    textured.materials[0].diffuse = Vec3::ONE;
    textured.textures[0] =
        Texture { name: "grey".into(), width: 1, height: 1, texels: vec![[codes[0], codes[1], codes[2], 255]] };
    let mut plain = textured.clone();
    plain.materials[0].texture = None;
    plain.textures.clear();
    plain.materials[0].diffuse = Vec3::new(decode(codes[0]) as f32, decode(codes[1]) as f32, decode(codes[2]) as f32);
    validate(&textured).expect("valid");
    validate(&plain).expect("valid");
    let Some(mut renderer) = common::renderer() else { return };
    let a = render(&mut renderer, &textured, &FrameOptions::default()).expect("render");
    let b = render(&mut renderer, &plain, &FrameOptions::default()).expect("render");
    common::assert_no_validation_messages();
    // The card's centre pixel; both renders take the same paths through the same geometry.
    let centre = (16 * a.width + 16) as usize;
    let (t, p) = (a.pixels[centre], b.pixels[centre]);
    eprintln!("texel {codes:?}: textured {t:?}, untextured with the decoded reflectance {p:?}");
    for c in 0..3 {
        assert!(p[c] > 0.0, "the card is lit");
        // f32 decode in the shader against f64 here.
        assert!((t[c] / p[c] - 1.0).abs() < 1e-4, "channel {c}: textured {} against decoded {}", t[c], p[c]);
    }
}
