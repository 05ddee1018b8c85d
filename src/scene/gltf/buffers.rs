//! Buffer data: the GLB's BIN chunk, base64 `data:` URIs and external files beside the
//! glTF file. Every buffer is checked against its declared `byteLength` here, once, so
//! the accessor reads (`accessor.rs`) only have to check against real lengths.

use std::borrow::Cow;
use std::path::Path;

/// No buffer, image or accessor may be larger than this. A glTF file can claim any
/// size; this keeps a corrupt or hostile one from making the importer allocate gigabytes.
pub const MAX_BYTES: u64 = 1 << 30;

/// `buffer 2 ('geometry')` or `buffer 2`, for messages.
pub fn buffer_label(buffer: &gltf::Buffer) -> String {
    match buffer.name() {
        Some(name) => format!("buffer {} ('{name}')", buffer.index()),
        None => format!("buffer {}", buffer.index()),
    }
}

/// Loads every buffer of the document. `dir` is the glTF file's folder (URIs are
/// relative to it); `bin` the GLB's BIN chunk, if any.
pub fn load<'a>(doc: &gltf::Document, dir: &Path, bin: Option<&'a [u8]>) -> Result<Vec<Cow<'a, [u8]>>, String> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let label = buffer_label(&buffer);
        let declared = buffer.length() as u64;
        if declared > MAX_BYTES {
            return Err(format!("{label} declares {declared} bytes, over the {} limit", limit_text()));
        }
        let data: Cow<'a, [u8]> = match buffer.source() {
            gltf::buffer::Source::Bin => Cow::Borrowed(bin.ok_or_else(|| {
                format!("{label} refers to the binary chunk, but the file has none (a .gltf file's buffers need a uri)")
            })?),
            gltf::buffer::Source::Uri(uri) => {
                Cow::Owned(read_uri(uri, dir).map_err(|e| format!("{label} (uri '{}'): {e}", short(uri)))?)
            }
        };
        // Longer is fine (a GLB chunk is padded to 4 bytes); shorter means missing data.
        if (data.len() as u64) < declared {
            return Err(format!(
                "{label} has {} bytes, but its byteLength says {declared}: the data is short",
                data.len()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

pub fn limit_text() -> String {
    format!("{} GiB", MAX_BYTES >> 30)
}

/// A URI for messages: data URIs are cut short (they can be megabytes).
pub fn short(uri: &str) -> String {
    if uri.len() > 40 {
        format!("{}…", &uri[..uri.char_indices().nth(37).map_or(uri.len(), |(i, _)| i)])
    } else {
        uri.to_string()
    }
}

/// The bytes a URI refers to: a base64 `data:` URI or a relative file path.
pub fn read_uri(uri: &str, dir: &Path) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest.split_once(',').ok_or("the data URI has no ',' before its data")?;
        if !header.ends_with(";base64") {
            return Err("the data URI is not base64-encoded (';base64' is missing)".into());
        }
        if payload.len() as u64 / 4 * 3 > MAX_BYTES {
            return Err(format!("the data URI holds more than the {} limit", limit_text()));
        }
        return decode_base64(payload);
    }
    // A scheme ("http:", "file:") before any '/': not a relative path.
    if let Some(colon) = uri.find(':') {
        if !uri[..colon].contains('/') && colon > 1 {
            return Err("only relative file paths and base64 data URIs are read, not other URI schemes".into());
        }
    }
    let path = dir.join(percent_decode(uri)?);
    let size = std::fs::metadata(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?.len();
    if size > MAX_BYTES {
        return Err(format!("{} is {size} bytes, over the {} limit", path.display(), limit_text()));
    }
    std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// URIs escape spaces and other characters as `%XX` (UTF-8 bytes).
fn percent_decode(uri: &str) -> Result<String, String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            let byte = hex
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or("a '%' in the uri is not followed by two hex digits")?;
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "the uri's %-escapes are not UTF-8".to_string())
}

/// Standard base64 (RFC 4648), padding optional; the URL-safe letters are accepted too.
pub fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let text = text.trim_end_matches('=');
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 2);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in text.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return Err(format!("the base64 data has an invalid character {:?} at position {i}", c as char)),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    // 6 leftover bits cannot come from whole bytes: one character too many or too few.
    if bits >= 6 {
        return Err("the base64 data has a truncated last group".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64() {
        assert_eq!(decode_base64("").unwrap(), b"");
        assert_eq!(decode_base64("Zg==").unwrap(), b"f");
        assert_eq!(decode_base64("Zm8=").unwrap(), b"fo");
        assert_eq!(decode_base64("Zm9v").unwrap(), b"foo");
        assert_eq!(decode_base64("Zm9vYmFy").unwrap(), b"foobar");
        assert_eq!(decode_base64("Zm9vYg").unwrap(), b"foob");
        assert_eq!(decode_base64("//79").unwrap(), [0xff, 0xfe, 0xfd]);
        assert!(decode_base64("Zm9v!").unwrap_err().contains("invalid character"));
        assert!(decode_base64("Zm9vY").unwrap_err().contains("truncated"));
    }

    #[test]
    fn uris() {
        assert_eq!(percent_decode("my%20model.bin").unwrap(), "my model.bin");
        assert!(percent_decode("bad%2").is_err());
        assert_eq!(read_uri("data:application/octet-stream;base64,AAEC", Path::new(".")).unwrap(), [0, 1, 2]);
        assert!(read_uri("data:text/plain,abc", Path::new(".")).unwrap_err().contains("base64"));
        assert!(read_uri("https://example.com/a.bin", Path::new(".")).unwrap_err().contains("scheme"));
        assert!(read_uri("no_such_file.bin", Path::new("/nonexistent")).unwrap_err().contains("cannot read"));
    }
}
