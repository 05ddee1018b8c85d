//! Binary little-endian PLY meshes for the Mitsuba exporter: float32 positions, optional
//! float32 normals (nx ny nz) and texture coordinates (u v) per vertex, triangles as
//! `list uchar int vertex_indices`. Mitsuba's `ply` shape reads exactly these properties.

/// A triangle mesh to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyMesh {
    pub positions: Vec<[f32; 3]>,
    /// Empty, or one per vertex.
    pub normals: Vec<[f32; 3]>,
    /// Empty, or one per vertex.
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

impl PlyMesh {
    pub fn to_bytes(&self) -> Vec<u8> {
        let n = self.positions.len();
        assert!(self.normals.is_empty() || self.normals.len() == n, "one normal per vertex");
        assert!(self.uvs.is_empty() || self.uvs.len() == n, "one texture coordinate per vertex");
        let mut header = format!(
            "ply\nformat binary_little_endian 1.0\ncomment radioray export-mitsuba\nelement vertex {n}\n\
             property float x\nproperty float y\nproperty float z\n"
        );
        if !self.normals.is_empty() {
            header += "property float nx\nproperty float ny\nproperty float nz\n";
        }
        if !self.uvs.is_empty() {
            header += "property float u\nproperty float v\n";
        }
        header +=
            &format!("element face {}\nproperty list uchar int vertex_indices\nend_header\n", self.triangles.len());
        let stride = 12 + if self.normals.is_empty() { 0 } else { 12 } + if self.uvs.is_empty() { 0 } else { 8 };
        let mut out = Vec::with_capacity(header.len() + n * stride + self.triangles.len() * 13);
        out.extend_from_slice(header.as_bytes());
        for i in 0..n {
            let mut floats: Vec<f32> = self.positions[i].to_vec();
            if let Some(nrm) = self.normals.get(i) {
                floats.extend_from_slice(nrm);
            }
            if let Some(uv) = self.uvs.get(i) {
                floats.extend_from_slice(uv);
            }
            for f in floats {
                out.extend_from_slice(&f.to_le_bytes());
            }
        }
        for t in &self.triangles {
            out.push(3);
            for &i in t {
                out.extend_from_slice(&(i as i32).to_le_bytes());
            }
        }
        out
    }
}
