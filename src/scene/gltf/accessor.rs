//! Typed reads of glTF accessors, with every byte range checked before it is read.
//!
//! Not the gltf crate's `Reader`: it returns `None` for a range past the end of a
//! buffer (so "no positions" and "corrupt positions" look the same) and asserts on a
//! stride smaller than the element. Here each fault gets its own message, and an accessor
//! that claims more than `buffers::MAX_BYTES` (count × stride) is refused before any
//! arithmetic on its range, so a file claiming 2 GB of vertices cannot make us allocate.

use std::borrow::Cow;

use gltf::accessor::{DataType, Dimensions};

use super::buffers::{limit_text, MAX_BYTES};

/// `accessor 4 ('Cube_POSITION')` or `accessor 4`.
pub fn label(a: &gltf::Accessor) -> String {
    match a.name() {
        Some(name) => format!("accessor {} ('{name}')", a.index()),
        None => format!("accessor {}", a.index()),
    }
}

fn dims_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn type_name(t: DataType) -> &'static str {
    match t {
        DataType::I8 => "BYTE",
        DataType::U8 => "UNSIGNED_BYTE",
        DataType::I16 => "SHORT",
        DataType::U16 => "UNSIGNED_SHORT",
        DataType::U32 => "UNSIGNED_INT",
        DataType::F32 => "FLOAT",
    }
}

/// The checked bytes of an accessor: element k is `bytes[k * stride..][..element]`.
struct Elements<'b> {
    bytes: &'b [u8],
    stride: usize,
    count: usize,
}

fn elements<'b>(
    a: &gltf::Accessor,
    buffers: &'b [Cow<'_, [u8]>],
    what: &str,
    dims: Dimensions,
) -> Result<Elements<'b>, String> {
    let name = label(a);
    if a.sparse().is_some() {
        return Err(format!("{what} {name} is a sparse accessor, which radioray does not read"));
    }
    if a.dimensions() != dims {
        return Err(format!("{what} {name} is {}, must be {}", dims_name(a.dimensions()), dims_name(dims)));
    }
    let view = a.view().ok_or_else(|| format!("{what} {name} has no buffer view (its data would be all zeros)"))?;
    let element = a.size() as u64;
    let stride = view.stride().map_or(element, |s| s as u64);
    let count = a.count() as u64;
    // Saturating: a count near u64::MAX must not wrap around to a small claim.
    let claimed = count.saturating_mul(stride);
    if claimed > MAX_BYTES {
        return Err(format!(
            "{what} {name} claims {claimed} bytes ({count} elements × stride {stride}), over the {} limit",
            limit_text()
        ));
    }
    if stride < element {
        return Err(format!("{what} {name}: byteStride {stride} is smaller than its {element}-byte elements"));
    }
    let needed = if count == 0 { 0 } else { (count - 1) * stride + element };
    let (offset, view_length) = (a.offset() as u64, view.length() as u64);
    if offset.saturating_add(needed) > view_length {
        return Err(format!(
            "{what} {name} needs bytes {offset}..{} of buffer view {}, which has only {view_length} bytes",
            offset + needed,
            view.index()
        ));
    }
    let buffer = &buffers[view.buffer().index()];
    let (view_start, view_end) = (view.offset() as u64, (view.offset() as u64).saturating_add(view_length));
    if view_end > buffer.len() as u64 {
        return Err(format!(
            "{what} {name}: buffer view {} spans bytes {view_start}..{view_end} of buffer {}, which has only {} bytes",
            view.index(),
            view.buffer().index(),
            buffer.len()
        ));
    }
    let start = (view_start + offset) as usize;
    Ok(Elements { bytes: &buffer[start..start + needed as usize], stride: stride as usize, count: count as usize })
}

/// One component as f32: floats as they are, normalized integers mapped to [0, 1] or
/// [−1, 1] as the spec says, other integers by value.
fn component(bytes: &[u8], t: DataType, normalized: bool) -> f32 {
    match t {
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::U8 if normalized => f32::from(bytes[0]) / 255.0,
        DataType::U8 => f32::from(bytes[0]),
        DataType::I8 if normalized => (f32::from(bytes[0] as i8) / 127.0).max(-1.0),
        DataType::I8 => f32::from(bytes[0] as i8),
        DataType::U16 => {
            let v = f32::from(u16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        DataType::I16 => {
            let v = f32::from(i16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

fn size_of(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// Reads N-component float vectors. `types` lists the component types the attribute may
/// have (the spec's table; integer types must be normalized there).
pub fn read_vectors<const N: usize>(
    a: &gltf::Accessor,
    buffers: &[Cow<'_, [u8]>],
    what: &str,
    types: &[DataType],
) -> Result<Vec<[f32; N]>, String> {
    let dims = match N {
        2 => Dimensions::Vec2,
        3 => Dimensions::Vec3,
        _ => Dimensions::Vec4,
    };
    let t = a.data_type();
    let normalized = a.normalized();
    if !types.contains(&t) || (t != DataType::F32 && !normalized) {
        let allowed: Vec<&str> = types.iter().map(|t| type_name(*t)).collect();
        return Err(format!(
            "{what} {} has components of type {}{}; the spec allows {} (integers normalized)",
            label(a),
            type_name(t),
            if normalized { " (normalized)" } else { "" },
            allowed.join(", ")
        ));
    }
    let e = elements(a, buffers, what, dims)?;
    let c = size_of(t);
    Ok((0..e.count)
        .map(|k| {
            let item = &e.bytes[k * e.stride..];
            std::array::from_fn(|i| component(&item[i * c..], t, normalized))
        })
        .collect())
}

/// Reads vertex indices (UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT scalars).
pub fn read_indices(a: &gltf::Accessor, buffers: &[Cow<'_, [u8]>]) -> Result<Vec<u32>, String> {
    let t = a.data_type();
    if !matches!(t, DataType::U8 | DataType::U16 | DataType::U32) {
        return Err(format!(
            "indices {} have components of type {}; they must be UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            label(a),
            type_name(t)
        ));
    }
    let e = elements(a, buffers, "indices", Dimensions::Scalar)?;
    Ok((0..e.count)
        .map(|k| {
            let b = &e.bytes[k * e.stride..];
            match t {
                DataType::U8 => u32::from(b[0]),
                DataType::U16 => u32::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            }
        })
        .collect())
}
