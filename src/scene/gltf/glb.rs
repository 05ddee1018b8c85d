//! The binary glTF container (`.glb`): a 12-byte header, a JSON chunk and an optional
//! BIN chunk. Split here rather than by the gltf crate, whose splitter subtracts the
//! header size from the declared length unchecked (a truncated file would overflow).

/// The JSON text and the BIN chunk (buffer 0 when that buffer has no `uri`).
#[derive(Debug)]
pub struct Glb<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

const MAGIC: &[u8; 4] = b"glTF";
const JSON: u32 = 0x4E4F_534A; // "JSON" little-endian
const BIN: u32 = 0x004E_4942; // "BIN\0" little-endian

pub fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB file; the message says which part is malformed.
pub fn split(bytes: &[u8]) -> Result<Glb<'_>, String> {
    let version = u32_at(bytes, 4).ok_or("the binary glTF header is truncated (under 12 bytes)")?;
    if version != 2 {
        return Err(format!("binary glTF version {version}; only version 2 is supported"));
    }
    let declared = u32_at(bytes, 8).ok_or("the binary glTF header is truncated (under 12 bytes)")? as usize;
    if declared > bytes.len() {
        return Err(format!("the binary glTF header declares {declared} bytes, the file has {}", bytes.len()));
    }
    if declared < 12 {
        return Err(format!("the binary glTF header declares {declared} bytes, less than the header itself"));
    }
    let body = &bytes[..declared];
    let mut at = 12;
    let mut chunks = Vec::new();
    while at < body.len() {
        let (Some(length), Some(kind)) = (u32_at(body, at), u32_at(body, at + 4)) else {
            return Err(format!("chunk header at byte {at} is truncated"));
        };
        let start = at + 8;
        let end = start
            .checked_add(length as usize)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| format!("chunk at byte {at} declares {length} bytes, past the end of the file"))?;
        chunks.push((kind, &body[start..end]));
        // Chunks are 4-byte aligned; a writer that pads the last one short is tolerated.
        at = end.next_multiple_of(4);
    }
    let mut chunks = chunks.into_iter();
    let json = match chunks.next() {
        Some((JSON, data)) => data,
        _ => return Err("the first chunk of a binary glTF must be its JSON".into()),
    };
    // The spec allows one BIN chunk, second; chunks of unknown types are to be ignored.
    let bin = chunks.find(|(kind, _)| *kind == BIN).map(|(_, data)| data);
    Ok(Glb { json, bin })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend(0u32.to_le_bytes());
        for (kind, data) in [(JSON, Some(json)), (BIN, bin)] {
            if let Some(data) = data {
                out.extend((data.len() as u32).to_le_bytes());
                out.extend(kind.to_le_bytes());
                out.extend(data);
            }
        }
        let n = out.len() as u32;
        out[8..12].copy_from_slice(&n.to_le_bytes());
        out
    }

    #[test]
    fn splits_and_rejects_truncation() {
        let file = glb(b"{}  ", Some(&[1, 2, 3, 4]));
        let g = split(&file).expect("valid");
        assert_eq!(g.json, b"{}  ");
        assert_eq!(g.bin, Some(&[1u8, 2, 3, 4][..]));
        assert!(split(&file[..8]).unwrap_err().contains("truncated"));
        let mut short = file.clone();
        short.truncate(file.len() - 2);
        assert!(split(&short).unwrap_err().contains("declares"));
        let mut lying = file.clone();
        lying[24..28].copy_from_slice(&1000u32.to_le_bytes()); // the BIN chunk's length
        assert!(split(&lying).unwrap_err().contains("past the end"));
        let mut tiny = file;
        tiny[8..12].copy_from_slice(&3u32.to_le_bytes());
        assert!(split(&tiny).unwrap_err().contains("less than the header"));
    }
}
