//! A linear render against its reference, by the bench's metrics (src/bench/metrics.rs):
//! `cargo run --release --example compare -- REFERENCE.exr TEST.exr` prints one line of
//! `relmse smape flip mean_r mean_g mean_b` (the means as test / reference − 1), what
//! ci/accuracy.sh tabulates. relmse is the usual mean of (x − y)² / (y² + ε), ε = 0.01.

use std::path::Path;

use radioray::bench::metrics::{flip_mean, relmse, smape};
use radioray::image_io::read_rgb;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 {
        eprintln!("usage: compare REFERENCE.exr TEST.exr");
        std::process::exit(1);
    }
    let load = |p: &str| {
        read_rgb(Path::new(p)).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        })
    };
    let ((w, h, reference), (tw, th, test)) = (load(&args[0]), load(&args[1]));
    if (w, h) != (tw, th) {
        eprintln!("{} is {w}x{h} but {} is {tw}x{th}", args[0], args[1]);
        std::process::exit(1);
    }
    let mean = |img: &[[f32; 3]], c: usize| img.iter().map(|p| p[c] as f64).sum::<f64>() / img.len().max(1) as f64;
    let ratio: Vec<String> = (0..3)
        .map(|c| {
            let r = mean(&reference, c);
            if r > 0.0 {
                format!("{:+.5}", mean(&test, c) / r - 1.0)
            } else {
                "nan".into()
            }
        })
        .collect();
    println!(
        "{:.6e} {:.5} {:.5} {}",
        relmse(&test, &reference),
        smape(&test, &reference),
        flip_mean(&test, &reference, w, h),
        ratio.join(" ")
    );
}
