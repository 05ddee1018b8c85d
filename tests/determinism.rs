//! Same scene and settings, same bits: twice in one process, and in separate processes
//! with lavapipe on one thread and on its default thread count.

mod common;

use std::process::Command;

use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions, Method};
use radioray::scene::{self, FormFactorEstimator};

fn small_cornell() -> scene::Scene {
    let mut s = scene::cornell_box();
    s.camera.width = 48;
    s.camera.height = 48;
    s.settings.spp = 2;
    s.settings.shadow_rays = 4;
    s
}

#[test]
fn two_renders_are_bit_identical() {
    let Some(mut renderer) = common::renderer() else { return };
    let scene = small_cornell();
    let a = render(&mut renderer, &scene, &FrameOptions::default()).expect("render");
    let b = render(&mut renderer, &scene, &FrameOptions::default()).expect("render");
    common::assert_no_validation_messages();
    let bits = |p: &Vec<[f32; 3]>| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.pixels), bits(&b.pixels), "two renders of the same scene differ");
    assert_eq!(a.stats.rays, b.stats.rays);
    assert!(a.pixels.iter().flatten().any(|&c| c > 0.0), "the render is black: the test would prove nothing");
}

/// Renders the small Cornell box to EXR in a child process with extra environment.
fn render_in_process(out: &std::path::Path, env: &[(&str, &str)]) -> Vec<u32> {
    let status = Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["render", "-o"])
        .arg(out)
        .args(["--width", "48", "--height", "48", "--spp", "2", "--shadow-rays", "4", "--quiet"])
        .envs(env.iter().copied())
        .status()
        .expect("run radioray");
    assert!(status.success(), "radioray render failed with {env:?}");
    let img = image::open(out).expect("read EXR").to_rgb32f();
    img.as_raw().iter().map(|c| c.to_bits()).collect()
}

#[test]
fn one_thread_and_default_threads_give_the_same_bits() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("radioray-determinism-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let single = render_in_process(&dir.join("one.exr"), &[("LP_NUM_THREADS", "1")]);
    let default = render_in_process(&dir.join("default.exr"), &[]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(single.len(), 48 * 48 * 3);
    assert!(single == default, "LP_NUM_THREADS=1 and the default thread count rendered different bits");
}

/// The noise of seed `a`'s render against seed `b`'s, ranked: each pixel's luminance in
/// `a` less that in `b`. The difference of two independent renders has mean 0 and a
/// symmetric distribution at every pixel, so nothing of the image's structure is left to
/// correlate (a converged reference subtracted from both seeds would be common to them);
/// ranks keep one firefly from outweighing thousands of pixels.
fn noise(a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<f64> {
    let lum = |p: &[f32; 3]| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
    ranks(&a.iter().zip(b).map(|(a, b)| lum(a) - lum(b)).collect::<Vec<f64>>())
}

/// Each value's rank (ties share their mean rank).
fn ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut out = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        let rank = (start + end - 1) as f64 / 2.0;
        order[start..end].iter().for_each(|&i| out[i] = rank);
        start = end;
    }
    out
}

/// The largest |correlation| between a[i] and b[i + shift] over every index shift within
/// ±`max_shift` (pixel keys are hashes of the row-major index, so a stream shared between
/// seeds shows as a correlation at some shift of that index), and its shift.
fn worst_correlation(a: &[f64], b: &[f64], max_shift: i64) -> (i64, f64) {
    let mut worst = (0, 0.0f64);
    for shift in -max_shift..=max_shift {
        let pairs: Vec<(f64, f64)> = (0..a.len() as i64)
            .filter(|i| (0..b.len() as i64).contains(&(i + shift)))
            .map(|i| (a[i as usize], b[(i + shift) as usize]))
            .collect();
        let n = pairs.len() as f64;
        let (ma, mb) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
        let cov = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum::<f64>();
        let va = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum::<f64>();
        let vb = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum::<f64>();
        let r = cov / (va * vb).sqrt().max(1e-300);
        if r.abs() > worst.1.abs() {
            worst = (shift, r);
        }
    }
    worst
}

/// Shifts searched: two rows of the 128² image and a little more.
const MAX_SHIFT: i64 = 260;
/// Independent noise over 128² pixels has a rank correlation of standard deviation 1/128 at
/// each shift; 0.045 is 5.8 of those, which none of the 521 shifts reaches by chance (p <
/// 1e-5 for all of them together). The shared streams this guards against measured 0.20.
const MAX_CORRELATION: f64 = 0.045;

