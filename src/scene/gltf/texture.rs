//! Base colour textures: the glTF image (a buffer view, a data URI or a file) decoded
//! with the `image` crate (PNG and JPEG, the formats core glTF allows) to RGBA8. The
//! texels stay sRGB-encoded, as glTF stores base colour, and rows stay in file order (top
//! row first), so glTF's uv (0, 0) = top-left matches `model::Texture` directly.

use std::io::Cursor;

use gltf::texture::WrappingMode;

use super::buffers::{buffer_label, limit_text, read_uri, short, MAX_BYTES};
use super::warnings::{Kind, Warnings};
use super::Source;
use crate::scene::model::Texture;

static NOT_REPEAT: Kind = Kind {
    what: "textures with clamp or mirrored-repeat wrapping",
    then: "sampled with repeat wrapping (the renderer's only mode)",
};
static TRANSFORMED: Kind = Kind { what: "textures with KHR_texture_transform", then: "the transform is ignored" };

/// Textures sharing an image are decoded once (the renderer has no per-texture sampler).
pub fn texture_key(t: &gltf::Texture) -> usize {
    t.source().index()
}

fn image_label(image: &gltf::Image) -> String {
    match image.name() {
        Some(name) => format!("image {} ('{name}')", image.index()),
        None => format!("image {}", image.index()),
    }
}

pub fn load_texture(src: &Source, info: &gltf::texture::Info, w: &mut Warnings) -> Result<Texture, String> {
    let texture = info.texture();
    let image = texture.source();
    let label = image_label(&image);
    let sampler = texture.sampler();
    if sampler.wrap_s() != WrappingMode::Repeat || sampler.wrap_t() != WrappingMode::Repeat {
        w.add(&NOT_REPEAT, &label);
    }
    if info.extension_value("KHR_texture_transform").is_some() {
        w.add(&TRANSFORMED, &label);
    }
    // Through the JSON, not `Image::source()`: that unwraps a mimeType and a uri which
    // validation does not require, so a careless file would panic it.
    let json = &src.doc.as_json().images[image.index()];
    let (bytes, name) = match (&json.buffer_view, &json.uri) {
        (Some(view), _) => {
            let view =
                src.doc.views().nth(view.value()).ok_or_else(|| format!("{label}: no buffer view {}", view.value()))?;
            let buffer = &src.buffers[view.buffer().index()];
            let range = view.offset()..view.offset().saturating_add(view.length());
            let bytes = buffer.get(range.clone()).ok_or_else(|| {
                format!(
                    "{label}: buffer view {} spans bytes {}..{} of {}, which has only {} bytes",
                    view.index(),
                    range.start,
                    range.end,
                    buffer_label(&view.buffer()),
                    buffer.len()
                )
            })?;
            (bytes.to_vec(), image.name().map_or(label.clone(), str::to_string))
        }
        (None, Some(uri)) => {
            let bytes = read_uri(uri, &src.dir).map_err(|e| format!("{label} (uri '{}'): {e}", short(uri)))?;
            let name = match image.name() {
                Some(n) => n.to_string(),
                None if uri.starts_with("data:") => label.clone(),
                None => uri.to_string(),
            };
            (bytes, name)
        }
        (None, None) => return Err(format!("{label} has neither a uri nor a bufferView")),
    };
    if bytes.len() as u64 > MAX_BYTES {
        return Err(format!("{label} is over the {} limit", limit_text()));
    }
    // The image crate's default limits (512 MiB of decoded data) apply: a PNG header
    // claiming 100000² pixels is an error, not an allocation.
    let decoded = image::ImageReader::new(Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| format!("{label}: cannot read the image: {e}"))?
        .decode()
        .map_err(|e| format!("{label}: cannot decode the image (PNG or JPEG expected): {e}"))?
        .to_rgba8();
    let (width, height) = decoded.dimensions();
    let texels = decoded.pixels().map(|p| p.0).collect();
    Ok(Texture { name, width, height, texels })
}
