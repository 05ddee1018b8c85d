//! A linear render against its reference, by the bench's metrics (src/bench/metrics.rs):
//! `cargo run --release --example compare -- REFERENCE.exr TEST.exr` prints one line of
//! `relmse smape flip mean_r mean_g mean_b` (the means as test / reference − 1), what
//! ci/accuracy.sh tabulates. relmse is the usual mean of (x − y)² / (y² + ε), ε = 0.01.
//!
//! `-- REFERENCE.exr TEST.exr --mask MASK.exr` judges only the pixels where the mask is 1
//! (a particle-tracer reference's `.diffuse.exr`: the pixels whose camera rays all first
//! meet a diffuse surface, the only ones that reference holds every path of). Outside the
//! mask the test takes the reference's value, and each metric is the mean over the mask's
//! pixels (FLIP's map is spatial: a masked pixel's neighbours see the reference there).

use std::path::Path;

use radioray::bench::metrics::{flip_mean, inside_mask, masked, relmse, smape};
use radioray::image_io::read_rgb;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mask = match args.iter().position(|a| a == "--mask") {
        Some(i) if i + 1 < args.len() => {
            let m = args.remove(i + 1);
            args.remove(i);
            Some(m)
        }
        _ => None,
    };
    if args.len() != 2 {
        eprintln!("usage: compare REFERENCE.exr TEST.exr [--mask MASK.exr]");
        std::process::exit(1);
    }
    let load = |p: &str| {
        read_rgb(Path::new(p)).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        })
    };
    let ((w, h, reference), (tw, th, mut test)) = (load(&args[0]), load(&args[1]));
    if (w, h) != (tw, th) {
        eprintln!("{} is {w}x{h} but {} is {tw}x{th}", args[0], args[1]);
        std::process::exit(1);
    }
    // The share of the pixels judged: 1 without a mask.
    let mut share = 1.0;
    let mut judged = vec![true; reference.len()];
    if let Some(path) = &mask {
        let (mw, mh, m) = load(path);
        if (mw, mh) != (w, h) {
            eprintln!("{path} is {mw}x{mh} but {} is {w}x{h}", args[0]);
            std::process::exit(1);
        }
        let (judged_test, kept) = masked(&test, &reference, &m);
        if kept == 0.0 {
            eprintln!("{path}: no pixel is inside the mask");
            std::process::exit(1);
        }
        test = judged_test;
        judged = m.iter().map(inside_mask).collect();
        share = kept;
    }
    let sum = |img: &[[f32; 3]], c: usize| {
        img.iter().zip(&judged).filter(|(_, j)| **j).map(|(p, _)| p[c] as f64).sum::<f64>()
    };
    let ratio: Vec<String> = (0..3)
        .map(|c| {
            let r = sum(&reference, c);
            if r > 0.0 {
                format!("{:+.5}", sum(&test, c) / r - 1.0)
            } else {
                "nan".into()
            }
        })
        .collect();
    println!(
        "{:.6e} {:.5} {:.5} {}",
        relmse(&test, &reference) / share,
        smape(&test, &reference) / share,
        flip_mean(&test, &reference, w, h) / share,
        ratio.join(" ")
    );
}
