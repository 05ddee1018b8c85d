//! `radioray bench`'s metrics, Pareto front and CSV layout, on the CPU only (no GPU, no
//! timings: the bench measures, the tests never judge a time).

use clap::ValueEnum;
use radioray::bench::metrics::{differing_pixels, flip_mean, identical, median, pareto_front, relmse, smape};
use radioray::bench::{csv_header, pareto_table, Config, Preset, PresetName, Row, CSV_COLUMNS};
use radioray::radiosity::IndirectMode;
use radioray::render::frame::Method;
use radioray::scene::FormFactorEstimator;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

/// A 4×4 image with varied values, so nothing cancels by accident.
fn image() -> Vec<[f32; 3]> {
    (0..16).map(|i| [i as f32 * 0.1, 1.0 - i as f32 * 0.05, (i % 3) as f32]).collect()
}

#[test]
fn identical_images_have_zero_error() {
    let a = image();
    assert_eq!(relmse(&a, &a), 0.0);
    assert_eq!(smape(&a, &a), 0.0);
    assert_eq!(flip_mean(&a, &a, 4, 4), 0.0);
    assert!(identical(&a, &a));
    assert_eq!(differing_pixels(&a, &a), 0);
}

#[test]
fn relmse_of_small_cases() {
    // relMSE = mean over pixels and channels of (x − y)² / (y² + 0.01), no factor ½.
    // One pixel, red off by 1 from black: mean(1² / (0 + 0.01), 0, 0) = 100 / 3.
    assert!(close(relmse(&[[1.0, 0.0, 0.0]], &[[0.0, 0.0, 0.0]]), 100.0 / 3.0));
    // Every channel 2 against 1: mean(1² / (1 + 0.01), three times) = 1 / 1.01.
    assert!(close(relmse(&[[2.0, 2.0, 2.0]], &[[1.0, 1.0, 1.0]]), 1.0 / 1.01));
    // Two pixels, the mean over 6 values: (0.5² / (0.25 + 0.01) + 1² / (4 + 0.01)) / 6.
    let v = relmse(&[[1.0, 0.0, 0.0], [0.0, 0.0, 3.0]], &[[0.5, 0.0, 0.0], [0.0, 0.0, 2.0]]);
    assert!(close(v, (0.25 / 0.26 + 1.0 / 4.01) / 6.0), "{v}");
    // The reference is the denominator: swapping the images changes the value,
    // mean((−1)² / (1 + 0.01), 0, 0) = 1 / 1.01 / 3 instead of 100 / 3.
    assert!(close(relmse(&[[0.0, 0.0, 0.0]], &[[1.0, 0.0, 0.0]]), 1.0 / 1.01 / 3.0));
}

#[test]
fn smape_of_small_cases() {
    // 2 · |1 − 0| / (1 + 0 + 0.001) in one channel of three, and 0 / 0.001 = 0 in the others.
    assert!(close(smape(&[[1.0, 0.0, 0.0]], &[[0.0, 0.0, 0.0]]), 2.0 / 1.001 / 3.0));
    assert!(close(smape(&[[2.0, 2.0, 2.0]], &[[1.0, 1.0, 1.0]]), 2.0 / 3.001));
    // Symmetric in its arguments.
    let (a, b) = ([[0.3, 0.7, 0.0]], [[0.1, 0.9, 0.2]]);
    assert!(close(smape(&a, &b), smape(&b, &a)));
    // 2·0.2 / (0.3 + 0.1 + 0.001), 2·0.2 / (0.7 + 0.9 + 0.001), 2·0.2 / (0 + 0.2 + 0.001).
    let expected = (0.4 / 0.401 + 0.4 / 1.601 + 0.4 / 0.201) / 3.0;
    assert!((smape(&a, &b) - expected).abs() < 1e-7, "{} vs {expected}", smape(&a, &b));
}

#[test]
fn flip_sees_a_difference() {
    let a = image();
    let mut b = a.clone();
    b[5] = [1.0, 1.0, 1.0];
    assert!(flip_mean(&b, &a, 4, 4) > 0.0);
    assert!(!identical(&a, &b));
    assert_eq!(differing_pixels(&a, &b), 1);
}

#[test]
fn medians() {
    assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    assert_eq!(median(&[7.0]), 7.0);
    assert!(median(&[]).is_nan());
}

#[test]
fn pareto_front_of_a_hand_made_set() {
    let points = [
        (1.0, 10.0),     // 0: on the front
        (2.0, 5.0),      // 1: on the front
        (3.0, 6.0),      // 2: dominated by 1
        (4.0, 1.0),      // 3: on the front
        (2.0, 5.0),      // 4: the same as 1: neither dominates the other
        (5.0, 0.5),      // 5: on the front
        (0.5, 20.0),     // 6: fastest, on the front
        (3.0, 5.0),      // 7: as good as 1 but slower: dominated
        (f64::NAN, 0.1), // 8: not finite, never on the front
        (2.0, 9.0),      // 9: dominated by 1 (same time, worse error)
    ];
    assert_eq!(pareto_front(&points), vec![6, 0, 1, 4, 3, 5]);
    assert!(pareto_front(&[]).is_empty());
    assert_eq!(pareto_front(&[(1.0, 1.0)]), vec![0]);
}

