//! Error metrics of a render against its reference, medians, and the Pareto front.
//! Everything here is CPU-only and tested in `tests/bench_metrics.rs`.

use crate::image_io::to_srgb8;

/// The ε of relMSE's denominator, (y² + ε): 0.01.
pub const RELMSE_EPSILON: f64 = 0.01;
/// The ε of SMAPE's denominator, (|x| + |y| + ε).
pub const SMAPE_EPSILON: f64 = 1e-3;

fn pairs<'a>(test: &'a [[f32; 3]], reference: &'a [[f32; 3]]) -> impl Iterator<Item = (f64, f64)> + 'a {
    assert_eq!(test.len(), reference.len(), "images of different sizes");
    test.iter().zip(reference).flat_map(|(x, y)| (0..3).map(move |c| (x[c] as f64, y[c] as f64)))
}

/// Relative mean squared error in its usual definition, the mean over pixels and channels of
/// (x − y)² / (y² + ε), ε = [`RELMSE_EPSILON`] = 0.01, x the test image, y the reference
/// (linear radiance). No factor ½ (an earlier version had one: its values were half these).
/// 0 for an empty image.
pub fn relmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    let n = test.len() * 3;
    if n == 0 {
        return 0.0;
    }
    let sum: f64 = pairs(test, reference).map(|(x, y)| (x - y) * (x - y) / (y * y + RELMSE_EPSILON)).sum();
    sum / n as f64
}

/// Symmetric mean absolute percentage error, mean over pixels and channels of
/// 2 |x − y| / (|x| + |y| + 0.001). 0 for an empty image.
pub fn smape(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    let n = test.len() * 3;
    if n == 0 {
        return 0.0;
    }
    let sum: f64 = pairs(test, reference).map(|(x, y)| 2.0 * (x - y).abs() / (x.abs() + y.abs() + SMAPE_EPSILON)).sum();
    sum / n as f64
}

/// Mean LDR FLIP (nv-flip, default pixels per degree) between the sRGB 8-bit encodings
/// (exposure 0, `image_io::to_srgb8`) of two linear images of `width × height`.
pub fn flip_mean(test: &[[f32; 3]], reference: &[[f32; 3]], width: u32, height: u32) -> f64 {
    assert_eq!(test.len(), reference.len(), "images of different sizes");
    assert_eq!(test.len(), width as usize * height as usize, "image size does not match the pixel count");
    let (t, r) = (to_srgb8(test, 0.0), to_srgb8(reference, 0.0));
    let map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(width, height, &r),
        nv_flip::FlipImageRgb8::with_data(width, height, &t),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    nv_flip::FlipPool::from_image(&map).mean() as f64
}

/// Whether a mask pixel (a particle-tracer reference's `.diffuse.exr`) is inside: 1 where
/// every camera ray of the pixel first meets a diffuse surface.
pub fn inside_mask(p: &[f32; 3]) -> bool {
    p.iter().sum::<f32>() / 3.0 > 0.999
}

/// `test` judged only inside `mask`: outside it the test takes the reference's value (no
/// error there), and the share of the pixels inside. A metric of the result divided by
/// the share is its mean over the mask's pixels (FLIP's map is spatial, so a pixel at the
/// mask's edge sees the reference's neighbours there).
pub fn masked(test: &[[f32; 3]], reference: &[[f32; 3]], mask: &[[f32; 3]]) -> (Vec<[f32; 3]>, f64) {
    assert!(test.len() == reference.len() && mask.len() == test.len(), "images of different sizes");
    let kept = mask.iter().filter(|p| inside_mask(p)).count();
    let out = test.iter().zip(reference).zip(mask).map(|((t, r), m)| if inside_mask(m) { *t } else { *r }).collect();
    (out, kept as f64 / mask.len().max(1) as f64)
}

/// The median (the mean of the two middle values for an even count); NaN for none.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The indices of the points not dominated in (time, error), both lower-is-better: a
/// point is dominated when another is no worse in both and better in one. Points with a
/// non-finite coordinate are never on the front. Sorted by time, then error, then index.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let dominates = |a: &(f64, f64), b: &(f64, f64)| a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1);
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| finite(&points[i]) && !points.iter().any(|q| finite(q) && dominates(q, &points[i])))
        .collect();
    front.sort_by(|&a, &b| {
        points[a].0.total_cmp(&points[b].0).then(points[a].1.total_cmp(&points[b].1)).then(a.cmp(&b))
    });
    front
}

/// Whether two images are the same bits (the renders are deterministic).
pub fn identical(a: &[[f32; 3]], b: &[[f32; 3]]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (0..3).all(|c| p[c].to_bits() == q[c].to_bits()))
}

/// How many pixels differ in any channel's bits.
pub fn differing_pixels(a: &[[f32; 3]], b: &[[f32; 3]]) -> usize {
    a.iter().zip(b).filter(|(p, q)| (0..3).any(|c| p[c].to_bits() != q[c].to_bits())).count()
        + a.len().abs_diff(b.len())
}