#[test]
fn seeds_one_and_two_draw_uncorrelated_noise_at_every_shift() {
    let Some(mut renderer) = common::renderer() else { return };
    let mut base = scene::cornell_box();
    (base.camera.width, base.camera.height) = (128, 128);
    base.settings.spp = 1;
    base.settings.shadow_rays = 1;
    let mut report = Vec::new();
    for method in [Method::Path, Method::Radioray] {
        // Pass 2 alone, with the area estimator: its noise is per pixel everywhere. Pass 1's
        // per-face term would add noise constant over whole faces, which leaves too few
        // independent pixels for the bound (pass 1's own streams hash the seed alike).
        let radiosity = RadiositySettings { indirect: IndirectMode::None, ..Default::default() };
        let options = FrameOptions { method, radiosity, ..Default::default() };
        base.settings.form_factor = FormFactorEstimator::Area;
        let render_seed = |renderer: &mut common::TestRenderer, seed: u32| {
            let mut s = base.clone();
            s.settings.seed = seed;
            render(renderer, &s, &options).expect("render").pixels
        };
        // Seeds 1 and 2, each less a render of a seed far from both (which shares no stream
        // with them even where consecutive seeds would).
        let seeds: Vec<Vec<[f32; 3]>> =
            [1, 2, 1_000_003, 2_000_029].iter().map(|&seed| render_seed(&mut renderer, seed)).collect();
        let images = [noise(&seeds[0], &seeds[2]), noise(&seeds[1], &seeds[3])];
        common::assert_no_validation_messages();
        let (shift, r) = worst_correlation(&images[0], &images[1], MAX_SHIFT);
        report.push(format!("{method:?}: largest |correlation| {r:+.4} at shift {shift}"));
        assert!(
            r.abs() < MAX_CORRELATION,
            "{method:?}: seeds 1 and 2 draw correlated noise ({r:+.4} at an index shift of {shift}; limit \
             {MAX_CORRELATION}): the seed must be hashed before it is combined with the pixel"
        );
        // Planted defect: seed 1's own noise, shifted by 5 pixels and half covered by
        // seed 2's, is what a shared stream looks like; the check must see it.
        let shared: Vec<f64> = (0..images[0].len())
            .map(|i| 0.5 * images[0][(i + images[0].len() - 5) % images[0].len()] + images[1][i])
            .collect();
        let (planted_shift, planted) = worst_correlation(&images[0], &shared, MAX_SHIFT);
        assert!(
            planted.abs() >= MAX_CORRELATION && planted_shift == 5,
            "{method:?}: a stream shared at a shift of 5 went unseen ({planted:+.4} at {planted_shift})"
        );
    }
    eprintln!("{}", report.join("\n"));
}

/// The kernels read the arrays that grow with the scene (nodes, primitives, texture
/// coordinates, texels, mesh-cluster nodes) bound as storage buffers where they fit
/// maxStorageBufferRange, through device addresses where they do not: the same bits
/// either way, in pass 1, the reduction and pass 2 (patch and adaptive terms, a mesh of
/// clusters) and in the path tracer.
#[test]
fn bound_and_addressed_scene_arrays_give_the_same_bits() {
    let Some(mut renderer) = common::renderer() else { return };
    if !renderer.ctx.info.buffer_device_address {
        assert!(!common::in_ci(), "CI's lavapipe has bufferDeviceAddress");
        eprintln!("{} has no bufferDeviceAddress: only the bound path exists here", renderer.ctx.info.name);
        return;
    }
    let mut ball = scene::load_scene(&common::repo_path("scenes/bumpy_ball.toml")).expect("bumpy_ball.toml");
    (ball.camera.width, ball.camera.height) = (32, 32);
    (ball.settings.spp, ball.settings.shadow_rays) = (1, 2);
    let adaptive = FrameOptions {
        radiosity: RadiositySettings { indirect: IndirectMode::Adaptive, ..Default::default() },
        ..Default::default()
    };
    let path = FrameOptions { method: Method::Path, ..Default::default() };
    let cases = [
        ("Cornell box, patch", small_cornell(), FrameOptions::default()),
        ("Cornell box, adaptive", small_cornell(), adaptive),
        ("Cornell box, path tracer", small_cornell(), path),
        ("bumpy ball (mesh clusters)", ball, FrameOptions::default()),
    ];
    let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    for (what, scene, options) in &cases {
        let mut images = Vec::new();
        for addressed in [false, true] {
            renderer.ctx.force_scene_addresses(Some(addressed));
            let result = render(&mut renderer, scene, options);
            renderer.ctx.force_scene_addresses(None);
            images.push(result.unwrap_or_else(|e| panic!("{what}, addressed {addressed}: {e}")).pixels);
        }
        assert!(images[0].iter().flatten().any(|&c| c > 0.0), "{what}: black, the test would prove nothing");
        let differ = bits(&images[0]).iter().zip(bits(&images[1])).filter(|(a, b)| *a != b).count();
        assert_eq!(differ, 0, "{what}: bound and addressed arrays give different images ({differ} channels differ)");
    }
    common::assert_no_validation_messages();
}

/// A scene chooses device addresses exactly when one of its growing arrays would pass
/// maxStorageBufferRange (a 4·10⁶-triangle mesh does on lavapipe: README, "Scenes past
/// 128 MiB"), and `force_scene_addresses` overrides that either way.
#[test]
fn device_addresses_are_chosen_where_an_array_passes_the_binding_limit() {
    let Some(renderer) = common::renderer() else { return };
    let ctx = &renderer.ctx;
    let limit = ctx.info.max_storage_buffer_range as u64;
    ctx.force_scene_addresses(None);
    ctx.choose_scene_addresses(limit).expect("choose");
    assert!(!ctx.scene_addresses() || ctx.accel() == radioray::gpu::AccelKind::RayQuery);
    ctx.choose_scene_addresses(limit + 1).expect("choose");
    assert_eq!(ctx.scene_addresses(), ctx.info.buffer_device_address);
    ctx.force_scene_addresses(Some(false));
    ctx.choose_scene_addresses(limit + 1).expect("choose");
    let bound = ctx.scene_addresses();
    ctx.force_scene_addresses(None);
    ctx.choose_scene_addresses(0).expect("choose");
    assert!(!bound || ctx.accel() == radioray::gpu::AccelKind::RayQuery, "forced bound, chose addresses");
}