fn row(config: Config, time: f64, relmse: f64) -> Row {
    Row {
        scene: "cornell".into(),
        config,
        sources_used: 1,
        width: 64,
        height: 64,
        bvh_upload_ms: 0.5,
        pass1_ms: (config.method == Method::Radioray).then_some(1.0),
        reduction_ms: (config.method == Method::Radioray).then_some(0.25),
        pass2_ms: Some(time),
        wall_ms: 40.0,
        pipeline_ms: 120.0,
        rays: 1000,
        mrays_per_s: 2.5,
        relmse,
        smape: 0.1,
        flip_mean: 0.05,
        reference: "mitsuba-3.9.1-llvm_ad_rgb-16384spp".into(),
    }
}

fn radioray(shadow_rays: u32) -> Config {
    Config {
        method: Method::Radioray,
        form_factor: Some(FormFactorEstimator::Area),
        indirect: Some(IndirectMode::Face),
        shadow_rays: Some(shadow_rays),
        spp: 1,
    }
}

fn path(spp: u32) -> Config {
    Config { method: Method::Path, form_factor: None, indirect: None, shadow_rays: None, spp }
}

#[test]
fn csv_header_has_every_column() {
    let header = csv_header();
    let columns: Vec<&str> = header.split(',').collect();
    for c in [
        "scene",
        "method",
        "form_factor",
        "shadow_rays",
        "sources_used",
        "indirect",
        "spp",
        "width",
        "height",
        "bvh_upload_ms",
        "pass1_ms",
        "reduction_ms",
        "pass2_ms",
        "wall_ms",
        "pipeline_ms",
        "rays",
        "mrays_per_s",
        "relmse",
        "smape",
        "flip_mean",
        "reference",
    ] {
        assert!(columns.contains(&c), "bench.csv has no column {c}: {header}");
    }
    assert_eq!(columns.len(), CSV_COLUMNS.len());
}

#[test]
fn csv_rows_match_the_header() {
    let r = row(radioray(16), 10.0, 0.01).csv_line();
    let fields: Vec<&str> = r.split(',').collect();
    assert_eq!(fields.len(), CSV_COLUMNS.len(), "{r}");
    assert_eq!(&fields[..7], &["cornell", "radioray", "area", "16", "1", "face", "1"]);
    let p = row(path(64), 10.0, 0.01).csv_line();
    let fields: Vec<&str> = p.split(',').collect();
    assert_eq!(fields.len(), CSV_COLUMNS.len(), "{p}");
    assert_eq!(&fields[..7], &["cornell", "path", "-", "-", "1", "-", "64"]);
    assert_eq!(fields.last(), Some(&"mitsuba-3.9.1-llvm_ad_rgb-16384spp"), "the reference it was judged against");
    let pass1 = CSV_COLUMNS.iter().position(|&c| c == "pass1_ms").unwrap();
    assert_eq!(fields[pass1], "", "the path tracer has no pass 1");
}

#[test]
fn chart_time_is_the_gpu_passes() {
    assert_eq!(row(radioray(4), 10.0, 0.1).time_ms(), 11.25);
    assert_eq!(row(path(4), 10.0, 0.1).time_ms(), 10.0);
    let mut no_timestamps = row(path(4), 10.0, 0.1);
    no_timestamps.pass2_ms = None;
    assert_eq!(no_timestamps.time_ms(), 40.0);
}

#[test]
fn pareto_table_lists_the_front() {
    // Times: RadioRay rows add pass 1 (1 ms) and the reduction (0.25 ms): 2.25 and 5.25 ms.
    let rows =
        [row(radioray(4), 1.0, 0.5), row(radioray(16), 4.0, 0.1), row(path(1), 3.0, 0.9), row(path(64), 50.0, 0.01)];
    let table = pareto_table(&rows, radioray::bench::Metric::RelMse);
    assert!(table.contains("radioray area face spp1 4sr"));
    assert!(table.contains("radioray area face spp1 16sr"));
    assert!(table.contains("path 64spp"));
    assert!(!table.contains("path 1spp"), "path at 1 spp is dominated:\n{table}");
}

#[test]
fn every_estimator_and_indirect_mode_is_benched() {
    let preset = Preset::new(PresetName::Quick);
    let configs = preset.configurations();
    for f in FormFactorEstimator::value_variants() {
        for i in IndirectMode::value_variants() {
            assert!(configs.iter().any(|c| c.form_factor == Some(*f) && c.indirect == Some(*i)), "{f:?} {i:?}");
        }
    }
    let radioray = FormFactorEstimator::value_variants().len()
        * IndirectMode::value_variants().len()
        * preset.radioray_spp.len()
        * preset.shadow_rays.len();
    assert_eq!(configs.len(), radioray + preset.path_spp.len());
}

#[test]
fn full_preset_benches_the_shipped_scenes_once() {
    use radioray::bench::SceneSpec;
    let preset = Preset::new(PresetName::Full);
    assert_eq!(preset.scenes[0], SceneSpec::Cornell);
    let files: Vec<String> = preset.scenes[1..]
        .iter()
        .map(|s| match s {
            SceneSpec::File(p) => p.file_name().unwrap().to_string_lossy().into_owned(),
            SceneSpec::Cornell => panic!("the built-in box twice"),
        })
        .collect();
    assert!(files.contains(&"soft_shadow.toml".to_string()), "{files:?}");
    assert!(files.contains(&"bumpy_ball.toml".to_string()), "a tessellated mesh is benched too: {files:?}");
    assert!(!files.contains(&"cornell.toml".to_string()), "scenes/cornell.toml is the built-in box: {files:?}");
}
