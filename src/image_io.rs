//! Writing renders: linear float radiance to OpenEXR (no tone mapping; the exr crate, so
//! the same pixels give the same bytes), or sRGB-encoded 8-bit PNG after an exposure of
//! 2^stops (the `image` crate).

use std::path::Path;

use crate::error::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    Png,
    Exr,
}

/// The format chosen by the extension; checks up front (before a long render) that the
/// path can be written: a known extension, an existing parent folder, not a folder itself.
pub fn output_format(path: &Path) -> Result<OutputFormat> {
    let shown = path.display();
    let format = match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()) {
        Some(e) if e == "png" => OutputFormat::Png,
        Some(e) if e == "exr" => OutputFormat::Exr,
        Some(e) => return Err(Error::Input(format!("{shown}: unknown output extension '.{e}'; use .png or .exr"))),
        None => return Err(Error::Input(format!("{shown}: the output file needs an extension, .png or .exr"))),
    };
    if path.is_dir() {
        return Err(Error::Input(format!("{shown}: is a directory; give a file name ending in .png or .exr")));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(Error::Input(format!(
            "{shown}: cannot write here: the folder {} does not exist",
            parent.display()
        )));
    }
    check_writable(path, parent)?;
    Ok(format)
}

/// Whether the image can be written, found before the render rather than after it: an
/// existing file is opened for writing without truncating it; otherwise a new empty file
/// of a name no one uses is created in the folder and removed again.
fn check_writable(path: &Path, parent: &Path) -> Result<()> {
    let fail = |e: std::io::Error| Error::Input(format!("{}: cannot write the image here: {e}", path.display()));
    if path.exists() {
        return std::fs::OpenOptions::new().write(true).open(path).map(|_| ()).map_err(fail);
    }
    let probe = parent.join(format!(".radioray-write-check-{}", std::process::id()));
    std::fs::OpenOptions::new().write(true).create_new(true).open(&probe).map_err(fail)?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// sRGB transfer function of a linear value, clamped to [0, 1], as an 8-bit code.
pub fn srgb_encode(linear: f32) -> u8 {
    let c = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let encoded = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (encoded * 255.0 + 0.5) as u8
}

/// The PNG pixels of a linear image: sRGB of radiance · 2^exposure.
pub fn to_srgb8(pixels: &[[f32; 3]], exposure: f32) -> Vec<u8> {
    let scale = exposure.exp2();
    pixels.iter().flat_map(|p| p.map(|c| srgb_encode(c * scale))).collect()
}

pub fn write_image(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]], exposure: f32) -> Result<()> {
    let format = output_format(path)?;
    let fail = |e: image::ImageError| Error::Input(format!("{}: cannot write the image: {e}", path.display()));
    match format {
        OutputFormat::Png => {
            let img = image::RgbImage::from_raw(width, height, to_srgb8(pixels, exposure))
                .ok_or_else(|| Error::Gpu("image size does not match the pixel count".into()))?;
            replace_atomically(path, |tmp| img.save_with_format(tmp, image::ImageFormat::Png).map_err(fail))
        }
        OutputFormat::Exr => {
            if pixels.len() != width as usize * height as usize {
                return Err(Error::Gpu("image size does not match the pixel count".into()));
            }
            write_exr(path, width as usize, height as usize, (0, 0), pixels, Vec::new())
        }
    }
}

/// Writes `path` through `write` into a temporary file beside it, then renames that over
/// `path`: a render killed or failing while it writes leaves the file that was there whole
/// (a rename within one folder is atomic), and never half an image under the name asked for.
pub fn replace_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let written = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path)
            .map_err(|e| Error::Input(format!("{}: cannot write the image: {e}", path.display())))
    });
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The EXR encoding of every file radioray writes: scan lines in increasing order,
/// compressed on one thread. The `image` crate's (and exr's default) parallel encoder writes
/// blocks in whatever order its threads finish, so two writes of the same pixels differed in
/// bytes; this one gives the same bytes for the same pixels, run after run.
const EXR_ENCODING: exr::prelude::Encoding = exr::prelude::Encoding {
    compression: exr::prelude::Compression::ZIP16,
    blocks: exr::prelude::Blocks::ScanLines,
    line_order: exr::prelude::LineOrder::Increasing,
};

/// Writes `pixels` (rows of `width`) as an RGB float EXR whose data window starts at
/// `position` inside a display window of `display` (None: the data window), with `attributes`
/// (name, text) in the layer's header.
pub fn write_exr_window(
    path: &Path,
    width: usize,
    rows: usize,
    position: (i32, i32),
    display: Option<(usize, usize)>,
    pixels: &[[f32; 3]],
    attributes: Vec<(String, String)>,
) -> Result<()> {
    use exr::meta::attribute::{AttributeValue, IntegerBounds, Text};
    use exr::prelude::*;
    let mut layer_attributes = LayerAttributes::named("radioray");
    layer_attributes.layer_position = Vec2(position.0, position.1);
    for (k, v) in attributes {
        layer_attributes.other.insert(Text::from(k.as_str()), AttributeValue::Text(Text::from(v.as_str())));
    }
    let layer = Layer::new(
        (width, rows),
        layer_attributes,
        EXR_ENCODING,
        SpecificChannels::rgb(|p: Vec2<usize>| {
            let [r, g, b] = pixels[p.y() * width + p.x()];
            (r, g, b)
        }),
    );
    let mut image = Image::from_layer(layer);
    if let Some((w, h)) = display {
        image.attributes.display_window = IntegerBounds::from_dimensions((w, h));
    }
    replace_atomically(path, |tmp| {
        image
            .write()
            .non_parallel()
            .to_file(tmp)
            .map_err(|e| crate::error::Error::Input(format!("{}: cannot write the image: {e}", path.display())))
    })
}

fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    position: (i32, i32),
    pixels: &[[f32; 3]],
    attributes: Vec<(String, String)>,
) -> Result<()> {
    write_exr_window(path, width, height, position, None, pixels, attributes)
}

/// Reads a PNG or EXR back as linear-agnostic f32 RGB (PNG values are the 8-bit codes / 255).
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let img = image::open(path).map_err(|e| Error::Input(format!("{}: cannot read the image: {e}", path.display())))?;
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    let pixels = rgb.pixels().map(|p| p.0).collect();
    Ok((w, h, pixels))
}
