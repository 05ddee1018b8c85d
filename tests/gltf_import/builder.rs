//! A small glTF writer for the tests: geometry goes into one binary buffer, and the
//! file is written as a `.gltf` with the buffer embedded (base64 data URI), as a `.gltf`
//! beside an external `.bin`, or as a binary `.glb`.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

pub struct Gltf {
    pub root: Value,
    pub bin: Vec<u8>,
}

pub const FLOAT: u32 = 5126;
pub const UNSIGNED_SHORT: u32 = 5123;
pub const UNSIGNED_INT: u32 = 5125;

/// Primitive modes.
pub const POINTS: u32 = 0;
pub const TRIANGLES: u32 = 4;
pub const TRIANGLE_STRIP: u32 = 5;
pub const TRIANGLE_FAN: u32 = 6;

impl Default for Gltf {
    fn default() -> Self {
        Self::new()
    }
}

impl Gltf {
    pub fn new() -> Self {
        Gltf { root: json!({ "asset": { "version": "2.0", "generator": "radioray tests" } }), bin: Vec::new() }
    }

    /// Appends `item` to the top-level array `key`; returns its index.
    pub fn push(&mut self, key: &str, item: Value) -> usize {
        let array = self.root.as_object_mut().expect("an object").entry(key).or_insert_with(|| json!([]));
        let array = array.as_array_mut().expect("an array");
        array.push(item);
        array.len() - 1
    }

    /// Bytes appended to the binary buffer (4-byte aligned) as a new buffer view.
    pub fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.push("bufferViews", json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() }))
    }

    pub fn accessor(&mut self, view: usize, component: u32, count: usize, kind: &str) -> usize {
        self.push("accessors", json!({ "bufferView": view, "componentType": component, "count": count, "type": kind }))
    }

    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let a = self.accessor(view, FLOAT, p.len(), "VEC3");
        // The spec requires min and max on POSITION accessors.
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for v in p {
            for i in 0..3 {
                lo[i] = lo[i].min(v[i]);
                hi[i] = hi[i].max(v[i]);
            }
        }
        if p.is_empty() || p.iter().flatten().any(|x| !x.is_finite()) {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        self.root["accessors"][a]["min"] = json!(lo);
        self.root["accessors"][a]["max"] = json!(hi);
        a
    }

    pub fn uvs(&mut self, uv: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = uv.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(view, FLOAT, uv.len(), "VEC2")
    }

    pub fn indices_u16(&mut self, i: &[u16]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(view, UNSIGNED_SHORT, i.len(), "SCALAR")
    }

    pub fn indices_u32(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(view, UNSIGNED_INT, i.len(), "SCALAR")
    }

    /// A primitive of `mode` over new POSITION (and optional index) accessors.
    pub fn primitive(
        &mut self,
        positions: &[[f32; 3]],
        indices: Option<&[u32]>,
        mode: u32,
        material: Option<usize>,
    ) -> Value {
        let p = self.positions(positions);
        let mut prim = json!({ "attributes": { "POSITION": p }, "mode": mode });
        if let Some(i) = indices {
            prim["indices"] = json!(self.indices_u32(i));
        }
        if let Some(m) = material {
            prim["material"] = json!(m);
        }
        prim
    }

    pub fn mesh(&mut self, name: &str, primitives: Vec<Value>) -> usize {
        self.push("meshes", json!({ "name": name, "primitives": primitives }))
    }

    pub fn node(&mut self, node: Value) -> usize {
        self.push("nodes", node)
    }

    pub fn material(&mut self, m: Value) -> usize {
        self.push("materials", m)
    }

    /// The default scene with these root nodes.
    pub fn scene(&mut self, roots: &[usize]) {
        let s = self.push("scenes", json!({ "nodes": roots }));
        self.root["scene"] = json!(s);
    }

    pub fn uses(&mut self, extension: &str) {
        self.push("extensionsUsed", json!(extension));
    }

    fn with_buffer(&self, uri: Option<String>) -> Value {
        let mut root = self.root.clone();
        if !self.bin.is_empty() {
            let mut buffer = json!({ "byteLength": self.bin.len() });
            if let Some(uri) = uri {
                buffer["uri"] = json!(uri);
            }
            root["buffers"] = json!([buffer]);
        }
        root
    }

    /// A `.gltf` with the buffer as a base64 data URI.
    pub fn write_embedded(&self, path: &Path) -> PathBuf {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        std::fs::write(path, serde_json::to_vec_pretty(&self.with_buffer(Some(uri))).expect("json")).expect("write");
        path.to_path_buf()
    }

    /// A `.gltf` and its buffer in `bin_name` beside it.
    pub fn write_external(&self, path: &Path, bin_name: &str) -> PathBuf {
        std::fs::write(path.with_file_name(bin_name), &self.bin).expect("write bin");
        std::fs::write(
            path,
            serde_json::to_vec_pretty(&self.with_buffer(Some(bin_name.replace(' ', "%20")))).expect("json"),
        )
        .expect("write");
        path.to_path_buf()
    }

    /// A binary `.glb`: header, JSON chunk (space-padded), BIN chunk (zero-padded).
    pub fn write_glb(&self, path: &Path) -> PathBuf {
        let mut json = serde_json::to_vec(&self.with_buffer(None)).expect("json");
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend(0u32.to_le_bytes());
        out.extend((json.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(&json);
        if !bin.is_empty() {
            out.extend((bin.len() as u32).to_le_bytes());
            out.extend(b"BIN\0");
            out.extend(&bin);
        }
        let n = out.len() as u32;
        out[8..12].copy_from_slice(&n.to_le_bytes());
        std::fs::write(path, out).expect("write glb");
        path.to_path_buf()
    }
}

pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A fresh, empty folder for one test's files.
pub fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("radioray-gltf-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A unit quad in the z = 0 plane, counter-clockwise seen from +z (front +z).
pub const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
pub const QUAD_TRIANGLES: [u32; 6] = [0, 1, 2, 0, 2, 3];
