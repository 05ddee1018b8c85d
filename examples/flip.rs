//! Mean and 99th-percentile LDR FLIP between two PNG renders of the same size:
//! `cargo run --example flip -- reference.png test.png [difference.png]`.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: flip REFERENCE.png TEST.png [DIFFERENCE.png]");
        std::process::exit(1);
    }
    let load = |p: &str| match image::open(p) {
        Ok(i) => i.to_rgb8(),
        Err(e) => {
            eprintln!("{p}: {e}");
            std::process::exit(1);
        }
    };
    let (a, b) = (load(&args[0]), load(&args[1]));
    if a.dimensions() != b.dimensions() {
        eprintln!("{} is {:?} but {} is {:?}", args[0], a.dimensions(), args[1], b.dimensions());
        std::process::exit(1);
    }
    let (w, h) = a.dimensions();
    let map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, a.as_raw()),
        nv_flip::FlipImageRgb8::with_data(w, h, b.as_raw()),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&map);
    println!("mean FLIP {:.5}  99th percentile {:.5}", pool.mean(), pool.get_percentile(0.99, true));
    if let Some(out) = args.get(2) {
        let diff = map.apply_color_lut(&nv_flip::magma_lut());
        if let Some(img) = image::RgbImage::from_raw(w, h, diff.to_vec()) {
            let _ = img.save(out);
        }
    }
}
