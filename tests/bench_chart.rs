//! The bench's grouped charts on the CPU: which curves, colours, dashes and markers a
//! hand-made row set gives, that points off the log axes are dropped and counted, and that
//! a chart file is written (no GPU, no timings judged).

use radioray::bench::chart::{self, Curve, Dash, Legend, Mark};
use radioray::bench::peer::MitsubaPoint;
use radioray::bench::{chart_groups, Config, Metric, Row, MITSUBA_FAMILY, PATH_FAMILY};
use radioray::radiosity::IndirectMode;
use radioray::render::frame::Method;
use radioray::scene::FormFactorEstimator;

fn row(config: Config, time: f64, relmse: f64) -> Row {
    Row {
        scene: "cornell".into(),
        config,
        sources_used: 1,
        width: 64,
        height: 64,
        bvh_upload_ms: 0.5,
        pass1_ms: None,
        reduction_ms: None,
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

fn radioray(f: FormFactorEstimator, i: IndirectMode, spp: u32, shadow_rays: u32) -> Config {
    Config { method: Method::Radioray, form_factor: Some(f), indirect: Some(i), shadow_rays: Some(shadow_rays), spp }
}

fn path(spp: u32) -> Config {
    Config { method: Method::Path, form_factor: None, indirect: None, shadow_rays: None, spp }
}

fn mitsuba(spp: u32, wall_ms: f64, relmse: f64) -> MitsubaPoint {
    MitsubaPoint {
        scene: "cornell".into(),
        spp,
        seed: 1,
        width: 64,
        height: 64,
        wall_ms,
        relmse,
        smape: 0.2,
        flip_mean: 0.1,
        mitsuba: "mitsuba-3.9.1-llvm_ad_rgb".into(),
        reference: "mitsuba-3.9.1-llvm_ad_rgb-16384spp".into(),
    }
}

/// Two estimators × two indirect modes × two spp of RadioRay, the path tracer, Mitsuba;
/// one RadioRay point with a zero error and one path point with an infinite time.
fn rows() -> Vec<Row> {
    use FormFactorEstimator::{Area, Disc};
    use IndirectMode::{Face, Gather};
    vec![
        // Out of order along the shadow rays, to check the curve is sorted by them.
        row(radioray(Area, Face, 1, 16), 8.0, 0.05),
        row(radioray(Area, Face, 1, 4), 2.0, 0.1),
        row(radioray(Area, Face, 4, 4), 6.0, 0.08),
        row(radioray(Disc, Face, 1, 4), 2.5, 0.11),
        row(radioray(Area, Gather, 1, 4), 3.0, 0.0), // relMSE 0: not drawable on log axes
        row(radioray(Area, Gather, 1, 16), 9.0, 0.04),
        row(path(1), 10.0, 0.3),
        row(path(64), f64::INFINITY, 0.01), // not drawable
        row(path(16), 100.0, 0.02),
    ]
}

#[test]
fn groups_colour_by_method_and_mode_dash_by_estimator_marker_by_spp() {
    let curve = [mitsuba(4, 50.0, 0.05), mitsuba(1, 20.0, 0.2)];
    let g = chart_groups(&rows(), &curve, Metric::RelMse);
    // Colours: RadioRay's modes in their command-line order (face before gather), then ours, then Mitsuba.
    assert_eq!(g.legend.colours, vec!["RadioRay face", "RadioRay gather", PATH_FAMILY, MITSUBA_FAMILY]);
    assert_eq!(g.legend.dashes, vec![(Dash::Solid, "area".to_string()), (Dash::Dashed, "disc".to_string())]);
    assert_eq!(g.legend.markers, vec!["1 spp", "4 spp", "16 spp", "64 spp"]);
    let m = |x: f64, y: f64, marker: usize| Mark { x, y, marker };
    let expected = vec![
        // area face spp1 along the shadow rays: 4 then 16.
        Curve { colour: 0, dash: Dash::Solid, points: vec![m(2.0, 0.1, 0), m(8.0, 0.05, 0)] },
        Curve { colour: 0, dash: Dash::Solid, points: vec![m(6.0, 0.08, 1)] },
        Curve { colour: 0, dash: Dash::Dashed, points: vec![m(2.5, 0.11, 0)] },
        Curve { colour: 1, dash: Dash::Solid, points: vec![m(9.0, 0.04, 0)] },
        // Our path tracer along spp, the 64-spp point dropped.
        Curve { colour: 2, dash: Dash::Solid, points: vec![m(10.0, 0.3, 0), m(100.0, 0.02, 2)] },
        // Mitsuba along spp (given out of order).
        Curve { colour: 3, dash: Dash::Solid, points: vec![m(20.0, 0.2, 0), m(50.0, 0.05, 1)] },
    ];
    assert_eq!(g.curves, expected);
    assert_eq!(g.dropped, 2);
    assert!(g.legend.notes.iter().any(|n| n.starts_with("2 points not drawn")), "{:?}", g.legend.notes);
}

#[test]
fn one_estimator_needs_no_dash_legend_and_no_mitsuba_no_colour() {
    let rows: Vec<Row> =
        rows().into_iter().filter(|r| r.config.form_factor != Some(FormFactorEstimator::Disc)).collect();
    let g = chart_groups(&rows, &[], Metric::Flip);
    assert!(g.legend.dashes.is_empty());
    assert!(!g.legend.colours.iter().any(|c| c == MITSUBA_FAMILY));
    // FLIP is 0.05 everywhere: only the infinite time is dropped.
    assert_eq!(g.dropped, 1);
}

#[test]
fn drawable_points_are_finite_and_positive() {
    assert!(chart::drawable((1.0, 1e-12)));
    for p in [(0.0, 1.0), (1.0, 0.0), (-1.0, 1.0), (1.0, f64::NAN), (f64::INFINITY, 1.0)] {
        assert!(!chart::drawable(p), "{p:?}");
    }
}

#[test]
fn wraps_notes_at_spaces() {
    assert_eq!(chart::wrap("aa bb cc", 5), vec!["aa bb", "cc"]);
    assert_eq!(chart::wrap("averylongword b", 4), vec!["averylongword", "b"]);
    assert!(chart::wrap("", 10).is_empty());
}

/// A PNG of the chart's size, not blank, with the drawn curve's colour in it.
#[test]
fn a_grouped_chart_is_written() {
    let dir = std::env::temp_dir().join(format!("radioray-bench-chart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tiny.png");
    let g = chart_groups(&rows(), &[mitsuba(1, 20.0, 0.2)], Metric::RelMse);
    let front = [(2.0, 0.1), (8.0, 0.05), (0.0, 0.01)]; // the last is off the log axes: left out
    chart::grouped_chart(&path, "tiny", "ms", "relMSE", &g.curves, &g.legend, Some(&front)).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1100, 720));
    let c = chart::colour(0);
    assert!(img.pixels().any(|p| p.0 == [c.0, c.1, c.2]), "no pixel of the first family's colour");
    // An empty chart (every point dropped) is still drawn, with default axes.
    let empty = [Curve { colour: 0, dash: Dash::Dotted, points: vec![Mark { x: 0.0, y: -1.0, marker: 5 }] }];
    chart::grouped_chart(&dir.join("empty.png"), "empty", "ms", "relMSE", &empty, &Legend::default(), None).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn log_ticks_label_the_whole_axis() {
    // Below the first power of ten too (0.02 .. 0.1), 1-2-5 over two decades.
    let t = chart::log_ticks(&(0.02..0.5));
    let expected = [0.02, 0.05, 0.1, 0.2, 0.5];
    assert_eq!(t.len(), expected.len(), "{t:?}");
    assert!(t.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12 * b), "{t:?}");
    // A wide range: 1 and 3 per decade.
    let t = chart::log_ticks(&(1e-4..10.0));
    assert_eq!(t.len(), 11, "{t:?}"); // 1e-4, 3e-4, ..., 3, 10
    assert!((t[1] - 3e-4).abs() < 1e-12);
    assert!(chart::log_ticks(&(0.0..1.0)).is_empty());
}
