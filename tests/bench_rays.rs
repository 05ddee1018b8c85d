//! The rays bench's inputs on the CPU: the ray file's byte layout, the rays' distribution,
//! the generated mesh scene, and the reading of the Mitsuba script's JSON.

use glam::Vec3;
use radioray::bench::rays::{bumpy_torus_toml, parse_mitsuba_json, random_rays, rays_bin, RAYS_COLUMNS};
use radioray::bvh::Aabb;

#[test]
fn ray_file_is_six_little_endian_floats_per_ray() {
    let rays = vec![(Vec3::new(1.0, -2.0, 3.5), Vec3::new(0.0, 0.6, -0.8)), (Vec3::splat(1e-3), Vec3::X)];
    let bytes = rays_bin(&rays);
    assert_eq!(bytes.len(), 2 * 24);
    let floats: Vec<f32> = bytes.chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    assert_eq!(floats, vec![1.0, -2.0, 3.5, 0.0, 0.6, -0.8, 1e-3, 1e-3, 1e-3, 1.0, 0.0, 0.0]);
}

#[test]
fn rays_are_deterministic_inside_the_box_and_uniform_on_the_sphere() {
    let b = Aabb::new(Vec3::new(-1.0, 0.0, 10.0), Vec3::new(3.0, 0.5, 12.0));
    let rays = random_rays(&b, 200_000, 42);
    assert_eq!(rays[..100], random_rays(&b, 100, 42)[..], "same seed, same rays");
    assert_ne!(rays[..100], random_rays(&b, 100, 43)[..], "another seed, other rays");
    let n = rays.len() as f64;
    let (mut mean_o, mut mean_d, mut mean_d2) = (glam::DVec3::ZERO, glam::DVec3::ZERO, glam::DVec3::ZERO);
    for (o, d) in &rays {
        assert!(o.cmpge(b.min).all() && o.cmple(b.max).all(), "origin {o} outside the box");
        assert!((d.length() - 1.0).abs() < 1e-5, "direction {d} not unit");
        mean_o += o.as_dvec3() / n;
        mean_d += d.as_dvec3() / n;
        mean_d2 += (*d * *d).as_dvec3() / n;
    }
    // Uniform in the box: the mean origin is its centre (σ/√n ≈ 0.003 of the extent).
    let centre = b.centroid().as_dvec3();
    let extent = b.extent().as_dvec3();
    assert!(((mean_o - centre) / extent).abs().max_element() < 0.01, "mean origin {mean_o}, centre {centre}");
    // Uniform on the sphere: mean 0 and E[d_i²] = 1/3 on every axis.
    assert!(mean_d.abs().max_element() < 0.01, "mean direction {mean_d}");
    assert!((mean_d2 - glam::DVec3::splat(1.0 / 3.0)).abs().max_element() < 0.01, "E[d²] {mean_d2}");
}

#[test]
fn generated_mesh_scene_is_valid() {
    let text = bumpy_torus_toml();
    let scene = radioray::scene::native::parse_scene(&text, "bumpy_torus.toml").expect("the generated scene parses");
    radioray::scene::validate(&scene).expect("and validates");
    let triangles: usize = scene
        .objects
        .iter()
        .map(|o| match &o.shape {
            radioray::scene::Shape::Mesh { triangles, .. } => triangles.len(),
            _ => 0,
        })
        .sum();
    assert_eq!(triangles, 204_800);
}

#[test]
fn mitsuba_json_is_read_by_meaning() {
    // Flat keys in milliseconds and in seconds.
    assert_eq!(parse_mitsuba_json(r#"{"closest_ms": 12.5, "any_ms": 7}"#).unwrap(), (Some(12.5), Some(7.0)));
    assert_eq!(
        parse_mitsuba_json(r#"{"ray_intersect_median_s": 0.25, "ray_test_median_s": 0.125}"#).unwrap(),
        (Some(250.0), Some(125.0))
    );
    // Nested objects with a median.
    let nested =
        r#"{"variant": "llvm_ad_rgb", "closest": {"median_ms": 3.0, "runs": [3, 4]}, "any": {"median_s": 0.002}}"#;
    assert_eq!(parse_mitsuba_json(nested).unwrap(), (Some(3.0), Some(2.0)));
    // cast_rays.py's own output: counts are no times, and the traversal-only closest time wins.
    let script = r#"{"rays": 4194304, "closest_ms": 1352.7, "closest_runs_ms": [1793.6, 1352.7], "closest_preliminary_ms": 916.4,
        "any_ms": 632.4, "closest_hits": 3605532, "any_hits": 3605532, "closest_mrays_per_s": 3.1}"#;
    assert_eq!(parse_mitsuba_json(script).unwrap(), (Some(916.4), Some(632.4)));
    // Missing kinds are None; bad text is an error.
    assert_eq!(parse_mitsuba_json(r#"{"closest_ms": 1}"#).unwrap(), (Some(1.0), None));
    assert!(parse_mitsuba_json("[1, 2]").is_err());
    assert!(parse_mitsuba_json("closest 1").is_err());
}

#[test]
fn csv_columns_are_the_protocols() {
    assert_eq!(RAYS_COLUMNS.join(","), "scene,accel,kind,rays,median_ms,mrays_per_s");
}
